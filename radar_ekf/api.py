"""The library API for notebooks and scripts: every command of the CLI as a function that
returns pandas DataFrames (and matplotlib figures on request). The CLI is glue over the same
calls; docs/api.md is a worked example that the test suite runs. The names avoid those of the
package's modules and folders, so ``rk.<name>`` is never a submodule.

    import radar_ekf as rk
    scenario = rk.load_scenario("scenarios/s2-compare.yaml")
    comparison = rk.compare_filters(scenario, runs=20)
    comparison.wide("position_rmse")     # filters x phases
    comparison.figure("rmse")            # a matplotlib Figure

Bad input raises ``radar_ekf.errors.InputError`` (its ``line()`` is the CLI's message),
before anything is computed: the arguments are checked with the CLI's own bounds and messages
(``radar_ekf.experiments.arguments``), naming the keyword (``runs: expected a number of runs from 1 to
1000000, got 0``).
"""

from __future__ import annotations

import functools
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from radar_ekf.errors import InputError
from radar_ekf.experiments.arguments import check_chunk_runs, check_engine, check_run_index, check_runs, check_workers
from radar_ekf.experiments.compare import CompareResult, run_compare
from radar_ekf.experiments.monte_carlo import MonteCarloResult, pooled_bounds, run_monte_carlo
from radar_ekf.experiments.scoring import compare_table
from radar_ekf.experiments.simulation import simulate as _simulate
from radar_ekf.experiments.single import RunResult, run_single
from radar_ekf.reports.bounds import bounds_table
from radar_ekf.reports.run import convergence_frame, measurement_columns, track_table
from radar_ekf.scenario.loading import load_scenario as _load_scenario
from radar_ekf.scenario.schema import Scenario


def _check_scenario(scenario: Any) -> None:
    if not isinstance(scenario, Scenario):
        raise InputError("scenario", "", f"expected a Scenario (from load_scenario), got {type(scenario).__name__}")


def load_scenario(path: str | Path, overrides: typing.Sequence[str] = ()) -> Scenario:
    """Read and validate a scenario file; ``overrides`` are ``"path.to.key=value"`` strings as
    for ``--set`` (``"radar.sigma_range_m=20"``). The result is an immutable pydantic model:
    change it with ``scenario.model_copy(update={...})`` or load again with overrides."""
    return _load_scenario(Path(path), overrides)


def simulate_run(scenario: Scenario, run: int = 0) -> pd.DataFrame:
    """Truth and measurements of seeded run ``run``: one row per sample with ``t``, the
    observer position the filter is given (``obs_x/y/z``, m), the target's position and
    velocity (``tgt_x/y/z``, ``tgt_vx/vy/vz``) and the measurements (``z_range_m``,
    ``z_bearing_deg``, ``z_elevation_deg``; NaN = missed detection)."""
    _check_scenario(scenario)
    sim = _simulate(scenario, check_run_index(run))
    columns: dict[str, Any] = {"t": sim.t}
    for i, axis in enumerate("xyz"):
        columns[f"obs_{axis}"] = sim.observer_used[:, i]
    for i, axis in enumerate("xyz"):
        columns[f"tgt_{axis}"] = sim.target_position[:, i]
    for i, axis in enumerate("xyz"):
        columns[f"tgt_v{axis}"] = sim.target_velocity[:, i]
    measurement_columns(columns, sim.z)
    return pd.DataFrame(columns)


def _draws(scenario: Scenario, runs: int, prefix: tuple[int, ...] = ()) -> pd.DataFrame:
    from radar_ekf.reports.common import draws_frame

    return draws_frame(scenario, runs if scenario.is_random else 0, prefix)


@dataclass
class Run:
    """One seeded run filtered with adaptive and fixed Q (``radar-ekf run``)."""

    result: RunResult

    @property
    def tracks(self) -> dict[str, pd.DataFrame]:
        """Filter name (``adaptive_q``, ``fixed_q``) -> its track.csv table."""
        return {name: track_table(self.result, run) for name, run in self.result.filters.items()}

    @property
    def convergence(self) -> pd.DataFrame:
        """convergence.csv: filter x phase x parameter, ours beside the paper's value."""
        return convergence_frame(self.result)

    @property
    def bounds(self) -> pd.DataFrame:
        """bounds.csv: the PCRLBs ``cv`` and ``truth`` per step from this run's start (docs/model.md)."""
        return bounds_table(self.result.bounds)


def run_scenario(scenario: Scenario, run: int = 0, engine: str = "filterpy") -> Run:
    """Simulate run ``run`` and filter it (the paper's experiment, one run)."""
    _check_scenario(scenario)
    return Run(run_single(scenario, check_run_index(run), check_engine(engine)))


@dataclass
class MonteCarlo:
    """Many seeded runs of adaptive and fixed Q (``radar-ekf run --runs N``)."""

    result: MonteCarloResult

    @property
    def runs(self) -> pd.DataFrame:
        """runs.csv: run x filter x phase x parameter convergence times (NaN = not converged)."""
        from radar_ekf.reports.monte_carlo import runs_table

        return runs_table(self.result)

    @property
    def draws(self) -> pd.DataFrame:
        """draws.csv: each run's values of the scenario's random fields (empty without any)."""
        return _draws(self.result.scenario, self.result.runs, self.result.prefix)

    @property
    def steps(self) -> pd.DataFrame:
        """consistency.csv: per filter and step, RMSEs, ANEES and ANIS with their 95 % bands."""
        from radar_ekf.reports.monte_carlo import consistency_table

        return consistency_table(self.result)

    @property
    def convergence(self) -> pd.DataFrame:
        """Median, 10th and 90th percentile convergence times and the converged share, per
        filter, phase and parameter."""
        from radar_ekf.evaluation.metrics import time_quantiles

        rows = []
        for fb in self.result.filters.values():
            for (phase, parameter), values in fb.convergence.items():
                rows.append({"filter": fb.name, "phase": phase, "parameter": parameter, **time_quantiles(values)})
        return pd.DataFrame(rows)

    @property
    def bounds(self) -> pd.DataFrame:
        """bounds.csv: the PCRLBs ``cv`` and ``truth`` per step from run 0's start (docs/model.md);
        for a random scenario each run's own, pooled over the runs (monte_carlo.BoundSums)."""
        result = self.result
        return bounds_table(pooled_bounds(result.scenario, result.runs, result.prefix, result.chunk_runs or None))


def monte_carlo(scenario: Scenario, runs: int = 100, engine: str = "fast", chunk_runs: int | None = None) -> MonteCarlo:
    """``runs`` seeded runs (run i from ``SeedSequence(seed)`` child i) filtered with adaptive
    and fixed Q on the fast engine (or ``engine="filterpy"``), ``chunk_runs`` at a time
    (memory only: the numbers do not depend on it; default: what fits in about 100 MB)."""
    _check_scenario(scenario)
    runs, engine = check_runs(runs), check_engine(engine)
    return MonteCarlo(run_monte_carlo(scenario, runs, engine, chunk_runs=check_chunk_runs(chunk_runs)))


FIGURES = ("rmse", "anees", "imm_modes", "detection_delay", "tradeoff", "by_draw")


@dataclass
class Comparison:
    """Several filters on the same seeded runs (``radar-ekf compare``)."""

    result: CompareResult

    @functools.cached_property
    def table(self) -> pd.DataFrame:
        """compare.csv (computed once): one row per figure (filter, kind, q_policy, quantity, phase, parameter,
        statistic, value, unit)."""
        return compare_table(self.result)

    def wide(self, quantity: str, statistic: str | None = None) -> pd.DataFrame:
        """One quantity as filters x (phase, parameter), e.g. ``wide("position_rmse")`` or
        ``wide("convergence_time", "median")``; ``statistic`` defaults to the quantity's first."""
        rows = self.table[self.table["quantity"] == quantity].copy()
        if rows.empty:
            raise KeyError(f"no quantity {quantity!r}; known: {sorted(set(self.table['quantity']))}")
        chosen = statistic if statistic is not None else str(rows["statistic"].iloc[0])
        rows = rows[rows["statistic"] == chosen]
        columns = ["phase", "parameter"] if rows["parameter"].astype(bool).any() else ["phase"]
        wide = rows.pivot(index="filter", columns=columns, values="value")
        return wide.reindex(list(self.result.filters))

    @property
    def bounds(self) -> pd.DataFrame:
        """bounds.csv: the PCRLBs ``cv`` and ``truth`` per step from run 0's start (docs/model.md)."""
        return bounds_table(self.result.bounds)

    @property
    def draws(self) -> pd.DataFrame:
        """draws.csv: each run's values of the scenario's random fields (empty without any)."""
        return _draws(self.result.scenario, self.result.runs)

    @property
    def run_errors(self) -> pd.DataFrame:
        """run_errors.csv: per filter, run and phase, the run's own position and velocity RMSE."""
        from radar_ekf.reports.by_draw import run_errors_table

        return run_errors_table(self.result)

    @functools.cached_property
    def by_draw(self) -> pd.DataFrame:
        """by_draw.csv (computed once): the phase RMSEs of the runs grouped by what they drew,
        field by field (empty for a fixed scenario)."""
        from radar_ekf.reports.by_draw import by_draw_table

        return by_draw_table(self.result, self.draws) if self.result.scenario.is_random else pd.DataFrame()

    @property
    def steps(self) -> pd.DataFrame:
        """compare_steps.csv: per filter and step, RMSEs and ANEES with its 95 % band, and the bounds."""
        from radar_ekf.reports.compare import steps_table

        return steps_table(self.result)

    @property
    def modes(self) -> pd.DataFrame:
        """imm_modes.csv: per IMM filter, model and step, the mode probability over runs."""
        from radar_ekf.reports.compare import modes_table

        return modes_table(self.result)

    @property
    def delays(self) -> pd.DataFrame:
        """detection_delays.csv: per deciding filter and run, turn start to the first flag raised after it (s)."""
        from radar_ekf.reports.compare import delays_table

        return delays_table(self.result)

    @property
    def tradeoff(self) -> pd.DataFrame | None:
        """tradeoff.csv: delay and false-alarm rate per detector and alpha (None if not run)."""
        return self.result.tradeoff

    def figure(self, name: str) -> Any:
        """A matplotlib Figure: one of :data:`FIGURES` (the PNGs ``radar-ekf compare`` writes)."""
        from radar_ekf.reports.plots import compare as figures

        title = f"{self.result.scenario.name}, {self.result.runs} runs"
        names = list(self.result.filters)
        maneuvers = self.result.maneuvers
        if name == "rmse":
            return figures.compare_rmse_figure(None, f"RMSE: {title}", self.steps, names, maneuvers)
        if name == "anees":
            return figures.compare_anees_figure(None, f"ANEES: {title}", self.steps, names, maneuvers)
        if name == "imm_modes":
            return figures.imm_modes_figure(None, f"IMM mode probabilities: {title}", self.modes, maneuvers)
        if name == "detection_delay":
            return figures.detection_delay_figure(None, f"Detection delay: {title}", self.delays, names)
        if name == "tradeoff":
            if self.tradeoff is None:
                raise ValueError("the comparison was run without the trade-off")
            return figures.tradeoff_figure(None, f"Detector trade-off: {title}", self.tradeoff)
        if name == "by_draw":
            if self.by_draw.empty:
                raise ValueError("the scenario draws nothing: there are no groups of runs by draw")
            return figures.by_draw_figure(None, f"Position RMSE by what the runs drew: {title}", self.by_draw, names)
        raise KeyError(f"no figure {name!r}; known: {', '.join(FIGURES)}")

    def write(self, folder: str | Path, scenario_file: str = "") -> Path:
        """Write the results folder ``radar-ekf compare`` writes (atomically)."""
        import time

        from radar_ekf.reports.compare import write_compare_results

        return write_compare_results(self.result, Path(folder), scenario_file, ["python API"], time.perf_counter())


def compare_filters(
    scenario: Scenario,
    runs: int | None = None,
    engine: str = "fast",
    tradeoff: bool = True,
    jobs: int = 1,
    cluster: str | None = None,
    chunk_runs: int | None = None,
    extra_filters: typing.Mapping[str, typing.Any] | None = None,
) -> Comparison:
    """Every filter of ``scenario.filters`` (default: EKF fixed Q, chi-square window, fading
    memory, IMM, UKF) on the same ``runs`` seeded runs (default ``scenario.compare.runs``);
    ``jobs`` worker processes, or the Dask cluster ``cluster`` (``"tcp://host:8786"`` or
    ``"local:N"``), for the runs of ``engine="filterpy"`` and of plugins; ``chunk_runs`` as
    ``monte_carlo``'s. ``extra_filters`` maps more filter names to plugin factories
    (docs/plugins.md), run on the reference engine after the scenario's filters (a factory a
    worker process must import: a module-level function, with ``jobs`` > 1)."""
    _check_scenario(scenario)
    from radar_ekf.experiments.filter_choice import plugin_filter, resolved_filters

    taken = {r.name for r in resolved_filters(scenario)}
    extra = []
    for name, factory in (extra_filters or {}).items():
        if name in taken or not callable(factory):
            expected = "a name not used by the scenario's filters" if name in taken else "a callable factory"
            raise InputError("compare_filters", f"extra_filters[{name!r}]", f"expected {expected}")
        extra.append(plugin_filter(scenario, name, factory))
    if runs is not None:
        check_runs(runs)
    check_engine(engine)
    check_workers(jobs, cluster, 1)
    chunk_runs = check_chunk_runs(chunk_runs)
    return Comparison(
        run_compare(scenario, runs, engine, tradeoff, jobs, cluster, chunk_runs=chunk_runs, extra_filters=extra)
    )


def run_sweep(
    path: str | Path,
    out: str | Path,
    runs: int | None = None,
    jobs: int = 1,
    resume: bool = False,
    cluster: str | None = None,
) -> pd.DataFrame:
    """Run a sweep file's cells (here, on ``jobs`` processes or on the Dask cluster ``cluster``;
    finished cells kept under ``out/cells`` for ``resume``) and return sweep.csv's table: one
    row per cell x filter x phase x parameter."""
    from radar_ekf.experiments import sweep, sweep_plan
    from radar_ekf.reports.sweep import sweep_frame

    if runs is not None:
        check_runs(runs)
    check_workers(jobs, cluster, 1)
    plan = sweep_plan.load_sweep(Path(path), runs)
    records, _ = sweep.run_sweep(plan, Path(out), jobs, resume, cluster=cluster)
    return sweep_frame(plan, records)


def tune(
    path: str | Path,
    out: str | Path,
    trials: int | None = None,
    resume: bool = False,
    jobs: int = 1,
    cluster: str | None = None,
) -> pd.DataFrame:
    """Run (or, with ``resume``, go on with) a tuning study file (``radar-ekf tune``; its
    study.db and files under ``out``), its trials on ``jobs`` worker processes or on the Dask
    cluster ``cluster``, and return trials.csv's table: one row per trial with its state,
    objective value(s) and parameters."""
    from radar_ekf.experiments.filter_choice import default_filters
    from radar_ekf.experiments.memory import kept_runs_problems
    from radar_ekf.experiments.results_folder import held_results, held_results_line
    from radar_ekf.experiments.study_storage import META_FILE, STUDY_FILE, check_results, meta_text
    from radar_ekf.experiments.tuning_study import definition, run_study
    from radar_ekf.files.atomic import write_text_atomic
    from radar_ekf.reports.tune import trials_frame, write_tune_results
    from radar_ekf.scenario.study_loading import load_study

    if trials is not None and not 1 <= trials <= 100_000:
        raise InputError("trials", "", f"expected 1 to 100000, got {trials}")
    check_workers(jobs, cluster, 1)
    study, scenario, entry = load_study(Path(path), default_filters)
    for where, message in kept_runs_problems(scenario, study.runs, jobs if cluster is None else 1):
        raise InputError(str(path), where, message)
    folder = Path(out)
    defined = definition(study, scenario, entry)
    held = held_results(folder)
    if held is not None and held[0] != "tune":  # another command's results are never overwritten
        raise InputError(str(folder), "", f"holds {held_results_line(held, 'this study')}; choose another out")
    check_results(folder, study.name, defined)  # nor another study's
    storage = folder / STUDY_FILE
    if storage.exists() and not resume:
        raise InputError(str(folder), "", "holds a study (study.db); pass resume=True to go on with it")
    if resume and not storage.exists():
        raise InputError(str(folder), "", f"holds no study to resume ({STUDY_FILE})")
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / META_FILE).is_file():
        write_text_atomic(folder / META_FILE, meta_text(study.name, defined))
    result = run_study(study, scenario, entry, storage, trials, resume, jobs=jobs, cluster=cluster)
    write_tune_results(result, folder)
    return trials_frame(result)
