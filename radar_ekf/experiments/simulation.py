"""A scenario's runs simulated: the door through which the truth and the sensor stages see a
scenario. It reads the sections each needs (the target's and the observer's for the truth, the
radar's for the sensor) and hands them arrays and the runs' seeds: the truth (truth/planned.py,
truth/recorded.py) at the scan grid (truth/scan_times.py), the target's wander off its plan,
then the radar's measurements, coverage and false alarms (sensor/). Every random draw comes
from a ``numpy.random.Generator`` made from the scenario's root seed through ``SeedSequence``
(one seed per run, one child stream per kind of draw: scenario/seeds.py), so a run's numbers
never depend on how many runs there are or in which order they are made.
"""

from __future__ import annotations

import functools
import typing
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.geometry import FloatArray, separation_problem
from radar_ekf.scenario.loading import drawn_source, with_values
from radar_ekf.scenario.random_fields import Value, describe_assignment, draw_values
from radar_ekf.scenario.recording import RecordedTarget
from radar_ekf.scenario.schema import Scenario
from radar_ekf.scenario.seeds import PROCESS_NOISE_STREAM, child_stream, run_seed
from radar_ekf.sensor.coverage import seen_by
from radar_ekf.sensor.measure import measured, radar_noise_sigmas, reported_observer
from radar_ekf.truth.planned import (
    observer_path,
    observer_start,
    planned_maneuvers,
    process_noise_offsets,
    target_segments,
    trajectory,
)
from radar_ekf.truth.scan_times import scan_grid

if typing.TYPE_CHECKING:
    from radar_ekf.truth.recorded import RecordedTruth


def maneuver_intervals(scenario: Scenario) -> list[tuple[float, float]]:
    """``(start_s, end_s)`` of each target manoeuvre (end = when the turn is complete); a recorded one's found."""
    if isinstance(scenario.target, RecordedTarget):
        from radar_ekf.truth.maneuvers import found_maneuvers

        truth = recorded(scenario)
        return found_maneuvers(truth.t, truth.velocity, truth.acceleration, scenario.target.active.maneuvers)
    return planned_maneuvers(scenario.target, observer_start(scenario.observer))


def jittered_times(scenario: Scenario) -> FloatArray:
    """The scenario's scan times (truth/scan_times.py): every run of a scenario shares one
    sampling schedule (a recorded target's holes are scans without truth, truth/recorded.py)."""
    return scan_grid(scenario.duration_s, scenario.radar.dt_s, scenario.radar.time_jitter_s, scenario.seed)


def recorded(scenario: Scenario) -> RecordedTruth:
    """A recorded target's truth at the scenario's scans (truth/recorded.py; NaN at its holes),
    of the recording it flies (a realised scenario's, for a drawn flight or start)."""
    from radar_ekf.truth.recorded import recorded_truth

    target = scenario.target
    assert isinstance(target, RecordedTarget) and scenario.frame_origin is not None
    return recorded_truth(target.active, scenario.frame_origin, jittered_times(scenario), target.where)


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
    observer_position = observer_path(scenario.observer, t)
    if isinstance(scenario.target, RecordedTarget):
        truth = recorded(scenario)
        if truth.t.shape != t.shape or not np.array_equal(truth.t, t):
            raise ValueError("a recorded target's truth exists at its own scans only (jittered_times)")
        return truth.position, truth.velocity, observer_position  # NaN at its holes
    segments = target_segments(scenario.target, observer_start(scenario.observer))
    target_position, target_velocity = trajectory(segments, t)
    return target_position, target_velocity, observer_position


def in_coverage(scenario: Scenario, relative: FloatArray, observer_position: FloatArray) -> np.ndarray:
    """Where the scenario's radar sees the target (sensor/coverage.py), its site's altitude
    from the scenario's frame origin (0 without one)."""
    origin = scenario.frame_origin
    return seen_by(scenario.radar.coverage, origin.alt_m if origin is not None else 0.0, relative, observer_position)


def simulate_batch(
    scenario: Scenario, run_indices: typing.Sequence[int], prefix: tuple[int, ...] = ()
) -> BatchSimulation:
    """Truth and noisy measurements of the runs ``run_indices`` of ``scenario``, vectorised
    over runs. Run ``i`` draws from its own streams (``run_seed``; child 0: truth process
    noise, 1: measurement noise, 2: missed detections, 3: GPS error, 5: clutter), so its
    numbers are the same whichever other runs are simulated with it, in whatever order."""
    seeds = [run_seed(scenario.seed, i, prefix) for i in run_indices]
    t = jittered_times(scenario)
    base_position, base_velocity, observer_position = noise_free_truth(scenario, t)
    count = len(seeds)
    target_position = np.broadcast_to(base_position, (count, t.size, 3)).copy()
    target_velocity = np.broadcast_to(base_velocity, (count, t.size, 3)).copy()
    run_maneuvers = [maneuver_intervals(scenario)] * count
    drawn: dict[str, list[Value]] = {f.dotted: [] for f in scenario.random_fields}
    seen = None  # where the radar sees each run's target (a drawn flight's own, its site its own)
    if scenario.is_random:  # each run's own target, from its own draws (random_fields.py)
        origin = observer_start(scenario.observer)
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
    wandering = scenario.target.process_noise_mps2 > 0.0
    if wandering:  # each run's own walk off the plan, from its own stream
        for n, seed in enumerate(seeds):
            walk = child_stream(seed, PROCESS_NOISE_STREAM)
            dr, dv = process_noise_offsets(walk, t, scenario.target.process_noise_mps2)
            target_position[n] += dr
            target_velocity[n] += dv
    relative = target_position - observer_position
    # Every run has the same truth (no process noise, nothing drawn): its range, angles and
    # coverage are computed once, the same floats as row by row.
    shared = not (wandering or scenario.is_random)
    if seen is None:
        seen = in_coverage(scenario, relative[:1] if shared else relative, observer_position)
    seen = np.broadcast_to(seen, (count, t.size))
    radar = scenario.radar
    z, h_true = measured(relative[:1] if shared else relative, seen, seeds, radar)
    observer_used = reported_observer(observer_position, seeds, scenario.observer.gps_sigma_m)
    clutter, clutter_count = None, None
    if radar.clutter is not None:  # false alarms wherever the run has a truth, seen or not
        from radar_ekf.sensor.clutter import false_alarms

        clutter, clutter_count = false_alarms(seeds, h_true, radar_noise_sigmas(radar), radar.clutter)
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
