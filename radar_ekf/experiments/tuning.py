"""``radar-ekf tune``: a filter entry's settings searched with Optuna against the bound.

Common random numbers: the study's tuning runs (runs 0 .. runs-1 of the scenario's seed) are
simulated once, with their phases and bounds, and every trial filters those same runs, so two
trials differ by their settings alone (:class:`TuningRuns`). The best trial is then filtered on
validation runs the search never saw (runs ``runs`` .. ``runs + validation_runs - 1``), beside
the untuned entry on the same runs. Objectives (:func:`objective_value`):

- ``worst_ratio``: the largest RMSE over the ``truth`` bound over the phases (before, during,
  after the manoeuvre) and over position and velocity (compare.csv's ``*_rmse_over_bound``);
- ``anees``: ``|ANEES / 6 - 1|`` pooled over the settled steps, how far the filter's own
  covariance is from its errors (Chen, Heckman, Julier and Ahmed, Fusion 2018, use NEES costs);
- ``{quantity, phase}``: one figure of compare.csv in one phase.

A setting that loses any tuning run (a filter failure) scores ``inf``: it is not a candidate.
Pruning: the tuning runs are filtered in :data:`PRUNING_STEPS` chunks, and after each the
objective over the runs so far is reported; Optuna's median pruner stops a trial whose value so
far is worse than the median of the earlier trials' at the same chunk (after
:data:`PRUNING_STARTUP` trials and the first chunk).
The study lives in ``study.db`` (SQLite, Optuna's RDB storage) in the results folder: finished
trials survive an interrupt, and ``resume`` goes on to the trial count asked for. The sampler
is Optuna's default (TPE) seeded by the study's ``seed``: one process and a seed give the same
trials on the same machine (not across CPUs: a last-bit difference in a value can change which
setting TPE proposes next, docs/numerical-contract.md).
"""

from __future__ import annotations

import math
import typing
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from radar_ekf.experiments.bound_sums import BoundSums
from radar_ekf.experiments.filter_choice import ResolvedFilter, resolve_filter
from radar_ekf.experiments.filter_runs import run_filter
from radar_ekf.experiments.monte_carlo import (
    ChunkFacts,
    FilterAccumulator,
    default_chunk_runs,
    true_parameters,
)
from radar_ekf.initialise import earliest_start
from radar_ekf.phases import PHASE_NAMES, run_phase_masks
from radar_ekf.reduction import PhaseSums
from radar_ekf.scenario.filter_entries import FilterEntry
from radar_ekf.scenario.schema import Scenario
from radar_ekf.scenario.study import QuantityObjective, Study
from radar_ekf.scenario.study_loading import with_parameters
from radar_ekf.simulate import BatchSimulation, jittered_times, simulate_batch

Value = float | int | str
PRUNING_STEPS = 4  # the tuning runs in (at least) this many chunks: a trial's objective so far after each
PRUNING_STARTUP = 10  # trials finished before any is pruned
TrialHook = typing.Callable[[int, float, dict[str, Value]], None]  # (trial number, value, params)


@dataclass
class TuningRuns:
    """Runs ``first .. first + count - 1`` of a scenario, simulated once and kept with their
    phases and bounds: every trial filters these same runs (common random numbers)."""

    scenario: Scenario
    first: int
    count: int
    t: np.ndarray = field(init=False)
    chunks: list[tuple[BatchSimulation, dict[str, np.ndarray], ChunkFacts]] = field(init=False)

    chunk_count: int = 1  # at least this many chunks (a trial's objective so far after each, for pruning)

    def __post_init__(self) -> None:
        self.t = jittered_times(self.scenario)
        t0 = earliest_start(self.t, self.scenario.filter.init)
        bounds = BoundSums(self.scenario, self.t)
        size = min(default_chunk_runs(self.t.size), -(-self.count // self.chunk_count))
        self.chunks = []
        for start in range(self.first, self.first + self.count, size):
            batch = simulate_batch(self.scenario, range(start, min(start + size, self.first + self.count)))
            facts = ChunkFacts(run_phase_masks(self.t, t0, batch.run_maneuvers), bounds.chunk(batch))
            self.chunks.append((batch, true_parameters(self.scenario, batch), facts))

    def reduced(self, resolved: ResolvedFilter, engine: str = "fast") -> FilterAccumulator:
        """``resolved`` over every run, reduced as compare reduces it (the same numbers,
        whatever the chunks: monte_carlo.py)."""
        *_, accumulator = self.accumulated(resolved, engine)
        return accumulator

    def accumulated(self, resolved: ResolvedFilter, engine: str = "fast") -> typing.Iterator[FilterAccumulator]:
        """The reduction of the runs filtered so far, after each chunk (the same object, grown)."""
        accumulator = FilterAccumulator.for_scenario(self.scenario, resolved, self.t, ("truth",))
        for n, (batch, truth, facts) in enumerate(self.chunks):
            _, track, _ = run_filter(self.scenario, batch, resolved, engine, warm_up=n == 0)
            accumulator.add(batch, truth, track, facts)
            yield accumulator


def objective_value(reduced: FilterAccumulator, objective: str | QuantityObjective) -> float:
    """The study's objective for one filter's runs so far (module docstring); ``inf`` if a run failed."""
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
    assert isinstance(objective, QuantityObjective)
    quantity, _, over = objective.quantity.partition("_rmse")
    if over:
        return phases.over_bound(objective.phase, "truth", quantity)
    return phases.pooled_rmse(objective.phase, quantity)


def ratio_table(phases: PhaseSums) -> dict[tuple[str, str], float]:
    """(phase, position|velocity) -> RMSE over the truth bound."""
    return {(p, q): phases.over_bound(p, "truth", q) for p in PHASE_NAMES for q in phases.QUANTITIES}


class StudyInterrupted(Exception):  # noqa: N818 (a stop asked for, not an error)
    """The study stopped at a trial's end on request; its finished trials are in its storage."""

    def __init__(self, finished: int) -> None:
        super().__init__(f"{finished} finished trials")
        self.finished = finished


@dataclass
class TuneResult:
    """A finished study: every trial, the best one's entry, and the validation."""

    study: Study
    scenario: Scenario
    untuned: FilterEntry
    best: FilterEntry
    trials: list[dict[str, typing.Any]]  # number, state, value, params..., seconds
    best_value: float
    best_params: dict[str, Value]
    tuning: dict[str, dict[tuple[str, str], float]]  # "untuned"/"tuned" -> ratio table on the tuning runs
    validation: dict[str, dict[tuple[str, str], float]]  # the same on the validation runs
    validation_objective: dict[str, float]
    bound: dict[tuple[str, str], float] = field(default_factory=dict)  # the pooled truth bound per phase
    importances: dict[str, float] = field(default_factory=dict)  # PED-ANOVA over the finished trials


def suggest(trial: typing.Any, path: str, parameter: typing.Any) -> Value:
    """One parameter's value from an Optuna trial."""
    if parameter.uniform is not None:
        return float(trial.suggest_float(path, *parameter.uniform))
    if parameter.log_uniform is not None:
        return float(trial.suggest_float(path, *parameter.log_uniform, log=True))
    if parameter.integer is not None:
        return int(trial.suggest_int(path, *parameter.integer))
    return typing.cast(Value, trial.suggest_categorical(path, parameter.choice))


def run_study(
    study: Study,
    scenario: Scenario,
    entry: FilterEntry,
    storage: Path,
    trials: int | None = None,
    resume: bool = False,
    on_trial: TrialHook | None = None,
    should_stop: typing.Callable[[], bool] | None = None,
) -> TuneResult:
    """Run (or go on with) the study in the SQLite file ``storage`` to ``trials`` finished
    trials (default: the study's), then validate its best. The untuned entry is trial 0 when
    its values lie in the space (enqueued), so the search starts from it. ``should_stop``
    (the CLI's Ctrl-C) is asked after each trial: the study stops there, every finished trial
    in ``storage``, and :class:`StudyInterrupted` is raised (a KeyboardInterrupt inside Optuna's
    bookkeeping can break it: optuna 5.1 raises UnboundLocalError there)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    wanted = study.trials if trials is None else trials
    tuning = TuningRuns(scenario, 0, study.runs, PRUNING_STEPS)
    url = f"sqlite:///{storage}"
    optuna_study = optuna.create_study(study_name=study.name, storage=url, direction="minimize",
                                       load_if_exists=resume)  # fmt: skip
    # The sampler's seed from the study's and the trials already made: a resumed study does not
    # propose again what its first session proposed (the same study twice: the same trials).
    seed = int(np.random.SeedSequence([study.seed, len(optuna_study.trials)]).generate_state(1)[0])
    optuna_study.sampler = optuna.samplers.TPESampler(seed=seed)
    optuna_study.pruner = optuna.pruners.MedianPruner(n_startup_trials=PRUNING_STARTUP, n_warmup_steps=1)
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    done = [t for t in optuna_study.trials if t.state in finished]
    if not optuna_study.trials:
        start = untuned_values(study, entry, scenario)
        if start is not None:
            optuna_study.enqueue_trial(start)

    def objective(trial: typing.Any) -> float:
        values = {path: suggest(trial, path, parameter) for path, parameter in study.space.items()}
        resolved = resolve_filter(scenario, with_parameters(entry, values, "space"))
        for step, reduced in enumerate(tuning.accumulated(resolved)):
            value = objective_value(reduced, study.objective)
            if step < len(tuning.chunks) - 1:
                trial.report(value, step)
                if trial.should_prune():
                    if on_trial is not None:
                        on_trial(trial.number, math.nan, values)
                    raise optuna.TrialPruned()
        if on_trial is not None:
            on_trial(trial.number, value, values)
        return value

    remaining = wanted - len(done)
    stopped = [False]

    def after_trial(current: typing.Any, _trial: typing.Any) -> None:
        if should_stop is not None and should_stop():
            stopped[0] = True
            current.stop()

    if remaining > 0:
        optuna_study.optimize(objective, n_trials=remaining, catch=(), callbacks=[after_trial])
    if stopped[0]:
        raise StudyInterrupted(len([t for t in optuna_study.trials if t.state in finished]))
    best = optuna_study.best_trial
    best_params = typing.cast(dict[str, Value], dict(best.params))
    tuned = with_parameters(entry, best_params, "space")
    validation = TuningRuns(scenario, study.runs, study.validation_runs)
    versions = (("untuned", entry), ("tuned", tuned))
    on_tuning = {name: tuning.reduced(resolve_filter(scenario, chosen)) for name, chosen in versions}
    checked = {name: validation.reduced(resolve_filter(scenario, chosen)) for name, chosen in versions}
    rows = [{"number": t.number, "state": t.state.name, "value": t.value, **t.params,
             "seconds": t.duration.total_seconds() if t.duration else math.nan}
            for t in optuna_study.trials]  # fmt: skip
    return TuneResult(
        study, scenario, entry, tuned, rows, float(best.value if best.value is not None else math.inf), best_params,
        {k: ratio_table(v.phases) for k, v in on_tuning.items()},
        {k: ratio_table(v.phases) for k, v in checked.items()},
        {k: objective_value(v, study.objective) for k, v in checked.items()},
        pooled_bound(checked["tuned"].phases), importances(optuna_study),
    )  # fmt: skip


def importances(optuna_study: typing.Any) -> dict[str, float]:
    """Each parameter's importance over the finished trials: Optuna's PED-ANOVA (Watanabe,
    Bansal and Hutter, IJCAI 2023: how differently a parameter is distributed in the best
    trials than in all, no model fitted; fANOVA would need scikit-learn). A trial that lost a
    run counts at the worst finite value. Empty when there are too few trials to tell."""
    import optuna

    values = [t.value for t in optuna_study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if len(finite) < 2 or len(set(finite)) < 2:
        return {}
    worst = max(finite)
    evaluator = optuna.importance.PedAnovaImportanceEvaluator()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "to achieve low target values": minimising, as wanted
        try:
            found = optuna.importance.get_param_importances(
                optuna_study, evaluator=evaluator,
                target=lambda t: t.value if t.value is not None and math.isfinite(t.value) else worst,
            )  # fmt: skip
        except (RuntimeError, ValueError):  # a parameter that never varied, say
            return {}
    return {name: float(value) for name, value in found.items()}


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


def untuned_values(study: Study, entry: FilterEntry, scenario: Scenario) -> dict[str, Value] | None:
    """The entry's own values of the space's parameters (an unset top-level one from the
    scenario's ``filter`` or ``detector`` section, as the entry inherits it), if every one is
    known and in its range."""
    from radar_ekf.scenario.study_loading import value_at

    sections = {**scenario.detector.model_dump(), **scenario.filter.model_dump()}
    values: dict[str, Value] = {}
    for path, parameter in study.space.items():
        value = value_at(entry, path)
        if value is None and path in sections and isinstance(sections[path], (int, float)):
            value = sections[path]
        if value is None:
            return None
        if parameter.choice is not None:
            if value not in parameter.choice:
                return None
        else:
            low, high = parameter.ends()
            if not (isinstance(value, (int, float)) and float(low) <= float(value) <= float(high)):
                return None
        values[path] = value
    return values
