"""A streaming Monte Carlo: many seeded runs of a scenario (run i from ``SeedSequence(seed)``
child i, or ``spawn_key = (*prefix, i)`` in a sweep cell), simulated, filtered and reduced
chunk by chunk.

Memory is bounded by the chunk, not by the number of runs: a chunk's truth, measurements and
tracks (runs x samples arrays) are dropped once its per-step sums (reduction.py) and per-run
summaries (convergence times, detector figures, failures) are taken. Every number is the same
whatever the chunk size: runs draw from their own streams, per-run figures are computed run by
run, and sums over runs are taken in run order (tests/integration/test_streaming.py writes the
same files with chunks of 7 runs and of the default size).
"""

from __future__ import annotations

import time
import typing
from collections.abc import Callable
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.evaluation.bounds import Bound
from radar_ekf.evaluation.envelope import fail_outside_envelope
from radar_ekf.evaluation.metrics import (
    PARAMETERS,
    PHASES,
    DetectorColumns,
    convergence_by_run,
    detector_columns_by_run,
    parameter_errors,
    target_parameters,
)
from radar_ekf.evaluation.phases import Intervals, run_phase_masks
from radar_ekf.evaluation.reduction import PhaseSums, ProbabilityHistograms, StepSums, run_phase_sums, squared_errors
from radar_ekf.evaluation.track_loss import track_losses
from radar_ekf.experiments.bound_sums import BoundSums
from radar_ekf.experiments.filter_choice import ResolvedFilter, engine_for
from radar_ekf.experiments.filter_runs import run_filter, scenario_filter
from radar_ekf.experiments.simulation import (
    BatchSimulation,
    jittered_times,
    maneuver_intervals,
    simulate_batch,
)
from radar_ekf.experiments.single import filters_to_run, tolerances_of
from radar_ekf.filters.base import FAILURE_REASONS, BatchTrack, FilterSetup
from radar_ekf.filters.initialise import earliest_start
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.clutter import TrackLoss
from radar_ekf.scenario.schema import Scenario, radar_sigmas

CHUNK_BYTES = 96 * 2**20  # working set of one chunk: truth, measurements, a track and its metrics
BYTES_PER_RUN_STEP = 8 * 64  # ~64 float64 per run and sample while a chunk is evaluated (measured)


def default_chunk_runs(steps: int, scenario: Scenario | None = None) -> int:
    """Runs per chunk: as many as fit ``CHUNK_BYTES`` at ``steps`` samples a run, with a
    scenario's clutter padded to its widest scan (the mean plus 6 Poisson sigmas, 24 bytes each)."""
    per_step = BYTES_PER_RUN_STEP
    clutter = None if scenario is None else scenario.radar.clutter
    if scenario is not None and clutter is not None:
        mean = clutter.expected_per_scan(radar_sigmas(scenario.radar))
        per_step += int(24 * (mean + 6.0 * mean**0.5 + 1.0))
    return max(1, CHUNK_BYTES // (per_step * max(steps, 1)))


REDUCERS = 2  # filters whose chunk tracks are reduced side by side (threads)

Progress = Callable[[int, int, str], None]  # (run-filter passes done, in all, what is running)


@dataclass
class FilterSummary:
    """One filter over the N runs of a Monte Carlo batch, reduced: per-step statistics
    (``steps``, from ``sums``) and per-run summaries, each an array (N,)."""

    name: str
    resolved: ResolvedFilter
    t0: float  # phases start here (initialise.earliest_start)
    sums: StepSums
    steps: dict[str, FloatArray]
    convergence: dict[tuple[str, str], FloatArray]  # (phase, parameter) -> (N,), NaN = not converged
    detector: DetectorColumns
    failed_at: np.ndarray  # sample where run n's filter failed, -1 if it did not
    failed_reason: np.ndarray  # filters.base FAILED_* codes
    peak_position_error_m: FloatArray  # largest position error from the first turn's start on (NaN: none)
    modes: ProbabilityHistograms | None  # an IMM's mode probabilities per step
    phases: PhaseSums  # per-phase sums with each run's own phases (compare.csv's RMSEs and ratios)
    maneuver_spans: FloatArray  # (N, manoeuvres, 2): each run's (start, end) times, its own when drawn
    run_phases: FloatArray  # (N, phases, 3): each run's phase sums (reduction.run_phase_sums)
    lost_at: np.ndarray  # (N,) sample from which run n's track is lost (track_loss.py), -1 if never
    regained: np.ndarray  # (N,) a lost run whose last estimate is within the loss distance again
    cpu_seconds: float = 0.0  # of the filtering (all threads and worker processes)
    wall_seconds: float = 0.0

    @property
    def runs(self) -> int:
        return int(self.failed_at.size)

    @property
    def diverged(self) -> np.ndarray:
        return np.asarray(self.failed_at >= 0)

    def failure_names(self) -> np.ndarray:
        """Why each run stopped ("" if it did not)."""
        return np.array([FAILURE_REASONS[int(code)] for code in self.failed_reason])


@dataclass
class FilterAccumulator:
    """What one filter's passes over the chunks leave: :class:`FilterSummary` in the making."""

    resolved: ResolvedFilter
    t: FloatArray
    t0: float
    tolerances: dict[str, float]
    # R's sigmas and the loss rule; None where no report reads loss (its distances cost a CV pass)
    loss: tuple[FloatArray, TrackLoss] | None
    bound_names: tuple[str, ...] = ()
    envelope: TrackLoss | None = None  # the divergence envelope (envelope.py); None: never failed for it
    sums: StepSums = field(init=False)
    phases: PhaseSums = field(init=False)
    modes: ProbabilityHistograms | None = field(init=False, default=None)
    parts: dict[str, list[typing.Any]] = field(init=False)
    cpu_seconds: float = 0.0
    wall_seconds: float = 0.0

    @classmethod
    def for_scenario(
        cls, scenario: Scenario, resolved: ResolvedFilter, t: FloatArray, bound_names: tuple[str, ...] = (),
        measure_loss: bool | None = None,
    ) -> FilterAccumulator:  # fmt: skip
        """Phases start at the earliest time any run's filter can start, whatever the chunk holds;
        track loss measured if ``measure_loss`` (None: in clutter); the envelope always applies."""
        measure = scenario.radar.clutter is not None if measure_loss is None else measure_loss
        loss = (np.array(radar_sigmas(scenario.radar)), scenario.track_loss) if measure else None
        return cls(resolved, t, earliest_start(t, scenario.filter.init), tolerances_of(scenario), loss, bound_names,
                   scenario.track_loss)  # fmt: skip

    def __post_init__(self) -> None:
        self.sums = StepSums(self.t.size)
        self.phases = PhaseSums(self.t.size, self.bound_names)
        if self.resolved.imm is not None:
            self.modes = ProbabilityHistograms(self.t.size, self.resolved.imm.models)
        self.parts = {"convergence": [], "detector": [], "failed_at": [], "reason": [], "peak": [], "maneuvers": [],
                      "run_phases": [], "lost_at": [], "regained": []}  # fmt: skip

    def add(self, batch: BatchSimulation, truth: dict[str, FloatArray], track: BatchTrack, chunk: ChunkFacts) -> None:
        """Reduce one chunk's track (``truth``: the chunk's true course, speed, elevation;
        ``chunk``: its runs' phases and bounds), its runs out of the envelope failed first (envelope.py)."""
        if self.envelope is not None:
            fail_outside_envelope(track, self.envelope.max_speed_mps, self.envelope.max_range_m)
        errors = parameter_errors(target_parameters(track.x), truth)
        squared = squared_errors(batch.filter_truth, track.x, errors)
        valid = np.isfinite(track.x[..., 0]) & batch.has_truth  # no error is scored at a recorded flight's holes
        self.sums.add(valid, squared, track.nees, track.nis, track.maneuver)
        self.phases.add(valid, squared, chunk.phases, chunk.bounds)
        if self.modes is not None and track.mode_probability is not None:
            self.modes.add(track.mode_probability)
        runs = batch.run_maneuvers
        self.parts["convergence"].append(convergence_by_run(self.t, errors, self.tolerances, self.t0, runs))
        self.parts["detector"].append(detector_columns_by_run(self.t, track.window_sum, track.maneuver, runs))
        self.parts["failed_at"].append(track.failed_at.copy())
        self.parts["reason"].append(track.reasons.copy())
        self.parts["peak"].append(peak_position_errors(self.t, squared["position"], runs))
        self.parts["maneuvers"].append(maneuver_array(runs))
        self.parts["run_phases"].append(run_phase_sums(valid, squared, chunk.phases))
        detected = np.isfinite(batch.z[..., 0]) if batch.clutter is None else None  # no clutter: detected scans
        lost_at, regained = track_losses(track.x, batch.filter_truth, track.failed_at, self.loss, detected)
        self.parts["lost_at"].append(lost_at)
        self.parts["regained"].append(regained)

    def convergence(self) -> dict[tuple[str, str], FloatArray]:
        """(phase, parameter) -> each run's convergence time so far (N,), NaN = not converged."""
        # A phase with no sample in a chunk is missing from that chunk's part (all its runs turned
        # before the filter started, say): its runs get NaN there, and a phase is left out only
        # when no run of any chunk has it, so the keys and their order never depend on chunking.
        parts = self.parts["convergence"]
        sizes = [part.size for part in self.parts["failed_at"]]
        present = {key for part in parts for key in part}
        order = [(phase, name) for phase in PHASES for name in (*PARAMETERS, "solution")]
        return {
            key: np.concatenate([part.get(key, np.full(size, np.nan)) for part, size in zip(parts, sizes, strict=True)])
            for key in order
            if key in present
        }

    def summary(self) -> FilterSummary:
        return FilterSummary(
            self.resolved.name, self.resolved, self.t0, self.sums, self.sums.statistics(), self.convergence(),
            DetectorColumns.concatenate(self.parts["detector"]), np.concatenate(self.parts["failed_at"]),
            np.concatenate(self.parts["reason"]), np.concatenate(self.parts["peak"]), self.modes,
            self.phases, padded_concatenate(self.parts["maneuvers"]), np.concatenate(self.parts["run_phases"]),
            np.concatenate(self.parts["lost_at"]), np.concatenate(self.parts["regained"]), self.cpu_seconds,
            self.wall_seconds,
        )  # fmt: skip


def maneuver_array(run_maneuvers: typing.Sequence[Intervals]) -> FloatArray:
    """(runs, manoeuvres, 2): each run's (start, end) times, NaN past its own count (runs of
    drawn flights have different numbers of manoeuvres)."""
    width = max((len(m) for m in run_maneuvers), default=0)
    out = np.full((len(run_maneuvers), width, 2), np.nan)
    for n, intervals in enumerate(run_maneuvers):
        if intervals:
            out[n, : len(intervals)] = intervals
    return out


def padded_concatenate(parts: typing.Sequence[FloatArray]) -> FloatArray:
    """Chunks of :func:`maneuver_array` joined, the narrower padded with NaN: the same array
    whatever the chunking."""
    width = max((p.shape[1] for p in parts), default=0)
    padded = [np.concatenate((p, np.full((p.shape[0], width - p.shape[1], 2), np.nan)), axis=1) for p in parts]
    return np.concatenate(padded) if padded else np.zeros((0, 0, 2))


def peak_position_errors(
    t: FloatArray, position_squared: FloatArray, run_maneuvers: typing.Sequence[Intervals]
) -> FloatArray:
    """Each run's largest position error (m) from its first turn's start on, from the squared
    errors (runs, T); NaN for a run with no estimate there (it failed before: counted among
    the diverged) or without a manoeuvre."""
    out = np.full(position_squared.shape[0], np.nan)
    first_start = np.array([intervals[0][0] if intervals else np.inf for intervals in run_maneuvers])
    after = (t >= first_start[:, None]) & np.isfinite(position_squared)
    has = after.any(axis=1)
    out[has] = np.sqrt(np.max(np.where(after[has], position_squared[has], -np.inf), axis=1))
    return out


def summaries_envelope(scenario: Scenario, filters: dict[str, FilterSummary]) -> Intervals:
    """The manoeuvre times a result reports: the scenario's, or with a drawn turn the span of
    the runs' (per manoeuvre, the earliest start and the latest end)."""
    if not scenario.is_random or not filters:
        return maneuver_intervals(scenario)
    if scenario.is_recorded:  # drawn flights or windows: no manoeuvre is every run's
        return []
    spans = next(iter(filters.values())).maneuver_spans
    return [(float(spans[:, i, 0].min()), float(spans[:, i, 1].max())) for i in range(spans.shape[1])]


@dataclass(frozen=True)
class ChunkFacts:
    """What every filter's reduction of a chunk shares: each run's phase masks (runs, T), and
    each bound's position and velocity per run and step (runs, T), NaN where it has none."""

    phases: dict[str, np.ndarray]
    bounds: dict[str, tuple[FloatArray, FloatArray]]


def true_parameters(scenario: Scenario, batch: BatchSimulation) -> dict[str, FloatArray]:
    """The true course, speed and elevation of each run of ``batch``, (runs, T); without target
    process noise or drawn fields every run has the same truth, computed once (T,) and broadcast."""
    if scenario.target.process_noise_mps2 > 0.0 or scenario.is_random:
        return target_parameters(batch.true_state)
    first = np.concatenate((batch.target_velocity[0], batch.target_position[0] - batch.observer_position), axis=-1)
    return target_parameters(first)


@dataclass
class MonteCarloResult:
    scenario: Scenario
    t: FloatArray
    maneuvers: list[tuple[float, float]]
    runs: int
    engine: str
    filters: dict[str, FilterSummary]
    filter_seconds: float
    prefix: tuple[int, ...] = ()
    chunk_runs: int = 0  # runs per chunk (memory only: no number depends on it)


ChunkHook = Callable[[BatchSimulation, bool], None]  # (the chunk, whether it is the first)


def stream_runs(
    scenario: Scenario,
    runs: int,
    chosen: typing.Sequence[ResolvedFilter],
    engine: str = "fast",
    prefix: tuple[int, ...] = (),
    chunk_runs: int | None = None,
    executor: Executor | None = None,
    workers: int = 1,
    cluster: str | None = None,
    progress: Progress | None = None,
    extra: tuple[int, ChunkHook] | None = None,
    bounds: BoundSums | None = None,
    measure_loss: bool | None = None,
) -> dict[str, FilterSummary]:
    """Simulate, filter with each of ``chosen`` and reduce ``runs`` runs, ``chunk_runs`` at a
    time (default :func:`default_chunk_runs`). ``executor``/``workers``/``cluster``: where the
    reference engine's runs go (filter_runs.run_filter). ``extra = (passes, hook)``: ``hook``
    sees each chunk after the filters (the detector trade-off of compare), counted as
    ``passes`` filter passes in ``progress(done, total, now)``; ``bounds`` gathers each chunk's
    bounds, and each filter's errors are pooled against its ``truth`` bound per phase (loss: as
    :meth:`FilterAccumulator.for_scenario`)."""
    t = jittered_times(scenario)
    size = default_chunk_runs(t.size, scenario) if chunk_runs is None else chunk_runs
    bound_names = tuple(n for n in bounds.names if n != "cv") if bounds is not None else ()
    accumulators = [FilterAccumulator.for_scenario(scenario, r, t, bound_names, measure_loss) for r in chosen]
    t0 = earliest_start(t, scenario.filter.init)
    passes = len(chosen) + (extra[0] if extra else 0)
    done = 0

    def tell(now: str) -> None:
        if progress is not None:
            progress(done, passes * runs, now)

    # A reduction is numpy work on one core where the kernels use them all: filters go in
    # groups of REDUCERS, whose tracks are reduced side by side in threads once the group's
    # kernels are done (numpy releases the GIL), so the cores stay busy, at most REDUCERS
    # tracks are held at a time and the kernels' CPU time is their own. (Simulating the next
    # chunk beside the reductions was measured too: no faster, 15 % more memory.) Each
    # accumulator is fed its chunks in order: no number changes.
    with ThreadPoolExecutor(REDUCERS) as reducers:
        for first in range(0, runs, size):
            batch = simulate_batch(scenario, range(first, min(first + size, runs)), prefix)
            truth = true_parameters(scenario, batch)
            facts = ChunkFacts(run_phase_masks(t, t0, batch.run_maneuvers),
                               bounds.chunk(batch) if bounds is not None else {})  # fmt: skip
            for group in range(0, len(accumulators), REDUCERS):
                tracks = []
                for acc in accumulators[group : group + REDUCERS]:
                    tell(f"{acc.resolved.name} ({engine_for(acc.resolved, engine)})")
                    started = time.perf_counter()
                    _, track, cpu = run_filter(scenario, batch, acc.resolved, engine, executor, workers, cluster,
                                               warm_up=first == 0)  # fmt: skip
                    acc.wall_seconds += time.perf_counter() - started
                    acc.cpu_seconds += cpu  # measured with no reduction running beside it
                    tracks.append((acc, track))
                    done += batch.runs
                pending = [reducers.submit(acc.add, batch, truth, track, facts) for acc, track in tracks]
                for future in pending:
                    future.result()
                tracks.clear()  # the group's tracks are reduced: held no longer than that
                del track
            if extra is not None:
                tell("detector trade-off")
                extra[1](batch, first == 0)
                done += extra[0] * batch.runs
            del batch, truth, facts  # the chunk's arrays go before the next one is made
    tell("done")
    return {acc.resolved.name: acc.summary() for acc in accumulators}


def run_monte_carlo(
    scenario: Scenario,
    runs: int,
    engine: str = "fast",
    prefix: tuple[int, ...] = (),
    filters_wanted: typing.Sequence[str | ResolvedFilter] | None = None,
    chunk_runs: int | None = None,
    progress: Progress | None = None,
) -> MonteCarloResult:
    """``runs`` seeded runs, each filtered by every configured filter of ``radar-ekf run``
    (or by ``filters_wanted``: ``adaptive_q``, ``fixed_q`` or resolved compare filters)."""
    wanted = list(filters_to_run(scenario)) if filters_wanted is None else list(filters_wanted)
    chosen = [scenario_filter(scenario, f) if isinstance(f, str) else f for f in wanted]
    filters = stream_runs(scenario, runs, chosen, engine, prefix, chunk_runs, progress=progress)
    t = jittered_times(scenario)
    size = default_chunk_runs(t.size, scenario) if chunk_runs is None else chunk_runs
    seconds = sum(f.wall_seconds for f in filters.values())
    return MonteCarloResult(
        scenario, t, summaries_envelope(scenario, filters), runs, engine, filters, seconds, prefix, min(size, runs)
    )


def setups_and_track(
    scenario: Scenario, batch: BatchSimulation, name: str, engine: str
) -> tuple[list[FilterSetup], BatchTrack]:
    """``adaptive_q`` or ``fixed_q`` over every run of ``batch``, the whole track kept (for
    tests and notebooks that look at single runs; the Monte Carlo keeps none)."""
    setups, track, _ = run_filter(scenario, batch, scenario_filter(scenario, name), engine)
    return setups, track


def summarise_track(
    scenario: Scenario, batch: BatchSimulation, resolved: ResolvedFilter, track: BatchTrack
) -> FilterSummary:
    """The :class:`FilterSummary` of one track over the whole of ``batch`` (one chunk)."""
    accumulator = FilterAccumulator.for_scenario(scenario, resolved, batch.t)
    facts = ChunkFacts(run_phase_masks(batch.t, accumulator.t0, batch.run_maneuvers), {})
    accumulator.add(batch, target_parameters(batch.true_state), track, facts)
    return accumulator.summary()


def pooled_bounds(
    scenario: Scenario, runs: int, prefix: tuple[int, ...] = (), chunk_runs: int | None = None
) -> list[Bound]:
    """:class:`BoundSums` over ``runs`` runs without filtering them (the API's Monte Carlo bounds)."""
    t = jittered_times(scenario)
    sums = BoundSums(scenario, t, prefix)
    if sums.fixed is None:
        size = default_chunk_runs(t.size, scenario) if chunk_runs is None else chunk_runs
        for first in range(0, runs, size):
            sums.chunk(simulate_batch(scenario, range(first, min(first + size, runs)), prefix))
    return sums.bounds()
