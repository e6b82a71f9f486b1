"""Truth trajectories (legs and exact constant-rate turns), observer motion and noisy radar
measurements. Every random draw comes from a ``numpy.random.Generator`` made from the
scenario's root seed through ``SeedSequence`` (one child per Monte Carlo run, then one
stream for truth process noise and one for measurement noise), so a run's numbers never
depend on how many runs there are or in which order they are made.
"""

from __future__ import annotations

import functools
import typing
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.geometry import (
    FloatArray,
    cartesian_to_polar,
    polar_to_cartesian,
    separation_problem,
    wrap_pi,
)
from radar_ekf.kinematics import Segment, plan_segments, trajectory
from radar_ekf.sampling import scan_grid
from radar_ekf.scenario.loading import drawn_source, with_values
from radar_ekf.scenario.random_fields import Value, describe_assignment, draw_values
from radar_ekf.scenario.recording import RecordedTarget
from radar_ekf.scenario.schema import Observer, Scenario, Target

CLUTTER_STREAM = 5  # the child of a run's seed its false alarms draw from (random fields draw from 4)

if typing.TYPE_CHECKING:
    from radar_ekf.recorded.truth import RecordedTruth


def maneuver_intervals(scenario: Scenario) -> list[tuple[float, float]]:
    """``(start_s, end_s)`` of each target manoeuvre (end = when the turn is complete); a recorded one's found."""
    if isinstance(scenario.target, RecordedTarget):
        from radar_ekf.recorded.maneuvers import found_maneuvers

        truth = recorded(scenario)
        return found_maneuvers(truth.t, truth.velocity, truth.acceleration, scenario.target.active.maneuvers)
    segs = target_segments(scenario.target, observer_start(scenario.observer))
    starts = [m.start_s for m in scenario.target.maneuvers]
    turns = {seg.t_start: seg.t_end for seg in segs if seg.omega != 0.0}
    return [(s, turns.get(s, s)) for s in starts]


def observer_start(observer: Observer) -> FloatArray:
    return np.array([observer.start.x_m, observer.start.y_m, observer.start.z_m])


def recorded(scenario: Scenario) -> RecordedTruth:
    """A recorded target's truth at the scenario's scans (recorded/truth.py; NaN at its holes),
    of the recording it flies (a realised scenario's, for a drawn flight or start)."""
    from radar_ekf.recorded.truth import recorded_truth

    target = scenario.target
    assert isinstance(target, RecordedTarget) and scenario.frame_origin is not None
    return recorded_truth(target.active, scenario.frame_origin, scan_grid(scenario), target.where)


def target_segments(target: Target | RecordedTarget, observer_origin: FloatArray) -> list[Segment]:
    """The target starts at ``initial range, bearing, elevation`` from the observer's start."""
    if isinstance(target, RecordedTarget):
        raise TypeError("a recorded target has no legs and turns: its truth comes from recorded()")
    offset = polar_to_cartesian(
        target.initial_range_m, np.radians(target.initial_bearing_deg), np.radians(target.initial_elevation_deg)
    )
    return plan_segments(
        observer_origin + offset, target.course_deg, target.speed_mps, target.climb_rate_mps, target.maneuvers
    )


def run_seed(root_seed: int, run_index: int, prefix: tuple[int, ...] = ()) -> np.random.SeedSequence:
    """The seed of Monte Carlo run ``run_index``: ``SeedSequence(root).spawn(N)[run_index]``
    for any ``N > run_index``, made directly so it does not depend on ``N``. A sweep passes its
    cell index as ``prefix``, so each cell has streams of its own: ``spawn_key = (cell, run)``."""
    return np.random.SeedSequence(entropy=root_seed, spawn_key=(*prefix, run_index))


@dataclass(frozen=True)
class Simulation:
    """Truth and measurements of one run, one row per sample time.

    ``z`` holds range (m), bearing (rad, (-pi, pi]) and elevation (rad) with noise; a row of
    NaN is a missed detection. ``observer_position`` is where the radar truly was (the
    measurements are taken from there); ``observer_used`` is the position the filter is given
    (the same unless the scenario adds GPS error, ``observer.gps_sigma_m``).
    """

    t: FloatArray
    observer_position: FloatArray
    target_position: FloatArray
    target_velocity: FloatArray
    z: FloatArray
    maneuvers: list[tuple[float, float]]
    seed: np.random.SeedSequence
    observer_used: FloatArray
    drawn: dict[str, Value] = field(default_factory=dict)  # this run's drawn fields (dotted path -> value)
    clutter: FloatArray | None = None  # (T, M, 3) false alarms, NaN past clutter_count (clutter.py)
    clutter_count: np.ndarray | None = None  # (T,)

    @property
    def detected(self) -> np.ndarray:
        """Rows with a measurement (False: a missed detection)."""
        return np.asarray(np.isfinite(self.z).all(axis=1))

    @property
    def relative_position(self) -> FloatArray:
        """Target relative to the true observer (the geometry the radar sees)."""
        rel: FloatArray = self.target_position - self.observer_position
        return rel

    @property
    def true_state(self) -> FloatArray:
        """Truth ``[v, r]`` (T, 6), r relative to the true observer: for course, speed, elevation."""
        return np.hstack((self.target_velocity, self.relative_position))

    @property
    def filter_truth(self) -> FloatArray:
        """Truth in the filter's own frame, ``[v, target - observer_used]`` (T, 6): the filter's
        absolute target estimate is ``observer_used + r``, so its error and NEES are taken here."""
        return np.hstack((self.target_velocity, self.target_position - self.observer_used))


def process_noise_offsets(rng: np.random.Generator, t: FloatArray, sigma: float) -> tuple[FloatArray, FloatArray]:
    """Position and velocity offsets of a discrete white-noise-acceleration walk.

    ``dv(k+1) = dv(k) + a(k) dt``, ``dr(k+1) = dr(k) + dv(k) dt + a(k) dt^2 / 2`` with
    ``a(k) ~ N(0, sigma^2 I)`` and ``dt = t(k+1) - t(k)``: the truth model the filter's
    ``Gamma w`` assumes (eq. 2, 9).
    """
    count = t.size
    if sigma == 0.0 or count < 2:
        return np.zeros((count, 3)), np.zeros((count, 3))
    dt = np.diff(t)[:, None]
    accel = rng.normal(0.0, sigma, size=(count - 1, 3))
    dv = np.vstack((np.zeros((1, 3)), np.cumsum(accel * dt, axis=0)))
    dr_steps = dv[:-1] * dt + 0.5 * accel * dt**2
    dr = np.vstack((np.zeros((1, 3)), np.cumsum(dr_steps, axis=0)))
    return dr, dv


def jittered_times(scenario: Scenario) -> FloatArray:
    """Sample times, each (but the first) moved by a uniform draw in ``[-j, j]``,
    ``j = radar.time_jitter_s`` (< dt / 2, so the order holds). The draw comes from the
    scenario's seed alone: every run of a scenario shares one sampling schedule (a recorded
    target's holes are scans without truth, recorded/truth.py)."""
    return scan_grid(scenario)


def _child(seed: np.random.SeedSequence, index: int) -> np.random.Generator:
    """Generator of child ``index`` of ``seed``, the same as ``seed.spawn(n)[index]`` for any n."""
    return np.random.default_rng(np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, index)))


@dataclass(frozen=True)
class BatchSimulation:
    """Truth and measurements of many runs of one scenario: ``(N, T, ...)`` arrays.

    The observer's true motion and the sample times are shared by all runs; the target's truth
    differs between runs only when ``target.process_noise_mps2`` > 0, the observer position
    the filter uses only when ``observer.gps_sigma_m`` > 0. A recorded target's truth is NaN
    at its holes (:attr:`has_truth`), where nothing is measured and no error is scored.
    """

    t: FloatArray
    observer_position: FloatArray  # (T, 3), true
    target_position: FloatArray  # (N, T, 3)
    target_velocity: FloatArray  # (N, T, 3)
    z: FloatArray  # (N, T, 3), NaN rows = missed detections
    run_maneuvers: list[list[tuple[float, float]]]  # each run's (start, end) of its manoeuvres
    seeds: list[np.random.SeedSequence]
    observer_used: FloatArray  # (N, T, 3)
    drawn: dict[str, list[Value]] = field(default_factory=dict)  # dotted path -> each run's draw
    seen: np.ndarray | None = None  # (N, T): where the radar sees the target (coverage, truth), if known
    clutter: FloatArray | None = None  # (N, T, M, 3): each scan's false alarms, NaN past clutter_count
    clutter_count: np.ndarray | None = None  # (N, T)

    @property
    def runs(self) -> int:
        return len(self.seeds)

    @property
    def has_truth(self) -> np.ndarray:
        """(N, T): where the run has a truth (False at a recorded flight's holes)."""
        return np.asarray(np.isfinite(self.target_position[..., 0]))

    @functools.cached_property
    def true_state(self) -> FloatArray:
        """Truth ``[v, r]``, (N, T, 6), r relative to the true observer."""
        return np.concatenate((self.target_velocity, self.target_position - self.observer_position), axis=-1)

    @functools.cached_property
    def filter_truth(self) -> FloatArray:
        """Truth in the filter's frame, ``[v, target - observer_used]``, (N, T, 6): made once
        per batch (every filter's error and NEES is taken against it)."""
        return np.concatenate((self.target_velocity, self.target_position - self.observer_used), axis=-1)

    def select(self, indices: typing.Sequence[int]) -> BatchSimulation:
        """The runs ``indices`` of this batch, as a batch."""
        idx = np.asarray(indices, dtype=np.int64)
        return BatchSimulation(
            self.t, self.observer_position, self.target_position[idx], self.target_velocity[idx], self.z[idx],
            [self.run_maneuvers[i] for i in idx], [self.seeds[i] for i in idx], self.observer_used[idx],
            {path: [values[i] for i in idx] for path, values in self.drawn.items()},
            None if self.seen is None else self.seen[idx],
            None if self.clutter is None else self.clutter[idx],
            None if self.clutter_count is None else self.clutter_count[idx],
        )  # fmt: skip

    def run(self, i: int) -> Simulation:
        """Run ``i`` of the batch as a single-run :class:`Simulation`."""
        return Simulation(
            self.t,
            self.observer_position,
            self.target_position[i],
            self.target_velocity[i],
            self.z[i],
            self.run_maneuvers[i],
            self.seeds[i],
            self.observer_used[i],
            {path: values[i] for path, values in self.drawn.items()},
            None if self.clutter is None else self.clutter[i],
            None if self.clutter_count is None else self.clutter_count[i],
        )


def noise_free_truth(scenario: Scenario, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The target's position and velocity and the observer's position ``(T, 3)`` at ``t``, as
    planned: legs and turns, without the target's process noise (every run's mean path)."""
    origin = observer_start(scenario.observer)
    obs = scenario.observer
    observer_position, _ = trajectory(
        plan_segments(origin, obs.course_deg, obs.speed_mps, obs.climb_rate_mps, obs.maneuvers), t
    )
    if isinstance(scenario.target, RecordedTarget):
        truth = recorded(scenario)
        if truth.t.shape != t.shape or not np.array_equal(truth.t, t):
            raise ValueError("a recorded target's truth exists at its own scans only (jittered_times)")
        return truth.position, truth.velocity, observer_position  # NaN at its holes
    target_position, target_velocity = trajectory(target_segments(scenario.target, origin), t)
    return target_position, target_velocity, observer_position


def in_coverage(scenario: Scenario, relative: FloatArray, observer_position: FloatArray) -> np.ndarray:
    """Where the radar sees the target (recorded/coverage.py): everywhere it is (not at a
    recorded flight's holes) without ``radar.coverage``."""
    coverage = scenario.radar.coverage
    if coverage is None:
        return np.asarray(np.isfinite(relative[..., 0]))
    from radar_ekf.recorded.coverage import visible

    origin = scenario.frame_origin
    height = (origin.alt_m if origin is not None else 0.0) + observer_position[..., 2]
    return visible(relative, height, coverage)


def simulate_batch(
    scenario: Scenario, run_indices: typing.Sequence[int], prefix: tuple[int, ...] = ()
) -> BatchSimulation:
    """Truth and noisy measurements of the runs ``run_indices`` of ``scenario``, vectorised
    over runs. Run ``i`` draws from its own streams (``run_seed``; child 0: truth process
    noise, 1: measurement noise, 2: missed detections, 3: GPS error, 5: clutter), so its
    numbers are the same whichever other runs are simulated with it, in whatever order."""
    seeds = [run_seed(scenario.seed, i, prefix) for i in run_indices]
    t = jittered_times(scenario)
    obs = scenario.observer
    base_position, base_velocity, observer_position = noise_free_truth(scenario, t)
    radar = scenario.radar
    sigmas = np.array([radar.sigma_range_m, np.radians(radar.sigma_bearing_deg), np.radians(radar.sigma_elevation_deg)])
    count = len(seeds)
    target_position = np.broadcast_to(base_position, (count, t.size, 3)).copy()
    target_velocity = np.broadcast_to(base_velocity, (count, t.size, 3)).copy()
    run_maneuvers = [maneuver_intervals(scenario)] * count
    drawn: dict[str, list[Value]] = {f.dotted: [] for f in scenario.random_fields}
    seen = None  # where the radar sees each run's target (a drawn flight's own, its site its own)
    if scenario.is_random:  # each run's own target, from its own draws (random_fields.py)
        origin = observer_start(obs)
        run_maneuvers = []
        seen = np.empty((count, t.size), dtype=bool) if scenario.is_recorded else None
        for n, seed in enumerate(seeds):
            values = draw_values(scenario.random_fields, seed)
            realised = with_values(scenario, values, f"run {seed.spawn_key[-1]}")  # = realised_scenario(...)
            if seen is not None:  # a recorded target has no process noise: its truth is this
                target_position[n], target_velocity[n], _ = noise_free_truth(realised, t)
                seen[n] = in_coverage(realised, target_position[n] - observer_position, observer_position)
            else:
                target_position[n], target_velocity[n] = trajectory(target_segments(realised.target, origin), t)
            problem = separation_problem(t, target_position[n] - observer_position)
            if seen is not None and seen[n].sum() < 2:
                problem = f"expected the target in the radar's coverage at two scans at least, got {int(seen[n].sum())}"
            if problem is not None:  # a rare draw the file's check missed: the run cannot be measured
                where = f"run {seed.spawn_key[-1]} drew {describe_assignment(values)}"
                raise InputError(drawn_source(scenario), "target", f"{problem} ({where})")
            run_maneuvers.append(maneuver_intervals(realised))
            for f in scenario.random_fields:
                drawn[f.dotted].append(values[f.path])
    unit_noise = np.empty((count, t.size, 3))
    missed = np.zeros((count, t.size), dtype=bool)
    observer_used = np.broadcast_to(observer_position, (count, t.size, 3)).copy()
    wandering = scenario.target.process_noise_mps2 > 0.0
    for n, seed in enumerate(seeds):  # one set of streams per run; the arithmetic below is batched
        if wandering:
            dr, dv = process_noise_offsets(_child(seed, 0), t, scenario.target.process_noise_mps2)
            target_position[n] += dr
            target_velocity[n] += dv
        # standard_normal into the row: the draws normal(0, 1) would make, without a copy
        _child(seed, 1).standard_normal(out=unit_noise[n])
        if radar.p_detect < 1.0:
            missed[n] = _child(seed, 2).random(t.size) >= radar.p_detect
        if obs.gps_sigma_m > 0.0:
            observer_used[n] += _child(seed, 3).normal(0.0, obs.gps_sigma_m, size=(t.size, 3))
    relative = target_position - observer_position
    # Every run has the same truth (no process noise, nothing drawn): its range, angles and
    # coverage are computed once, the same floats as row by row.
    shared = not (wandering or scenario.is_random)
    h_true = cartesian_to_polar(relative[:1] if shared else relative)
    z = h_true + unit_noise * sigmas
    z[..., 1] = wrap_pi(z[..., 1])
    z[missed] = np.nan
    if seen is None:
        seen = in_coverage(scenario, relative[:1] if shared else relative, observer_position)
    seen = np.broadcast_to(seen, (count, t.size))
    z[~seen] = np.nan  # outside coverage (or in a recorded flight's hole): no detection
    clutter, clutter_count = None, None
    if radar.clutter is not None:  # false alarms wherever the run has a truth, seen or not
        from radar_ekf.clutter import draw_scan_clutter, padded

        scans = [draw_scan_clutter(_child(seed, CLUTTER_STREAM), h_true[0 if shared else n], sigmas, radar.clutter)
                 for n, seed in enumerate(seeds)]  # fmt: skip
        clutter_count = np.stack([counts for _, counts in scans]) if scans else np.zeros((0, t.size), dtype=np.int64)
        clutter = padded([points for points, _ in scans], clutter_count)
    return BatchSimulation(
        t, observer_position, target_position, target_velocity, z, run_maneuvers, seeds, observer_used, drawn, seen,
        clutter, clutter_count,
    )  # fmt: skip


def realised_scenario(scenario: Scenario, seed: np.random.SeedSequence) -> Scenario:
    """The scenario as run ``seed`` draws it (itself if nothing is random)."""
    return with_values(scenario, draw_values(scenario.random_fields, seed)) if scenario.is_random else scenario


def planned_targets(scenario: Scenario, batch: BatchSimulation) -> tuple[FloatArray, FloatArray]:
    """Each run's planned target motion, position and velocity (N, T, 3): its drawn legs and
    turns without the target's process noise (what the bounds follow)."""
    if scenario.target.process_noise_mps2 == 0.0:  # the truth is the plan: no need to draw and plan again
        return batch.target_position, batch.target_velocity
    origin = observer_start(scenario.observer)
    position = np.empty((batch.runs, batch.t.size, 3))
    velocity = np.empty_like(position)
    for n, seed in enumerate(batch.seeds):
        segments = target_segments(realised_scenario(scenario, seed).target, origin)
        position[n], velocity[n] = trajectory(segments, batch.t)
    return position, velocity


def simulate(scenario: Scenario, run_index: int = 0) -> Simulation:
    """Truth and noisy measurements of run ``run_index`` of ``scenario``."""
    return simulate_batch(scenario, [run_index]).run(0)
