"""A picture of many targets: a scenario with ``targets:`` (a list) instead of ``target:``.

Each target is today's ``target:`` of legs and turns, planned from t = 0 as any target, with
the interval it is in the picture: ``appear_s`` (default 0) to ``disappear_s`` (default the end
of the run); outside it, it is neither detected nor scored. The radar detects each target with
``p_detect`` at each scan it is alive and in coverage, and its false alarms are either none or
``clutter: {per_scan: N}``: a Poisson number a scan, uniform in range, bearing and elevation
over its surveillance region (range up to ``coverage.max_range_m``, every bearing, elevation
from ``coverage.min_elevation_deg`` to ``clutter.max_elevation_deg``). A scan's detections are
given in order of range, with no name on them.

A target may be a recorded flight (scenario/picture_targets.py), and any target field may be
drawn anew for each run (scenario/picture_draws.py). What is not read yet, and refused with one
line: random fields outside ``targets``, and the per-noise-gate ``clutter`` of a single target.
``radar-ekf simulate`` makes a picture's plots and ``radar-ekf compare`` runs its
``trackers:`` (experiments/picture_compare.py); ``run`` and ``track`` of a plot file take one
target.
"""

from __future__ import annotations

import copy
import math
import typing
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError

from radar_ekf.errors import InputError
from radar_ekf.scenario import random_fields
from radar_ekf.scenario.clutter import MAX_DETECTIONS_PER_SCAN
from radar_ekf.scenario.fields import SchemaVersion, StrictModel, name_from_stem
from radar_ekf.scenario.filter_entries import ImmModel, Motion, Probability, TurnSettings
from radar_ekf.scenario.overrides import apply_overrides
from radar_ekf.scenario.picture_draws import outside_targets, random_target_problems
from radar_ekf.scenario.picture_targets import (
    AirPicture,
    AnyPictureTarget,
    beside,
    recorded_frame_problems,
    target_problems,
    with_recordings_beside,
)
from radar_ekf.scenario.problems import imm_matrix_problems, mover_problems, pydantic_problem, sample_count_problems
from radar_ekf.scenario.random_fields import RandomField
from radar_ekf.scenario.schema import SCHEMA_VERSION, Observer, Origin, Radar
from radar_ekf.scenario.unused_keys import turn_problems
from radar_ekf.scenario.yaml_safe import read_yaml

MAX_TARGETS = 200
TARGETS_KEY = "targets"
AIR_PICTURE_KEY = "air_picture"


class SurveillanceClutter(StrictModel):
    """False alarms uniform over the radar's surveillance region (module docstring)."""

    per_scan: float = Field(ge=0.0, le=MAX_DETECTIONS_PER_SCAN, description="mean false alarms a scan")
    max_elevation_deg: float = Field(default=30.0, gt=-10.0, le=90.0, description="the region's top, deg")


class PictureRadar(Radar):
    clutter: SurveillanceClutter | None = Field(  # type: ignore[assignment]
        default=None, description="false alarms over the surveillance region; none: no clutter"
    )


class Confirmation(StrictModel):
    """M of N: a tentative track is confirmed at ``hits`` hits in its last ``scans`` scans. The
    two detections that start a track are its first two hits, so M is 3 at least: a smaller M
    would confirm every pair the speed gate lets through."""

    hits: int = Field(default=3, ge=3, le=62)
    scans: int = Field(default=4, ge=1, le=62)


class ScoreSettings(StrictModel):
    """The sequential track score's densities and error probabilities (tracking/logic.py;
    Blackman and Popoli 1999, ch. 6). Its P_D and false-alarm density are the radar's."""

    new_target_density: float = Field(default=1e-7, gt=0.0, le=1e3, description="beta_NT, per m rad^2")
    false_confirmation: float = Field(default=1e-4, gt=0.0, lt=0.5, description="P_FC: a false track confirmed")
    true_deletion: float = Field(default=1e-3, gt=0.0, lt=0.5, description="P_TM: a true track deleted")
    score_drop: float = Field(default=10.0, gt=0.0, le=1e4, description="a confirmed track's fall below its best")


class TrackImm(StrictModel):
    """Each track an interacting multiple model filter (filters/reference/track_imm.py): its
    models, CV or CT each with its own process noise, as a ``filters:`` IMM entry's, the
    transition matrix ``transition[i][j]`` = P(model j | model i) a scan, and the mode
    probabilities a new track starts with."""

    models: list[ImmModel] = Field(min_length=1, max_length=10)
    transition: list[list[Probability]] = Field(min_length=1, max_length=10)
    initial_probabilities: list[Probability] = Field(min_length=1, max_length=10)


class TrackerEntry(TurnSettings):
    """One tracker of a picture: global nearest neighbour (``gnn``), JPDA (``jpda``, with
    ``hit_threshold`` and ``max_joint_events``), or the yardstick handed each target's own
    detections (``truth``), with its filter (an EKF per track, CV or CT as
    ``filters:`` entries' ``motion`` and turn settings, whose Q is fixed or raised by a
    manoeuvre detector per track, as their ``q_policy``; or an IMM per track, ``imm``), gate and
    track logic: M of N
    (``logic: history``, ``confirm`` and ``delete_misses``) or the track score (``logic:
    score``, ``score``), and either may delete a track whose position sigma passes
    ``delete_sigma_m``."""

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    association: Literal["gnn", "jpda", "truth"] = Field(
        default="gnn", description="gnn: one assignment a scan; jpda: gated detections weighed; truth: the yardstick"
    )
    hit_threshold: float = Field(default=0.2, gt=0.0, le=1.0, description="jpda: the association probability of a hit")
    max_joint_events: int = Field(default=10_000, ge=1, le=10_000_000, description="jpda: a cluster's events, at most")
    sigma_w_mps2: float = Field(default=2.0, gt=0.0, le=1e4, description="each track's CV process noise")
    motion: Motion = Field(default="cv", description="each track's model: cv, or ct (coordinated turn)")
    gate_probability: float = Field(default=0.999, gt=0.5, lt=1.0, description="the NIS gate, chi2_3 quantile")
    q_policy: Literal["fixed", "chi2_window", "fading_memory"] = Field(
        default="fixed", description="each track's Q: fixed, or raised by its manoeuvre detector"
    )
    window: int = Field(default=5, ge=1, le=1000, description="chi2_window: L, NIS values in the window")
    rho: float = Field(default=0.8, ge=0.05, le=0.99, description="fading_memory: D = rho D + NIS")
    alpha: float = Field(default=0.01, ge=1e-12, lt=1.0, description="the detector's false-alarm probability")
    q_factor: float = Field(default=10.0, ge=1.0, le=1e8, description="Q multiplier while manoeuvring")
    imm: TrackImm | None = Field(default=None, description="each track an IMM of these models; none: one EKF")
    logic: Literal["history", "score"] = Field(default="history", description="M of N, or the track score")
    confirm: Confirmation = Field(default_factory=Confirmation)
    delete_misses: int = Field(default=3, ge=1, le=1000, description="misses in a row that delete a confirmed track")
    score: ScoreSettings = Field(default_factory=ScoreSettings)
    delete_sigma_m: float | None = Field(default=None, gt=0.0, le=1e8, description="sqrt(trace P_pos) that deletes")
    max_speed_mps: float = Field(default=400.0, gt=0.0, le=1e4, description="two-point initiation's speed bound")
    max_tracks: int = Field(default=200, ge=1, le=10_000, description="live tracks at once")


class PictureCompare(StrictModel):
    runs: int = Field(default=100, ge=1, le=1_000_000)
    cutoff_m: float = Field(default=2000.0, gt=0.0, le=1e8, description="GOSPA's cutoff c (and the pairing's)")
    order: float = Field(default=2.0, ge=1.0, le=10.0, description="GOSPA's order p")


def _default_trackers() -> list[TrackerEntry]:
    return [TrackerEntry(name="gnn"), TrackerEntry(name="true-association", association="truth")]


class PictureScenario(StrictModel):
    """Many targets seen by one radar (module docstring)."""

    schema_version: SchemaVersion = SCHEMA_VERSION
    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    description: str = ""
    duration_s: float = Field(gt=0.0, le=1e8)
    seed: int = Field(ge=0, lt=2**63, description="root seed of every random draw")
    targets: list[AnyPictureTarget] = Field(default_factory=list, max_length=MAX_TARGETS)
    air_picture: AirPicture | None = Field(default=None, description="every aircraft of a recorded collection too")
    observer: Observer = Field(default_factory=Observer)
    radar: PictureRadar
    origin: Origin | None = Field(default=None, description="geodetic origin of the local frame (optional)")
    trackers: list[TrackerEntry] = Field(default_factory=_default_trackers, min_length=1, max_length=20)
    compare: PictureCompare = Field(default_factory=PictureCompare)
    random_fields: tuple[RandomField, ...] = Field(
        default=(), description="filled by the loader from the targets' fields written as {uniform|normal|choice} "
        "(scenario/picture_draws.py); not written by hand",
    )  # fmt: skip

    def target_names(self) -> list[str]:
        return [t.name or f"target-{i}" for i, t in enumerate(self.targets)]

    def lives(self) -> list[tuple[float, float]]:
        """Each target's ``(appear_s, disappear_s)``, the run's end for an open one."""
        return [(t.appear_s, self.duration_s if t.disappear_s is None else t.disappear_s) for t in self.targets]


class PlotTrackConfig(StrictModel):
    """What ``radar-ekf track`` needs to track a plot file (a picture's unlabelled scans): the
    radar (its noise, P_D and surveillance region, from which the trackers' false-alarm
    density comes), the trackers, the scoring's cutoff and order, and the frame's origin. A
    picture file holds all of it; a file of these keys alone does too."""

    schema_version: SchemaVersion = SCHEMA_VERSION
    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    description: str = ""
    radar: PictureRadar
    origin: Origin | None = Field(default=None, description="geodetic origin of the local frame (optional)")
    trackers: list[TrackerEntry] = Field(default_factory=_default_trackers, min_length=1, max_length=20)
    compare: PictureCompare = Field(default_factory=PictureCompare)


def is_picture(data: Any) -> bool:
    """Whether parsed YAML is a picture of many targets (``targets:`` or ``air_picture:`` at its top level)."""
    return isinstance(data, dict) and (TARGETS_KEY in data or AIR_PICTURE_KEY in data)


def picture_problems(picture: PictureScenario) -> list[tuple[str, str]]:
    """Checks that span fields: each life inside the run and not empty, each target's turns,
    names unique, the clutter's region bounded, the radar's jitter."""
    problems: list[tuple[str, str]] = []
    radar = picture.radar
    problems += sample_count_problems(picture.duration_s, radar.dt_s)
    if radar.time_jitter_s >= radar.dt_s / 2:
        problems.append(("radar.time_jitter_s", f"expected less than dt_s / 2 = {radar.dt_s / 2:g}, "
                         f"got {radar.time_jitter_s:g}"))  # fmt: skip
    names = picture.target_names()
    for i, target in enumerate(picture.targets):
        here = f"targets[{i}]"
        problems += target_problems(here, target, picture.duration_s)
        if names.index(names[i]) != i:
            problems.append((f"{here}.name", f"expected a name no other target has, got {names[i]!r}"))
    problems += mover_problems("observer", picture.observer, picture.duration_s)
    problems += recorded_frame_problems(picture.targets, picture.observer, picture.origin, picture.air_picture)
    if not picture.targets and picture.air_picture is None:
        problems.append(("targets", "expected at least one target, or an air_picture"))
    if picture.observer.gps_sigma_m > 0.0:
        problems.append(("observer.gps_sigma_m", "expected 0 in a picture: its trackers do not model the "
                         "observer's GPS error yet"))  # fmt: skip
    problems += clutter_problems(radar)
    problems += tracker_problems(picture.trackers, radar)
    if radar.clutter is not None:
        expected = radar.clutter.per_scan + len(picture.targets)
        if expected > MAX_DETECTIONS_PER_SCAN:
            problems.append(("radar.clutter.per_scan", f"expected at most {MAX_DETECTIONS_PER_SCAN} detections a "
                             f"scan with the {len(picture.targets)} targets, got {expected:g} on average"))  # fmt: skip
    return problems


FALLBACK_DENSITY = 1e-12  # per m rad^2: the false-alarm density a tracker is given by a radar without clutter


def false_alarm_density(radar: PictureRadar) -> float:
    """beta_FA, the false alarms per m rad^2 of (range, bearing, elevation) that the trackers'
    costs and track score weigh detections against: the clutter's mean a scan over the
    surveillance region's volume (``max_range_m`` x 2 pi x the elevation span, in m rad^2), or
    :data:`FALLBACK_DENSITY` without clutter."""
    coverage = radar.coverage
    if radar.clutter is None or coverage is None or coverage.max_range_m is None:
        return FALLBACK_DENSITY
    span = math.radians(radar.clutter.max_elevation_deg - coverage.min_elevation_deg)
    return max(radar.clutter.per_scan / (coverage.max_range_m * 2.0 * math.pi * span), FALLBACK_DENSITY)


def tracker_problems(trackers: typing.Sequence[TrackerEntry], radar: PictureRadar) -> list[tuple[str, str]]:
    """An M of N with M > N, two trackers of one name, and a track score that could not
    work: without clutter (its false-alarm density would be the fallback's, and every pair a
    confirmed track), or with a new-target density that confirms a lone detection."""
    problems = []
    names = [entry.name for entry in trackers]
    for i, entry in enumerate(trackers):
        if entry.logic == "score":
            problems += _score_problems(f"trackers[{i}]", entry, radar)
        if entry.confirm.hits > entry.confirm.scans:
            problems.append((f"trackers[{i}].confirm.hits", f"expected at most confirm.scans = "
                             f"{entry.confirm.scans} (M of N), got {entry.confirm.hits}"))  # fmt: skip
        if entry.imm is not None:
            problems += _imm_problems(f"trackers[{i}]", entry, entry.imm)
            if entry.association == "jpda":
                problems.append((f"trackers[{i}].imm", "expected no imm with association jpda: the IMM-JPDA is not "
                                 "built yet (an EKF per track, CV or CT)"))  # fmt: skip
        for key in ("hit_threshold", "max_joint_events"):
            if key in entry.model_fields_set and entry.association != "jpda":
                problems.append((f"trackers[{i}].{key}", f"only used with association jpda (this one's is "
                                 f"{entry.association})"))  # fmt: skip
        if names.index(entry.name) != i:
            problems.append((f"trackers[{i}].name", f"expected a name no other tracker has, got {entry.name!r}"))
    return problems


def _imm_problems(here: str, entry: TrackerEntry, imm: TrackImm) -> list[tuple[str, str]]:
    """An IMM per track: its matrices, its models' turn keys, and none of the single filter's
    keys beside it (each model has its own noise and motion; its mode probabilities are its
    response to a manoeuvre, so no Q policy)."""
    problems = imm_matrix_problems(f"{here}.imm", len(imm.models), imm.transition, imm.initial_probabilities)
    names = [m.name for m in imm.models]
    if len(set(names)) != len(names):
        problems.append((f"{here}.imm.models", "expected distinct model names"))
    for m, model in enumerate(imm.models):
        problems += turn_problems(model, f"{here}.imm.models[{m}]")
    single = {"motion": "cv", "q_policy": "fixed", "turn_rate_noise_dps2": None, "initial_turn_rate_sigma_dps": None}
    for key in ("sigma_w_mps2", "window", "rho", "alpha", "q_factor", *single):
        if key in entry.model_fields_set and (key not in single or getattr(entry, key) != single[key]):
            problems.append((f"{here}.{key}", "only used without imm (each IMM model has its own noise and motion)"))
    return problems


def _score_problems(here: str, entry: TrackerEntry, radar: PictureRadar) -> list[tuple[str, str]]:
    if radar.clutter is None or radar.clutter.per_scan <= 0.0:
        return [(f"{here}.logic", "expected radar.clutter: {per_scan: N > 0} with logic: score, whose score weighs "
                 "each detection against the false-alarm density")]  # fmt: skip
    if clutter_problems(radar):
        return []  # the region's own problem says it; the density needs the region
    score = entry.score
    most = false_alarm_density(radar) * (1.0 - score.true_deletion) / score.false_confirmation
    if score.new_target_density >= most:
        return [(f"{here}.score.new_target_density", f"expected below {most:.4g} per m rad^2 (beta_FA (1 - P_TM) / "
                 f"P_FC), or a lone detection would confirm a track, got {score.new_target_density:g}")]  # fmt: skip
    return []


def clutter_problems(radar: PictureRadar) -> list[tuple[str, str]]:
    """The surveillance region of ``clutter: {per_scan}`` bounded: a range and an elevation span."""
    if radar.clutter is None:
        return []
    coverage = radar.coverage
    if coverage is None or coverage.max_range_m is None:
        return [("radar.coverage.max_range_m", "expected with clutter: {per_scan: ...}: the surveillance region's "
                 "range")]  # fmt: skip
    if radar.clutter.max_elevation_deg <= coverage.min_elevation_deg:
        return [("radar.clutter.max_elevation_deg", "expected above coverage.min_elevation_deg = "
                 f"{coverage.min_elevation_deg:g}, got {radar.clutter.max_elevation_deg:g}")]  # fmt: skip
    return []


def load_plot_track_config(path: Path) -> PlotTrackConfig:
    """A plot file's tracking config: a picture file's radar, trackers, compare and origin, or
    a file of those keys alone; the first problem as one :class:`InputError`."""
    data = read_yaml(path)
    source = str(path)
    if is_picture(data):
        picture = picture_from_data(data, source, default_name=path.stem)
        return PlotTrackConfig(name=picture.name, description=picture.description, radar=picture.radar,
                               origin=picture.origin, trackers=picture.trackers, compare=picture.compare)  # fmt: skip
    if not isinstance(data, dict):
        raise InputError(source, "", "expected a mapping of config keys at the top level")
    try:
        config = PlotTrackConfig.model_validate(data)
    except ValidationError as exc:
        errors = sorted(exc.errors(), key=lambda err: err["type"] != "extra_forbidden")
        raise InputError(source, *pydantic_problem(errors[0], PlotTrackConfig)) from None
    problems = clutter_problems(config.radar) + tracker_problems(config.trackers, config.radar)
    if problems:
        raise InputError(source, *problems[0])
    if not config.name:
        config = config.model_copy(update={"name": name_from_stem(path.stem, "track")})
    return config


def is_plot_track_config(data: Any) -> bool:
    """Whether parsed YAML configures the tracking of a plot file: a picture, or ``trackers:``."""
    return is_picture(data) or (isinstance(data, dict) and "trackers" in data)


def picture_from_data(data: Any, source: str, default_name: str = "picture") -> PictureScenario:
    """Validate parsed data as a picture; the first problem as one :class:`InputError`."""
    problems, picture = validate_picture(data, source, default_name)
    if problems:
        raise problems[0]
    assert picture is not None
    return picture


def validate_picture(
    data: Any, source: str, default_name: str = "picture"
) -> tuple[list[InputError], PictureScenario | None]:
    """All problems with ``data`` as a picture, and the picture if none."""
    if not isinstance(data, dict):
        return [InputError(source, "", "expected a mapping of scenario keys at the top level")], None
    data = copy.deepcopy(data)  # the distributions are replaced by their nominal values in the copy
    fields, found = random_fields.extract(data)
    found += outside_targets(fields)
    if found:
        return [InputError(source, path, message) for path, message in found], None
    try:
        picture = PictureScenario.model_validate(data)
    except ValidationError as exc:
        errors = sorted(exc.errors(), key=lambda err: err["type"] != "extra_forbidden")
        return [InputError(source, *pydantic_problem(err, PictureScenario)) for err in errors], None
    problems = [InputError(source, path, message) for path, message in picture_problems(picture)]
    if not problems and fields:
        problems = [InputError(source, path, message) for path, message in
                    random_target_problems(picture.targets, picture.duration_s, picture.seed, fields)]  # fmt: skip
        picture = picture.model_copy(update={"random_fields": tuple(f.model_copy(update={"source": source})
                                                                    for f in fields)})  # fmt: skip
    if problems:
        return problems, None
    if not picture.name:
        picture = picture.model_copy(update={"name": name_from_stem(default_name, "picture")})
    return [], picture


def load_picture(path: Path, overrides: typing.Sequence[str] = ()) -> PictureScenario:
    """Read, override and validate one picture file."""
    data = read_yaml(path)
    if overrides and isinstance(data, dict):
        apply_overrides(data, overrides, str(path), PictureScenario)
    return with_targets_beside(picture_from_data(data, str(path), default_name=path.stem), path)


def with_targets_beside(picture: PictureScenario, path: Path) -> PictureScenario:
    """The picture with its recorded targets' and air picture's relative files read from beside
    its file ``path``."""
    air = picture.air_picture
    moved = None if air is None else air.model_copy(update={"file": beside(air.file, path)})
    return picture.model_copy(update={"targets": with_recordings_beside(picture.targets, path), "air_picture": moved})
