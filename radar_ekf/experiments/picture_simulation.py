"""A picture's runs simulated: the door through which truth/ and sensor/ see a scenario of many
targets (scenario/picture.py). Each target's truth is made once (a picture's targets do
not wander: no process noise), planned from its legs and turns or its recorded flight smoothed
(truth/recorded.py: a hole in it is a scan it is not alive), alive over its interval; each run's scans are the targets'
detections, from streams of each target's own, and the false alarms over the surveillance
region, merged in order of range with their labels beside them (sensor/surveillance.py).

Run ``i``'s streams (scenario/seeds.py): target ``n``'s measurement noise and missed detections
from children 1 and 2 of ``SeedSequence(root, spawn_key=(i, TARGETS_STREAM, n))``, so adding a
target changes no other target's detections; the false alarms from child 5 of run ``i``'s seed;
the GPS error from child 3."""

from __future__ import annotations

import math
import re
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.geometry import FloatArray, separation_problem
from radar_ekf.scenario.picture import MAX_TARGETS, PictureScenario
from radar_ekf.scenario.picture_draws import drawn_targets, targets_with
from radar_ekf.scenario.picture_targets import PictureRecordedTarget, frame_origin
from radar_ekf.scenario.random_fields import corner_assignments, describe_assignment, draw_values
from radar_ekf.scenario.seeds import CLUTTER_STREAM, TARGETS_STREAM, child_stream, run_seed, target_seed
from radar_ekf.sensor.coverage import seen_by
from radar_ekf.sensor.measure import measured, reported_observer
from radar_ekf.sensor.surveillance import merged_scans, surveillance_false_alarms
from radar_ekf.truth.planned import observer_path, observer_start, target_segments, trajectory
from radar_ekf.truth.scan_times import scan_grid


@dataclass(frozen=True)
class PictureTruth:
    """Every target's planned truth at the picture's scans, shared by every run."""

    t: FloatArray  # (T,)
    observer_position: FloatArray  # (T, 3), true
    target_position: FloatArray  # (T, n, 3), NaN where the target is not alive
    target_velocity: FloatArray  # (T, n, 3)
    alive: np.ndarray  # (T, n)
    seen: np.ndarray  # (T, n): alive and in the radar's coverage


@dataclass(frozen=True)
class PictureBatch:
    """Many runs' scans of a picture: (N, T, M, ...) arrays, M the widest scan of the batch."""

    truth: PictureTruth  # the picture's at its nominal values: the scan times, and every run's truth if none is drawn
    seeds: list[np.random.SeedSequence]
    observer_used: FloatArray  # (N, T, 3): what the trackers are given
    scans: FloatArray  # (N, T, M, 3): range (m), bearing (rad), elevation (rad); NaN past counts
    labels: np.ndarray  # (N, T, M): the target that made each detection, -1 a false alarm, -2 padding
    counts: np.ndarray  # (N, T)
    truths: tuple[PictureTruth, ...]  # each run's: ``truth`` itself unless the picture draws its targets

    def run_truth(self, r: int) -> PictureTruth:
        """Run r's truth (its own targets, if the picture draws them)."""
        return self.truths[r]


def picture_truth(picture: PictureScenario) -> PictureTruth:
    """The targets' truth (module docstring): each planned from the observer's start."""
    radar = picture.radar
    t = scan_grid(picture.duration_s, radar.dt_s, radar.time_jitter_s, picture.seed)
    observer = observer_path(picture.observer, t)
    origin = observer_start(picture.observer)
    count = len(picture.targets)
    position = np.full((t.size, count, 3), np.nan)
    velocity = np.full((t.size, count, 3), np.nan)
    alive = np.zeros((t.size, count), dtype=bool)
    from radar_ekf.truth.recorded import recorded_truth  # scipy's splines, imported when a flight is read

    frame = frame_origin(picture.observer, picture.origin)
    for n, (target, (appear, disappear)) in enumerate(zip(picture.targets, picture.lives(), strict=True)):
        alive[:, n] = (t >= appear) & (t <= disappear)
        if isinstance(target, PictureRecordedTarget):  # its smoothed flight; a hole is a scan it is not alive
            assert frame is not None  # scenario/picture_targets.recorded_frame_problems
            recorded = recorded_truth(target.active, frame, t, target.where_in(f"targets[{n}]"))
            p, v = recorded.position, recorded.velocity
            alive[:, n] &= recorded.has_truth
        else:
            p, v = trajectory(target_segments(target, origin), t)
        position[alive[:, n], n], velocity[alive[:, n], n] = p[alive[:, n]], v[alive[:, n]]
    site = picture.observer.site  # the radar's site, else the frame's origin (Scenario.frame_origin's rule)
    site_alt = site.alt_m if site is not None else picture.origin.alt_m if picture.origin is not None else 0.0
    seen = np.zeros_like(alive)
    for n in range(count):
        relative = position[:, n] - observer
        seen[:, n] = alive[:, n] & seen_by(radar.coverage, site_alt, relative, observer)
    return PictureTruth(t, observer, position, velocity, alive, seen)


def with_aircraft(picture: PictureScenario, source: str) -> PictureScenario:
    """The picture with its air picture's aircraft as targets (truth/air_picture.py), named by
    icao24 in its order, after the targets the file lists: every aircraft whose smoothed truth
    holds two scans of the window at least and that the radar sees at one of them; the others
    are in no scan. A picture without an air picture is returned as it is."""
    air = picture.air_picture
    if air is None:
        return picture
    from radar_ekf.truth.air_picture import read_collection
    from radar_ekf.truth.recorded import recorded_truth

    frame = frame_origin(picture.observer, picture.origin)
    assert frame is not None  # scenario/picture_targets.recorded_frame_problems
    flights = read_collection(Path(air.file), air.format, air.altitude).flights
    t = scan_grid(picture.duration_s, picture.radar.dt_s, picture.radar.time_jitter_s, picture.seed)
    taken = set(picture.target_names())
    heard = []
    for icao24 in sorted(flights):
        span = flights[icao24].t
        if span[-1] < air.start_s or span[0] > air.start_s + picture.duration_s:
            continue
        if aircraft_name(icao24) in taken:
            raise InputError(source, "air_picture", f"expected no target named {aircraft_name(icao24)!r}: an "
                             "aircraft of the air picture is named by its icao24")  # fmt: skip
        taken.add(aircraft_name(icao24))
        try:
            recorded_truth(air.recording(icao24), frame, t, "air_picture")
        except InputError:
            continue  # fewer than two scans of smoothed truth in the window
        heard.append(PictureRecordedTarget(name=aircraft_name(icao24), recording=air.recording(icao24)))
    candidate = picture.model_copy(update={"targets": [*picture.targets, *heard]})
    seen = np.asarray(picture_truth(candidate).seen.any(axis=0))
    kept = [target for target, visible in zip(heard, seen[len(picture.targets):], strict=True) if visible]
    if len(picture.targets) + len(kept) > MAX_TARGETS:
        raise InputError(source, "air_picture", f"expected at most {MAX_TARGETS} targets in a picture, got "
                         f"{len(picture.targets) + len(kept)} with the aircraft in the window: shorten duration_s "
                         "or the radar's range")  # fmt: skip
    if not picture.targets and not kept:
        raise InputError(source, "air_picture", f"expected an aircraft the radar sees inside the window (from "
                         f"start_s = {air.start_s:g} s, {picture.duration_s:g} s long), got none")  # fmt: skip
    return picture.model_copy(update={"targets": [*picture.targets, *kept]})


def aircraft_name(icao24: str) -> str:
    """A target name for an air picture's aircraft: its icao24, or for an address that is no
    name (OpenSky writes a non-ICAO, TIS-B one as ``~3c6444``) ``tisb-`` or ``ac-`` and its
    letters and digits."""
    if re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}", icao24):
        return icao24
    safe = re.sub(r"[^A-Za-z0-9]", "", icao24)[:58]
    return ("tisb-" if icao24.startswith("~") else "ac-") + (safe or "unknown")


def truth_problems(picture: PictureScenario, truth: PictureTruth) -> list[tuple[str, str]]:
    """A target the radar never sees in its life, or one whose track passes through or over
    the radar (the bearing is undefined there); a target that wanders (process noise)."""
    problems = []
    for n, target in enumerate(picture.targets):
        here = f"targets[{n}]"
        if target.process_noise_mps2 > 0.0:
            problems.append((f"{here}.process_noise_mps2", "expected 0: a picture's targets fly their legs and "
                             "turns exactly"))  # fmt: skip
        if not truth.seen[:, n].any():
            problems.append((here, "expected a target the radar sees at one scan at least of its life (inside "
                             "radar.coverage), got none"))  # fmt: skip
        life = truth.alive[:, n]
        problem = separation_problem(truth.t[life], truth.target_position[life, n] - truth.observer_position[life])
        if problem is not None:
            problems.append((here, problem))
    return problems


def checked_truth(picture: PictureScenario, source: str) -> PictureTruth:
    """The picture's truth, or its first problem as an :class:`InputError` (one that would not
    fit in memory found before it is made)."""
    from radar_ekf.experiments.memory import picture_memory_problems

    memory = picture_memory_problems(picture)
    if memory:
        raise InputError(source, *memory[0])
    truth = picture_truth(picture)
    problems = truth_problems(picture, truth) or corner_truth_problems(picture)
    if problems:
        raise InputError(source, *problems[0])
    return truth


def corner_truth_problems(picture: PictureScenario) -> list[tuple[str, str]]:
    """A drawn picture's truth at the ends of its fields' ranges (random_fields.corner_assignments):
    the first assignment that leaves a target unseen or takes one over the radar, named. A
    value inside the ranges that does so stops its run (:func:`run_truths`)."""
    for values in corner_assignments(picture.random_fields):
        _, targets = targets_with(picture.targets, picture.duration_s, values)  # the file's check passed them
        realised = picture.model_copy(update={"targets": targets})
        problems = truth_problems(realised, picture_truth(realised))
        if problems:
            path, message = problems[0]
            return [(path, f"{message} when {describe_assignment(values)} (ends of their ranges)")]
    return []


def simulate_picture(picture: PictureScenario, truth: PictureTruth, run_indices: typing.Sequence[int]) -> PictureBatch:
    """The scans of the runs ``run_indices`` (module docstring)."""
    seeds = [run_seed(picture.seed, i) for i in run_indices]
    radar = picture.radar
    steps = truth.t.size
    truths = run_truths(picture, truth, seeds)
    detections = []
    for n in range(len(picture.targets)):
        if picture.random_fields:  # each run's own truth
            relative = np.stack([own.target_position[:, n] - own.observer_position for own in truths])
            seen = np.stack([own.seen[:, n] for own in truths])
        else:  # one truth: its ranges and angles computed once, as a single target's shared truth
            relative = (truth.target_position[:, n] - truth.observer_position)[None]
            seen = truth.seen[None, :, n]
        own_seeds = [target_seed(seed, TARGETS_STREAM, n) for seed in seeds]
        z, _ = measured(np.where(np.isfinite(relative), relative, 1.0), seen, own_seeds, radar)
        detections.append(z)  # (N, T, 3); NaN where missed or not seen
    runs = []
    for r, seed in enumerate(seeds):
        if radar.clutter is None:
            points, false_counts = np.zeros((0, 3)), np.zeros(steps, dtype=np.int64)
        else:
            assert radar.coverage is not None and radar.coverage.max_range_m is not None
            elevations = (math.radians(radar.coverage.min_elevation_deg), math.radians(radar.clutter.max_elevation_deg))
            points, false_counts = surveillance_false_alarms(child_stream(seed, CLUTTER_STREAM), steps,
                                                             radar.clutter.per_scan, radar.coverage.max_range_m,
                                                             elevations)  # fmt: skip
        runs.append(merged_scans([z[r] for z in detections], points, false_counts))
    width = max((scans.shape[1] for scans, _, _ in runs), default=0)
    scans = np.full((len(seeds), steps, width, 3), np.nan)
    labels = np.full((len(seeds), steps, width), -2, dtype=np.int64)
    for r, (here, label, _) in enumerate(runs):
        scans[r, :, : here.shape[1]] = here
        labels[r, :, : label.shape[1]] = label
    counts = np.stack([c for _, _, c in runs]) if runs else np.zeros((0, steps), dtype=np.int64)
    observer_used = reported_observer(truth.observer_position, seeds, picture.observer.gps_sigma_m)
    return PictureBatch(truth, seeds, observer_used, scans, labels, counts, tuple(truths))


def run_truths(picture: PictureScenario, truth: PictureTruth,
               seeds: typing.Sequence[np.random.SeedSequence]) -> list[PictureTruth]:  # fmt: skip
    """Each run's truth: ``truth`` for every run of a fixed picture; with random fields, the
    picture each run draws (scenario/picture_draws.py), its truth checked as the file's is (a
    draw that leaves a target unseen stops the run with one line naming the draw)."""
    if not picture.random_fields:
        return [truth] * len(seeds)
    source = picture.random_fields[0].source or picture.name
    out = []
    for seed in seeds:
        targets = drawn_targets(picture.targets, picture.duration_s, picture.random_fields, seed, source)
        realised = picture.model_copy(update={"targets": targets})
        own = picture_truth(realised)
        problems = truth_problems(realised, own)
        if problems:
            drawn = describe_assignment(draw_values(picture.random_fields, seed))
            raise InputError(source, problems[0][0], f"{problems[0][1]} (run {seed.spawn_key[-1]} drew {drawn})")
        out.append(own)
    return out


def picture_file_problems(source: str, data: object) -> list[InputError]:
    """Every problem of a parsed picture file, as ``radar-ekf validate`` lists them: the
    schema's and the checks across fields, then the truth's (a target never seen, one over the
    radar)."""

    from radar_ekf.experiments.memory import picture_memory_problems
    from radar_ekf.scenario.picture import validate_picture, with_targets_beside

    problems, picture = validate_picture(data, source, Path(source).stem)
    if picture is None:
        return problems
    picture = with_targets_beside(picture, Path(source))
    try:
        picture = with_aircraft(picture, source)
    except InputError as exc:
        return [exc]
    memory = picture_memory_problems(picture)
    if memory:
        return [InputError(source, where, message) for where, message in memory]
    found = truth_problems(picture, picture_truth(picture)) or corner_truth_problems(picture)
    return [InputError(source, where, message) for where, message in found]
