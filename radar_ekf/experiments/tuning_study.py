"""``radar-ekf tune``: a filter entry's settings searched with Optuna against the bound, the
trials computed here, on ``jobs`` worker processes or on a Dask cluster (experiments/tuning.py
computes one; this module is Optuna's side: proposals, storage, pruning, the winners).

Trials go in rounds, each as wide as the workers: the study asks Optuna for that many
settings (TPE with the constant liar, so the trials of a round are proposed apart), sends them
out with the round's pruning thresholds, and tells Optuna every result in trial order once the
round is in. So the trials depend on the study's seed and the round's width only, never on
which worker is faster: one job and a seed give the same trials every time, and ``--jobs 2``
twice gives the same trials too (not those of one job: a round of two proposes before it
learns). Pruning is Optuna's median rule (MedianPruner, :data:`PRUNING_STARTUP` finished trials
first, never at the first chunk), its thresholds the medians of the finished trials' values at
each chunk when the round is asked. A study of several objectives has no pruning and gives the
Pareto front (Optuna's best_trials); :data:`VALIDATED` of it, spread along the first objective,
are validated.

The best trial (or those of the front) is then filtered on validation runs the search never saw
(runs ``runs`` .. ``runs + validation_runs - 1``), beside the untuned entry on the same runs.
The study lives in ``study.db`` (SQLite, Optuna's RDB storage) in the results folder: each
trial is written there as it finishes (the sampler works on a copy in memory), so finished
trials survive an interrupt (a round cut short is not written, and asked again), and ``resume``
goes on to the trial count asked for; a file there is first read without writing to be this
study's, its name and digest (experiments/study_storage.py). Across CPUs the trials are the
same as long as no last-bit difference reorders two trials' values (docs/numerical-contract.md,
"Tuning").
"""

from __future__ import annotations

import math
import os
import typing
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.experiments.executors import executor_for, result_of, worker_count
from radar_ekf.experiments.filter_choice import resolve_filter
from radar_ekf.experiments.study_storage import check_storage, open_storage
from radar_ekf.experiments.tuning import (
    TrialOutcome,
    TrialTask,
    TuningRuns,
    Value,
    evaluate_trial,
    median_convergence,
    objective_value,
    pooled_bound,
    ratio_table,
    tuning_runs,
    written,
)
from radar_ekf.scenario.filter_entries import (
    DEFAULT_INITIAL_TURN_RATE_SIGMA_DPS,
    DEFAULT_MAX_TURN_RATE_DPS,
    DEFAULT_TURN_RATE_NOISE_DPS2,
    DEFAULT_TURN_RATE_TIME_CONSTANT_S,
    FilterEntry,
)
from radar_ekf.scenario.schema import Scenario
from radar_ekf.scenario.study import Study
from radar_ekf.scenario.study_loading import SCENARIO, scenario_value_at, value_at, with_values

PRUNING_STARTUP = 10  # trials finished before any is pruned
VALIDATED = 6  # trials of a Pareto front validated, at most
# (trial number, its first objective or None if pruned, its values)
TrialHook = typing.Callable[[int, "float | None", dict[str, Value]], None]


class StudyInterrupted(Exception):  # noqa: N818 (a stop asked for, not an error)
    """The study stopped at a round's end on request; its finished trials are in its storage."""

    def __init__(self, finished: int) -> None:
        super().__init__(f"{finished} finished trials")
        self.finished = finished


@dataclass
class Candidate:
    """A setting and how it did: the untuned entry, the best trial or one of the Pareto front."""

    label: str  # "untuned", "trial 17"
    number: int | None  # the trial's (None: the untuned entry)
    params: dict[str, Value]
    scenario: Scenario  # the study's, with the setting's scenario.filter/detector values
    entry: FilterEntry
    tuning_values: tuple[float, ...]  # the objectives on the tuning runs
    validation_values: tuple[float, ...]  # and on the validation runs
    tuning: dict[tuple[str, str], float]  # (phase, position|velocity) -> RMSE over the truth bound
    validation: dict[tuple[str, str], float]
    convergence: dict[tuple[str, str], float | None]  # median convergence times, validation runs
    bound: dict[tuple[str, str], float]  # the truth bound pooled per phase, validation runs (its own P0)


@dataclass
class TuneResult:
    """A finished study: every trial, the untuned entry and the winners, validated."""

    study: Study
    scenario: Scenario
    untuned: Candidate
    chosen: list[Candidate]  # the best trial; or the validated trials of the Pareto front
    front_size: int
    trials: list[dict[str, typing.Any]]  # number, state, value(s), params..., seconds
    workers: int
    importances: dict[str, float] = field(default_factory=dict)  # PED-ANOVA over the finished trials

    @property
    def best(self) -> Candidate:
        return self.chosen[0]


def suggest(trial: typing.Any, path: str, parameter: typing.Any) -> Value:
    """One parameter's value from an Optuna trial."""
    if parameter.uniform is not None:
        return float(trial.suggest_float(path, *parameter.uniform))
    if parameter.log_uniform is not None:
        return float(trial.suggest_float(path, *parameter.log_uniform, log=True))
    if parameter.integer is not None:
        return int(trial.suggest_int(path, *parameter.integer))
    return typing.cast(Value, trial.suggest_categorical(path, parameter.choice))


def pruning_thresholds(optuna_study: typing.Any) -> dict[int, float]:
    """Chunk -> the median of the finished (complete) trials' values there, from chunk 1 on,
    once :data:`PRUNING_STARTUP` trials are complete (Optuna's MedianPruner with
    ``n_warmup_steps=1``)."""
    import optuna

    complete = optuna_study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if len(complete) < PRUNING_STARTUP:
        return {}
    steps = {s for t in complete for s in t.intermediate_values if s >= 1}
    # nanmedian: Optuna's percentile over the trials ignores NaN (none is told here: objective_value)
    return {s: float(np.nanmedian([t.intermediate_values[s] for t in complete if s in t.intermediate_values]))
            for s in sorted(steps)}  # fmt: skip


def run_study(
    study: Study,
    scenario: Scenario,
    entry: FilterEntry,
    storage: Path,
    trials: int | None = None,
    resume: bool = False,
    on_trial: TrialHook | None = None,
    should_stop: typing.Callable[[], bool] | None = None,
    jobs: int = 1,
    cluster: str | None = None,
) -> TuneResult:
    """Run (or go on with) the study in the SQLite file ``storage`` to ``trials`` finished
    trials (default: the study's), then validate its best. The untuned entry is trial 0 when
    its values lie in the space (enqueued), so the search starts from it. ``should_stop``
    (the CLI's Ctrl-C) is asked after each round: the study stops there, every finished trial
    in ``storage``, and :class:`StudyInterrupted` is raised."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    wanted = study.trials if trials is None else trials
    objectives = study.objectives
    directions = [optuna.study.StudyDirection.MINIMIZE] * len(objectives)
    # The durable study is study.db (Optuna's RDB storage), written a finished trial at a time;
    # the sampler works on a copy in memory (an RDB write per suggestion and report cost 52 ms a
    # trial more than in memory, a third of a trial's filtering). A round an interrupt cuts short is never written.
    defined = definition(study, scenario, entry)
    if os.path.lexists(storage):  # read first without writing: Optuna would make its tables in any SQLite file
        check_storage(storage, study.name, defined)
    durable = open_storage(storage, study.name, directions, resume)
    if durable.user_attrs.get("definition", defined) != defined:
        raise InputError(str(storage), "", "holds a study of another definition (its scenario, filter, space, "
                         "objectives, runs or seed changed); use --force to start again")  # fmt: skip
    durable.set_user_attr("definition", defined)
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    optuna_study = optuna.create_study(study_name=study.name, directions=directions)
    optuna_study.add_trials(durable.get_trials(deepcopy=False, states=finished))
    # The sampler's seed from the study's and the trials already made: a resumed study does not
    # propose again what its first session proposed (the same study twice: the same trials).
    seed = int(np.random.SeedSequence([study.seed, len(optuna_study.trials)]).generate_state(1)[0])
    optuna_study.sampler = optuna.samplers.TPESampler(seed=seed, constant_liar=True)
    if not optuna_study.trials:
        start = untuned_values(study, entry, scenario)
        if start is not None:
            optuna_study.enqueue_trial(start)
    single = len(objectives) == 1

    with executor_for(jobs, cluster) as executor:
        width = worker_count(executor, jobs)
        while (done := len(optuna_study.get_trials(deepcopy=False, states=finished))) < wanted:
            if should_stop is not None and should_stop():
                raise StudyInterrupted(done)
            asked = [optuna_study.ask() for _ in range(min(width, wanted - done))]
            thresholds = pruning_thresholds(optuna_study) if single else {}
            tasks = [TrialTask(scenario, entry, {path: suggest(trial, path, parameter)
                                                 for path, parameter in study.space.items()},
                               objectives, study.runs, thresholds) for trial in asked]  # fmt: skip
            if executor is None:
                outcomes = [evaluate_trial(task) for task in tasks]
            else:
                futures = [executor.submit(evaluate_trial, task) for task in tasks]
                outcomes = [result_of(future, cluster) for future in futures]
            for trial, task, outcome in zip(asked, tasks, outcomes, strict=True):
                durable.add_trial(_tell(optuna_study, trial, outcome, single))
                if on_trial is not None:
                    on_trial(trial.number, None if outcome.values is None else outcome.values[0], task.values)
    if should_stop is not None and should_stop():  # asked for during the last round: no validation
        raise StudyInterrupted(len(optuna_study.get_trials(deepcopy=False, states=finished)))
    return _validated(study, scenario, entry, optuna_study, width)


def definition(study: Study, scenario: Scenario, entry: FilterEntry) -> str:
    """A digest of what a study's trials depend on (not its trial count, validation runs or
    description): a resumed study must be the same study."""
    import hashlib

    parts = [study.model_dump_json(include={"space", "objective", "runs", "seed"}), scenario.model_dump_json(),
             entry.model_dump_json()]  # fmt: skip
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _tell(optuna_study: typing.Any, trial: typing.Any, outcome: TrialOutcome, single: bool) -> typing.Any:
    """A trial's outcome into the study: its values after each chunk (for later thresholds; not
    the last, which is its value), then its value, or pruned; each as :func:`written`. Returns
    the finished trial (Optuna's FrozenTrial)."""
    import optuna

    trial.set_user_attr("seconds", outcome.seconds)
    trial.set_user_attr("chunks", len(outcome.steps))  # filtered before it finished or was pruned
    if single:
        reported = outcome.steps if outcome.values is None else outcome.steps[:-1]
        for step, value in enumerate(reported):
            trial.report(written(value), step)
    if outcome.values is None:
        return optuna_study.tell(trial, state=optuna.trial.TrialState.PRUNED)
    values = [written(v) for v in outcome.values]
    return optuna_study.tell(trial, values if not single else values[0])


def candidate(
    study: Study,
    scenario: Scenario,
    entry: FilterEntry,
    number: int | None,
    params: dict[str, Value],
    validation: TuningRuns | None = None,
) -> Candidate:
    """Trial ``number``'s setting ``params`` (None, {}: the untuned entry) on the tuning runs and
    on the validation runs (made here unless given)."""
    if validation is None:
        validation = TuningRuns(scenario, study.runs, study.validation_runs)
    tuned_scenario, tuned_entry = with_values(scenario, entry, params, "space")
    resolved = resolve_filter(tuned_scenario, tuned_entry)
    on_tuning = tuning_runs(scenario, study.runs).reduced(resolved, tuned_scenario)
    checked = validation.reduced(resolved, tuned_scenario)
    return Candidate(
        "untuned" if number is None else f"trial {number}", number, params, tuned_scenario, tuned_entry,
        tuple(objective_value(on_tuning, o, tuned_scenario) for o in study.objectives),
        tuple(objective_value(checked, o, tuned_scenario) for o in study.objectives),
        ratio_table(on_tuning.phases), ratio_table(checked.phases), median_convergence(checked),
        pooled_bound(checked.phases),
    )  # fmt: skip


def _validated(
    study: Study, scenario: Scenario, entry: FilterEntry, optuna_study: typing.Any, workers: int
) -> TuneResult:
    """The untuned entry and the winners, on the tuning runs and on the validation runs."""
    import optuna

    objectives = study.objectives
    front = sorted(optuna_study.best_trials, key=lambda t: (t.values[0], t.number))
    if len(objectives) == 1:
        front = front[:1]
    picked = [front[int(i)] for i in np.unique(np.linspace(0, len(front) - 1, min(VALIDATED, len(front))).round())]
    validation = TuningRuns(scenario, study.runs, study.validation_runs)
    untuned = candidate(study, scenario, entry, None, {}, validation)
    chosen = [candidate(study, scenario, entry, t.number, typing.cast(dict[str, Value], dict(t.params)), validation)
              for t in picked]  # fmt: skip
    value_columns = ["value"] if len(objectives) == 1 else [f"value_{i}" for i in range(len(objectives))]
    rows = []
    for t in optuna_study.trials:
        values = t.values if t.values is not None else [math.nan] * len(objectives)
        if t.state == optuna.trial.TrialState.PRUNED:
            values = [t.value if t.value is not None else math.nan]  # its last value so far
        rows.append({"number": t.number, "state": t.state.name, **dict(zip(value_columns, values, strict=False)),
                     **t.params, "chunks": t.user_attrs.get("chunks"),
                     "seconds": t.user_attrs.get("seconds", math.nan)})  # fmt: skip
    return TuneResult(study, scenario, untuned, chosen, len(optuna_study.best_trials), rows, workers,
                      importances(optuna_study) if len(objectives) == 1 else {})  # fmt: skip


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


TURN_DEFAULTS = {"turn_rate_noise_dps2": DEFAULT_TURN_RATE_NOISE_DPS2,
                 "initial_turn_rate_sigma_dps": DEFAULT_INITIAL_TURN_RATE_SIGMA_DPS,
                 "turn_rate_time_constant_s": DEFAULT_TURN_RATE_TIME_CONSTANT_S,
                 "max_turn_rate_dps": DEFAULT_MAX_TURN_RATE_DPS}  # fmt: skip


def untuned_values(study: Study, entry: FilterEntry, scenario: Scenario) -> dict[str, Value] | None:
    """The entry's own values of the space's parameters, if every one is known and in its
    range: an unset top-level one from the scenario's ``filter`` or ``detector`` section (as the
    entry inherits it), an unset CT parameter at its default, a ``scenario.`` path from the
    scenario. An assumed-initialisation input the scenario leaves unset while it initialises
    from two points is left out (it changes nothing; Optuna draws it for trial 0)."""
    sections = {**scenario.detector.model_dump(), **scenario.filter.model_dump()}
    values: dict[str, Value] = {}
    for path, parameter in study.space.items():
        value = scenario_value_at(scenario, path) if path.startswith(SCENARIO) else value_at(entry, path)
        last = path.rsplit(".", 1)[-1]
        if value is None and path in sections and isinstance(sections[path], (int, float)):
            value = sections[path]
        if value is None and last in TURN_DEFAULTS:
            value = TURN_DEFAULTS[last]
        inert = path.startswith(f"{SCENARIO}filter.init.") and last != "method"
        if value is None and inert and scenario.filter.init.method == "two_point":
            continue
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
