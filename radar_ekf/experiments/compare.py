"""``radar-ekf compare``: several trackers on identical seeded measurements.

Every filter listed in a scenario's ``filters:`` (or the default five,
:func:`~radar_ekf.experiments.filter_choice.default_filters`) runs on the same simulated runs:
run i's truth and measurements come from the same ``SeedSequence`` child whichever filters are
compared. Every filter runs on the fast engine by default (equal to the filterpy reference to
floating point: tests/unit/filters/test_engines.py, test_imm.py, test_ukf.py), or on the
reference itself, whose runs can go to worker processes or a Dask cluster.

The detector trade-off (:class:`TradeoffGrid`) runs the window detector for each window
length and false-alarm probability (and the fading-memory detector for each rho) on the same
runs with Q left unchanged (``q_factor`` 1): the detector's own operating characteristic,
undisturbed by the Q it would switch.
"""

from __future__ import annotations

import time
import typing
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from radar_ekf.evaluation.bounds import Bound
from radar_ekf.evaluation.metrics import DetectorColumns, detection_delays, detector_columns_by_run, time_quantiles
from radar_ekf.experiments.bound_sums import BoundSums
from radar_ekf.experiments.executors import describe, executor_for, worker_count
from radar_ekf.experiments.filter_choice import ResolvedFilter, engine_for, resolved_filters
from radar_ekf.experiments.filter_runs import run_filter
from radar_ekf.experiments.kernel_warmup import compile_kernels
from radar_ekf.experiments.monte_carlo import FilterSummary, Progress, stream_runs, summaries_envelope
from radar_ekf.experiments.simulation import BatchSimulation, jittered_times, maneuver_intervals
from radar_ekf.filters.detector import DetectorSettings
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.schema import Scenario


@dataclass
class CompareResult:
    """Every compared filter over the same N runs."""

    scenario: Scenario
    t: FloatArray
    maneuvers: list[tuple[float, float]]
    runs: int
    engine: str
    resolved: dict[str, ResolvedFilter]
    filters: dict[str, FilterSummary]
    cpu_seconds: dict[str, float]
    wall_seconds: float = 0.0
    tradeoff: pd.DataFrame | None = None
    executor: str = "1 process"  # where the reference-engine filters ran (executors.describe)
    bounds: list[Bound] = field(default_factory=list)  # the PCRLBs (monte_carlo.BoundSums.bounds)

    @property
    def maneuvering(self) -> bool:
        """Whether some run's target manoeuvres (``maneuvers`` is empty for drawn flights, whose
        runs have manoeuvres of their own and none in common)."""
        if self.maneuvers:
            return True
        spans = [f.maneuver_spans for f in self.filters.values()]
        return bool(spans and spans[0].size and np.isfinite(spans[0][:, :, 0]).any())

    def bound(self, name: str) -> Bound | None:
        return next((b for b in self.bounds if b.name == name), None)


def run_compare(
    scenario: Scenario,
    runs: int | None = None,
    engine: str = "fast",
    tradeoff: bool = True,
    jobs: int = 1,
    cluster: str | None = None,
    progress: Progress | None = None,
    chunk_runs: int | None = None,
    extra_filters: typing.Sequence[ResolvedFilter] = (),
    compile_in_workers: bool = False,
) -> CompareResult:
    """Simulate ``runs`` (default: the scenario's ``compare.runs``) seeded runs and filter them
    with every filter of the scenario (run i from ``SeedSequence(seed).spawn``'s child i, as in
    ``radar-ekf run --runs``); with ``tradeoff``, also the detector trade-off over the
    scenario's ``compare`` grid, on the same runs. ``jobs`` worker processes, or the Dask
    cluster ``cluster`` (executors.py), take the reference-engine filters' runs (the UKF); the
    numbers depend on neither, nor on ``chunk_runs`` (monte_carlo.stream_runs).
    ``progress(done, total, now)`` hears of each run-filter pass as it goes; ``extra_filters``
    run after the scenario's (the API's plugin factories). ``compile_in_workers``: compile the
    fast kernels numba's cache lacks side by side in worker processes first (kernel_warmup.py;
    the CLI's choice: spawned workers re-import the main module, which a library caller's
    unguarded script would run again)."""
    started = time.perf_counter()
    runs = scenario.compare.runs if runs is None else runs
    settings = scenario.compare
    chosen = resolved_filters(scenario) + list(extra_filters)
    t = jittered_times(scenario)
    maneuvers = maneuver_intervals(scenario)  # the nominal turn's: whether there is one
    grid = TradeoffGrid(scenario, settings.tradeoff_alphas, settings.tradeoff_windows, settings.tradeoff_rhos, engine)
    with_tradeoff = tradeoff and bool(maneuvers)
    extra = (len(grid.configs), grid.add) if with_tradeoff and grid.configs else None
    needs_workers = any(engine_for(r, engine) == "filterpy" for r in chosen) and runs > 1
    if compile_in_workers and cluster is None:  # on a cluster each worker compiles (or loads) its own
        compile_kernels(scenario, chosen, engine, jobs)
    # The executor first: a scheduler that cannot be reached fails before any work is done.
    with executor_for(jobs if needs_workers else 1, cluster if needs_workers else None) as executor:
        workers = worker_count(executor, jobs)
        bounds = BoundSums(scenario, t)
        filters = stream_runs(
            scenario, runs, chosen, engine, (), chunk_runs, executor, workers, cluster, progress, extra, bounds,
            measure_loss=True,
        )
    result = CompareResult(
        scenario, t, summaries_envelope(scenario, filters), runs, engine, {r.name: r for r in chosen}, filters,
        {name: summary.cpu_seconds for name, summary in filters.items()},
    )  # fmt: skip
    result.executor = describe(jobs, cluster) if needs_workers else "1 process"
    if with_tradeoff:
        result.tradeoff = grid.table()
    result.bounds = bounds.bounds()
    result.wall_seconds = time.perf_counter() - started
    return result


@dataclass
class TradeoffGrid:
    """Detection delay against false-alarm rate for each window length and alpha (and each
    fading-memory rho and alpha), on the Monte Carlo's runs with an EKF whose Q stays fixed;
    filled chunk by chunk (:meth:`add`), tabled by :meth:`table`."""

    scenario: Scenario
    alphas: typing.Sequence[float]
    windows: typing.Sequence[int]
    rhos: typing.Sequence[float] = ()
    engine: str = "fast"
    configs: list[DetectorSettings] = field(init=False)
    parts: list[list[DetectorColumns]] = field(init=False)

    def __post_init__(self) -> None:
        self.configs = [DetectorSettings.sliding(w, a, 1.0, adapt=False) for w in self.windows for a in self.alphas]
        self.configs += [DetectorSettings.fading(rho, a, 1.0, adapt=False) for rho in self.rhos for a in self.alphas]
        self.parts = [[] for _ in self.configs]

    def add(self, batch: BatchSimulation, first: bool) -> None:
        for detector, parts in zip(self.configs, self.parts, strict=True):
            resolved = ResolvedFilter("tradeoff", "ekf", "chi2_window", self.scenario.filter.sigma_w_mps2, detector)
            _, track, _ = run_filter(self.scenario, batch, resolved, self.engine, warm_up=first)
            parts.append(detector_columns_by_run(batch.t, track.window_sum, track.maneuver, batch.run_maneuvers))
            del track  # one configuration's track at a time

    def table(self) -> pd.DataFrame:
        """Rows: ``detector, window, rho, alpha, threshold, false_alarm_rate`` (flagged share of
        the decided steps before the turn, pooled over runs), ``delay_median_s, delay_p10_s,
        delay_p90_s`` (turn start to first flag; a run never flagged ranks last), the mean delay
        of the runs flagged and its standard error, ``detected_fraction``: all over the runs not
        already flagged when the turn started (:func:`detection_delays`), and the share that were."""
        rows = []
        for detector, parts in zip(self.configs, self.parts, strict=True):
            rates = DetectorColumns.concatenate(parts)
            delays, already = detection_delays(rates)
            q = time_quantiles(delays)
            detected = delays[np.isfinite(delays)]
            rows.append(
                {
                    "detector": "fading_memory" if detector.kind == "fading" else "chi2_window",
                    "window": detector.window,
                    "rho": detector.rho if detector.kind == "fading" else float("nan"),
                    "alpha": detector.alpha,
                    "threshold": detector.threshold,
                    "false_alarm_rate": rates.pooled_false_alarm_rate(),
                    "delay_median_s": q["median_s"],
                    "delay_p10_s": q["p10_s"],
                    "delay_p90_s": q["p90_s"],
                    "delay_mean_s": float(detected.mean()) if detected.size else float("nan"),
                    "delay_mean_se_s": float(detected.std(ddof=1) / np.sqrt(detected.size))
                    if detected.size > 1
                    else float("nan"),
                    "detected_fraction": q["converged_fraction"],
                    "flagged_at_start_fraction": already,
                }
            )
        return pd.DataFrame(rows)
