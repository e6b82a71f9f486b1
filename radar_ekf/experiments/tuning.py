"""What one trial of ``radar-ekf tune`` computes, wherever it runs (this process, a pool worker,
a Dask worker): the study's tuning runs filtered with the trial's settings and reduced to its
objectives. Optuna's side (proposals, storage, pruning decisions) is experiments/tuning_study.py.

Common random numbers: the tuning runs (runs 0 .. runs-1 of the scenario's seed) are simulated
once per process, with their phases and bounds, and every trial filters those same runs, so two
trials differ by their settings alone (:class:`TuningRuns`). A setting of the scenario's own
``filter`` section (``scenario.filter.*``: sigma_w, the initialisation, P0) changes when each
run's filter starts and the bounds' P0, so those are made again for it; what is simulated never
changes. Objectives (:func:`objective_value`), each minimised:

- ``worst_ratio``: the largest RMSE over the ``truth`` bound over the phases (before, during,
  after the manoeuvre) and over position and velocity (compare.csv's ``*_rmse_over_bound``);
- ``anees``: ``|ANEES / 6 - 1|`` pooled over the settled steps, how far the filter's own
  covariance is from its errors (Chen, Heckman, Julier and Ahmed, Fusion 2018, use NEES costs);
- ``reference``: the distance of the median convergence times from the scenario's
  ``reference:`` table (the paper's Table 2), :func:`reference_distance`;
- ``{quantity, phase}``: one figure of compare.csv in one phase.

A setting that loses any tuning run (a filter failure), or whose values the scenario refuses
together (each range's ends are checked when the study is read, one path at a time), scores
``inf``: it is not a candidate.
Pruning: the runs are filtered in (at least) :data:`PRUNING_STEPS` chunks; after each but the
last the first objective over the runs so far is compared with the threshold the study sent
for that chunk (:func:`is_pruned`).
"""

from __future__ import annotations

import math
import time
import typing
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.evaluation.metrics import PARAMETERS, time_quantiles
from radar_ekf.evaluation.phases import PHASE_NAMES, run_phase_masks
from radar_ekf.evaluation.reduction import PhaseSums
from radar_ekf.experiments.bound_sums import BoundSums
from radar_ekf.experiments.filter_choice import ResolvedFilter, resolve_filter
from radar_ekf.experiments.filter_runs import run_filter
from radar_ekf.experiments.monte_carlo import (
    ChunkFacts,
    FilterAccumulator,
    default_chunk_runs,
    true_parameters,
)
from radar_ekf.experiments.simulation import BatchSimulation, jittered_times, simulate_batch
from radar_ekf.filters.initialise import earliest_start
from radar_ekf.scenario.filter_entries import FilterEntry
from radar_ekf.scenario.schema import Reference, Scenario
from radar_ekf.scenario.study import Objective, QuantityObjective
from radar_ekf.scenario.study_loading import with_values

Value = float | int | str
PRUNING_STEPS = 4  # the tuning runs in (at least) this many chunks: a trial's objective so far after each
REFERENCE_PHASES = ("before_maneuver", "after_maneuver")


@dataclass
class TuningRuns:
    """Runs ``first .. first + count - 1`` of a scenario, simulated once and kept with their
    phases and bounds: every trial filters these same runs (common random numbers)."""

    scenario: Scenario
    first: int
    count: int
    chunk_count: int = 1  # at least this many chunks (a trial's objective so far after each, for pruning)
    t: np.ndarray = field(init=False)
    chunks: list[tuple[BatchSimulation, dict[str, np.ndarray]]] = field(init=False)
    _facts: OrderedDict[str, list[ChunkFacts]] = field(init=False, default_factory=OrderedDict)

    def __post_init__(self) -> None:
        self.t = jittered_times(self.scenario)
        size = min(default_chunk_runs(self.t.size, self.scenario), -(-self.count // self.chunk_count))
        self.chunks = []
        for start in range(self.first, self.first + self.count, size):
            batch = simulate_batch(self.scenario, range(start, min(start + size, self.first + self.count)))
            self.chunks.append((batch, true_parameters(self.scenario, batch)))

    def facts(self, scenario: Scenario) -> list[ChunkFacts]:
        """Each chunk's phases and bounds for ``scenario`` (the runs' own, or with a tuned
        ``filter`` section: its initialisation moves each run's start and P0, its sigma_w the
        ``cv`` bound); the last few kept."""
        key = scenario.filter.model_dump_json()
        if key not in self._facts:
            t0 = earliest_start(self.t, scenario.filter.init)
            bounds = BoundSums(scenario, self.t)
            self._facts[key] = [ChunkFacts(run_phase_masks(self.t, t0, batch.run_maneuvers), bounds.chunk(batch))
                                for batch, _ in self.chunks]  # fmt: skip
            while len(self._facts) > 4:
                self._facts.popitem(last=False)
        return self._facts[key]

    def reduced(self, resolved: ResolvedFilter, scenario: Scenario | None = None) -> FilterAccumulator:
        """``resolved`` over every run, reduced as compare reduces it (the same numbers,
        whatever the chunks: monte_carlo.py)."""
        *_, accumulator = self.accumulated(resolved, scenario)
        return accumulator

    def accumulated(
        self, resolved: ResolvedFilter, scenario: Scenario | None = None
    ) -> typing.Iterator[FilterAccumulator]:
        """The reduction of the runs filtered so far, after each chunk (the same object, grown);
        ``scenario``: the study's with the trial's own ``filter``/``detector`` sections."""
        scenario = self.scenario if scenario is None else scenario
        accumulator = FilterAccumulator.for_scenario(scenario, resolved, self.t, ("truth",))
        for n, ((batch, truth), facts) in enumerate(zip(self.chunks, self.facts(scenario), strict=True)):
            _, track, _ = run_filter(scenario, batch, resolved, "fast", warm_up=n == 0)
            accumulator.add(batch, truth, track, facts)
            yield accumulator


def objective_value(reduced: FilterAccumulator, objective: Objective, scenario: Scenario) -> float:
    """One objective for one filter's runs so far (module docstring); ``inf`` if a run failed
    or the objective has nothing to measure yet (a phase no run has reached: NaN would make
    Optuna fail the trial)."""
    value = _objective_value(reduced, objective, scenario)
    return math.inf if math.isnan(value) else value


def _objective_value(reduced: FilterAccumulator, objective: Objective, scenario: Scenario) -> float:
    if any((part >= 0).any() for part in reduced.parts["failed_at"]):
        return math.inf
    phases = reduced.phases
    if objective == "worst_ratio":
        ratios = [phases.over_bound(p, "truth", q) for p in PHASE_NAMES for q in phases.QUANTITIES]
        finite = [r for r in ratios if math.isfinite(r)]
        return max(finite) if finite else math.inf
    if objective == "anees":
        sums = reduced.sums
        total, count = sums.consistency["anees"]
        settled = np.zeros(sums.steps, dtype=bool)
        for phase in PHASE_NAMES:
            settled |= phases.in_phase[phase]
        n = int(count[settled].sum())
        return abs(float(total[settled].sum()) / n / 6.0 - 1.0) if n else math.inf
    if objective == "reference":
        assert scenario.reference is not None  # load_study refuses the objective without one
        return reference_distance(median_convergence(reduced), scenario.reference, scenario.radar.dt_s)
    assert isinstance(objective, QuantityObjective)
    quantity, _, over = objective.quantity.partition("_rmse")
    if over:
        return phases.over_bound(objective.phase, "truth", quantity)
    return phases.pooled_rmse(objective.phase, quantity)


def median_convergence(reduced: FilterAccumulator) -> dict[tuple[str, str], float | None]:
    """(phase, parameter) -> the median convergence time over the runs (None: not converged in
    half of them), as the run and compare tables give it (metrics.time_quantiles)."""
    return {key: time_quantiles(times)["median_s"] for key, times in reduced.convergence().items()}


def reference_distance(medians: dict[tuple[str, str], float | None], reference: Reference, dt: float) -> float:
    """``sqrt(mean(ln(ours / paper)^2))`` over the reference table's given cells: the RMS factor
    (in logs) between our median convergence times and the paper's, so a 2 s time missed by
    2 s counts as much as a 460 s one missed by 460 s. Both times are floored at one scan
    interval ``dt`` (no time is resolved finer). ``inf`` when a median is not converged."""
    terms = []
    for phase in REFERENCE_PHASES:
        table = getattr(reference, phase)
        for parameter in (*PARAMETERS, "solution"):
            paper = getattr(table, f"{parameter}_s")
            if paper is None or (phase, parameter) not in medians:
                continue
            ours = medians[(phase, parameter)]
            if ours is None:
                return math.inf
            terms.append(math.log(max(ours, dt) / max(paper, dt)) ** 2)
    return math.sqrt(sum(terms) / len(terms)) if terms else math.inf


def ratio_table(phases: PhaseSums) -> dict[tuple[str, str], float]:
    """(phase, position|velocity) -> RMSE over the truth bound."""
    return {(p, q): phases.over_bound(p, "truth", q) for p in PHASE_NAMES for q in phases.QUANTITIES}


def pooled_bound(phases: PhaseSums) -> dict[tuple[str, str], float]:
    """The truth bound pooled over the cells of each phase, sqrt(mean bound^2)."""
    out = {}
    for p in PHASE_NAMES:
        steps = phases.in_phase[p]
        count = int(phases.covered[(p, "truth")][steps].sum())
        for q in phases.QUANTITIES:
            total = float(phases.bounded[(p, "truth", f"bound_{q}")][steps].sum())
            out[(p, q)] = math.sqrt(total / count) if count else math.nan
    return out


@dataclass(frozen=True)
class TrialTask:
    """One trial, as sent to wherever it runs: the study's scenario (what is simulated), the
    entry, the trial's values, the objectives, the tuning runs and the pruning thresholds
    (chunk -> the value past which the trial stops there; none for a Pareto study)."""

    scenario: Scenario
    entry: FilterEntry
    values: dict[str, Value]
    objectives: tuple[Objective, ...]
    runs: int
    thresholds: dict[int, float]


@dataclass(frozen=True)
class TrialOutcome:
    steps: list[float]  # the first objective after each chunk
    values: tuple[float, ...] | None  # every objective over all the runs; None: pruned
    seconds: float


def written(value: float) -> float:
    """``value`` at the 7 significant digits trials.csv writes: what Optuna is told, so that a
    last-bit difference between CPUs changes a proposal only where it crosses a rounding."""
    return float(f"{value:.7g}") if math.isfinite(value) else value


def is_pruned(steps: list[float], threshold: float | None) -> bool:
    """Optuna's median rule (MedianPruner): stop when the trial's best value so far (as
    :func:`written`) is worse than the threshold, the median of the finished trials' values at
    this chunk."""
    return threshold is not None and written(min(steps)) > threshold


_RUNS: OrderedDict[tuple[str, int], TuningRuns] = OrderedDict()  # this process's tuning runs, per study


def tuning_runs(scenario: Scenario, count: int) -> TuningRuns:
    """The tuning runs of ``scenario``, simulated once in this process (a pool or Dask worker
    keeps them for every trial it gets: the same floats wherever they are made)."""
    key = (scenario.model_dump_json(exclude={"filter", "detector"}), count)
    if key not in _RUNS:
        _RUNS[key] = TuningRuns(scenario, 0, count, PRUNING_STEPS)
        while len(_RUNS) > 2:
            _RUNS.popitem(last=False)
    return _RUNS[key]


def evaluate_trial(task: TrialTask) -> TrialOutcome:
    """Filter the tuning runs with the trial's values, chunk by chunk, stopping at a chunk where
    :func:`is_pruned`; the objectives over all the runs if it was not."""
    started = time.perf_counter()
    runs = tuning_runs(task.scenario, task.runs)
    try:
        scenario, entry = with_values(task.scenario, task.entry, task.values, "space")
    except InputError:  # a combination of values the scenario refuses (the ends were checked one by one)
        return TrialOutcome([math.inf], tuple(math.inf for _ in task.objectives), time.perf_counter() - started)
    resolved = resolve_filter(scenario, entry)
    steps: list[float] = []
    last = len(runs.chunks) - 1
    for step, reduced in enumerate(runs.accumulated(resolved, scenario)):
        steps.append(objective_value(reduced, task.objectives[0], scenario))
        if step < last and is_pruned(steps, task.thresholds.get(step)):
            return TrialOutcome(steps, None, time.perf_counter() - started)
    values = (steps[-1], *(objective_value(reduced, o, scenario) for o in task.objectives[1:]))
    return TrialOutcome(steps, values, time.perf_counter() - started)
