"""``radar-ekf compare``: several trackers on identical seeded measurements.

Every filter listed in a scenario's ``filters:`` (or the default five,
:func:`~radar_ekf.experiments.filter_choice.default_filters`) runs on the same simulated runs:
run i's truth and measurements come from the same ``SeedSequence`` child whichever filters are
compared. The EKF policies and the IMM use the fast engine (equal to the filterpy reference to
floating point, tests/unit/filters/test_engines.py); the UKF runs on filterpy's reference
implementation.

The detector trade-off (:func:`detector_tradeoff`) runs the window detector for each window
length and false-alarm probability (and the fading-memory detector for each rho) on the same
runs with Q left unchanged (``q_factor`` 1): the detector's own operating characteristic,
undisturbed by the Q it would switch.
"""

from __future__ import annotations

import time
import typing
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np
import pandas as pd

from radar_ekf.detector import DetectorSettings
from radar_ekf.experiments.executors import describe, executor_for, result_of, worker_count
from radar_ekf.experiments.filter_choice import ResolvedFilter, engine_for, resolved_filters
from radar_ekf.experiments.monte_carlo import FilterBatch, evaluate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.filters.base import BatchTrack, FilterSetup, FilterTrack
from radar_ekf.geometry import FloatArray
from radar_ekf.metrics import detection_delays, detector_rates, nees, target_parameters, time_quantiles
from radar_ekf.scenario.schema import Scenario
from radar_ekf.simulate import BatchSimulation, simulate_batch


def reference_tracks(
    resolved: ResolvedFilter, t: FloatArray, z: FloatArray, observer: FloatArray, setups: list[FilterSetup]
) -> tuple[list[FilterTrack], float]:
    """Runs ``z`` (n, T, 3) of one filter on the filterpy reference engine, one after the
    other; returns the tracks and the CPU seconds this process spent (a worker's unit of work)."""
    started = time.process_time()
    if resolved.kind == "ukf":
        from radar_ekf.filters.reference.ukf import SigmaPointParameters, run_filterpy_ukf

        assert resolved.sigma_points is not None
        points = SigmaPointParameters(*resolved.sigma_points)
        tracks = [run_filterpy_ukf(t, z[i], observer[i], s, points=points) for i, s in enumerate(setups)]
    elif resolved.imm is not None:
        from radar_ekf.filters.reference.imm import run_filterpy_imm

        tracks = [run_filterpy_imm(t, z[i], observer[i], s, resolved.imm) for i, s in enumerate(setups)]
    else:
        from radar_ekf.filters.reference.ekf import run_filterpy_ekf

        tracks = [run_filterpy_ekf(t, z[i], observer[i], s) for i, s in enumerate(setups)]
    return tracks, time.process_time() - started


def _run_engine(
    resolved: ResolvedFilter,
    batch: BatchSimulation,
    setups: list[FilterSetup],
    engine: str,
    executor: Executor | None = None,
    workers: int = 1,
    cluster: str | None = None,
) -> tuple[BatchTrack, float]:
    """The batch track and the CPU seconds of filtering it. With an ``executor``, the reference
    engine's runs are shared out in ``workers`` contiguous chunks (executors.py: a process pool
    or Dask): each run is filtered alone, so the result does not depend on where it ran."""
    t, z, obs, truth = batch.t, batch.z, batch.observer_used, batch.filter_truth
    if engine == "fast":
        from radar_ekf.filters.fast.ekf import run_fast_ekf  # numba: imported only when used
        from radar_ekf.filters.fast.imm import run_fast_imm

        started = time.process_time()  # counts every numba thread of this process
        if resolved.imm is not None:
            track = run_fast_imm(t, z, obs, truth, setups, resolved.imm)
        else:
            track = run_fast_ekf(t, z, obs, truth, setups)
        return track, time.process_time() - started
    if engine != "filterpy":
        raise ValueError(f"unknown engine {engine!r}")
    runs = len(setups)
    if executor is None or runs < 2:
        tracks, cpu = reference_tracks(resolved, t, z, obs, setups)
    else:
        parts_of = max(1, min(workers, runs))
        chunks = [c for c in np.array_split(np.arange(runs), parts_of) if c.size]
        futures = [executor.submit(reference_tracks, resolved, t, z[c], obs[c], [setups[i] for i in c]) for c in chunks]
        parts = [result_of(f, cluster) for f in futures]
        tracks = [tr for part, _ in parts for tr in part]
        cpu = sum(seconds for _, seconds in parts)
    return BatchTrack.stack(tracks, [nees(tr.x - truth[i], tr.P) for i, tr in enumerate(tracks)]), cpu


def run_filter(
    scenario: Scenario,
    batch: BatchSimulation,
    resolved: ResolvedFilter,
    engine: str = "fast",
    executor: Executor | None = None,
    workers: int = 1,
    cluster: str | None = None,
) -> tuple[list[FilterSetup], BatchTrack, float]:
    """One resolved filter over every run of ``batch``; returns the setups, the track and the
    CPU seconds the filtering took (all threads and worker processes; the fast engine's
    compilation excluded by a warm-up run). ``executor``/``workers``: where and in how many
    chunks the reference engine's runs go."""
    setups = filter_setups(
        scenario, batch.t, batch.z, batch.observer_used, resolved.detector.adapt,
        detector=resolved.detector, sigma_w=resolved.sigma_w,
    )  # fmt: skip
    engine = engine_for(resolved, engine)
    if engine == "fast":
        _run_engine(resolved, batch.select([0]), setups[:1], engine)  # compile or load the cache first
    track, cpu = _run_engine(resolved, batch, setups, engine, executor, workers, cluster)
    return setups, track, cpu


@dataclass
class CompareResult:
    """Every compared filter over the same N runs."""

    scenario: Scenario
    batch: BatchSimulation
    engine: str
    resolved: dict[str, ResolvedFilter]
    filters: dict[str, FilterBatch]
    cpu_seconds: dict[str, float]
    wall_seconds: float = 0.0
    tradeoff: pd.DataFrame | None = None
    executor: str = "1 process"  # where the reference-engine filters ran (executors.describe)

    @property
    def runs(self) -> int:
        return self.batch.runs


def run_compare(
    scenario: Scenario,
    runs: int | None = None,
    engine: str = "fast",
    tradeoff: bool = True,
    jobs: int = 1,
    cluster: str | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> CompareResult:
    """Simulate ``runs`` (default: the scenario's ``compare.runs``) seeded runs and filter them
    with every filter of the scenario (run i from ``SeedSequence(seed).spawn``'s child i, as in
    ``radar-ekf run --runs``); with ``tradeoff``, also the detector trade-off over the
    scenario's ``compare`` grid. ``jobs`` worker processes, or the Dask cluster ``cluster``
    (executors.py), take the reference-engine filters' runs (the UKF); the numbers do not depend
    on either. ``progress(done, total, now)`` hears of each filter (and the trade-off) as it starts
    and of the end."""
    started = time.perf_counter()
    runs = scenario.compare.runs if runs is None else runs
    settings = scenario.compare
    chosen = resolved_filters(scenario)
    with_tradeoff = tradeoff and bool(scenario.target.maneuvers)
    units = len(chosen) + int(with_tradeoff)

    def starting(done: int, now: str) -> None:
        if progress is not None:
            progress(done, units, now)

    needs_workers = any(engine_for(r, engine) == "filterpy" for r in chosen) and runs > 1
    # The executor first: a scheduler that cannot be reached fails before any work is done.
    with executor_for(jobs if needs_workers else 1, cluster if needs_workers else None) as executor:
        batch = simulate_batch(scenario, range(runs))
        truth = target_parameters(batch.true_state)
        result = CompareResult(scenario, batch, engine, {}, {}, {})
        result.executor = describe(jobs, cluster) if needs_workers else "1 process"
        workers = worker_count(executor, jobs)
        for index, resolved in enumerate(chosen):
            starting(index, f"{resolved.name} ({engine_for(resolved, engine)})")
            setups, track, cpu = run_filter(scenario, batch, resolved, engine, executor, workers, cluster)
            result.resolved[resolved.name] = resolved
            result.filters[resolved.name] = evaluate_batch(resolved.name, scenario, batch, setups, track, truth)
            result.cpu_seconds[resolved.name] = cpu
    if tradeoff and batch.maneuvers:
        starting(len(chosen), "detector trade-off")
        result.tradeoff = detector_tradeoff(
            scenario, batch, settings.tradeoff_alphas, settings.tradeoff_windows, settings.tradeoff_rhos, engine
        )
    starting(units, "done")
    result.wall_seconds = time.perf_counter() - started
    return result


def detector_tradeoff(
    scenario: Scenario,
    batch: BatchSimulation,
    alphas: typing.Sequence[float],
    windows: typing.Sequence[int],
    rhos: typing.Sequence[float] = (),
    engine: str = "fast",
) -> pd.DataFrame:
    """Detection delay against false-alarm rate for each window length and alpha (and each
    fading-memory rho and alpha), on the runs of ``batch`` with an EKF whose Q stays fixed.

    Rows: ``detector, window, rho, alpha, threshold, false_alarm_rate`` (flagged share of the
    decided steps before the turn, pooled over runs), ``delay_median_s, delay_p10_s,
    delay_p90_s`` (turn start to first flag; a run never flagged ranks last), the mean delay of
    the runs flagged and its standard error, ``detected_fraction``: all over the runs not
    already flagged when the turn started (:func:`detection_delays`), and the share that were."""
    rows = []
    configs: list[DetectorSettings] = [
        DetectorSettings.sliding(window, alpha, 1.0, adapt=False) for window in windows for alpha in alphas
    ]
    configs += [DetectorSettings.fading(rho, alpha, 1.0, adapt=False) for rho in rhos for alpha in alphas]
    for detector in configs:
        resolved = ResolvedFilter("tradeoff", "ekf", "chi2_window", scenario.filter.sigma_w_mps2, detector)
        _, track, _ = run_filter(scenario, batch, resolved, engine)
        rates = [
            detector_rates(batch.t, track.window_sum[i], track.maneuver[i], batch.maneuvers) for i in range(batch.runs)
        ]
        delays, already = detection_delays(rates)
        decided = sum(r.decided_before for r in rates)
        flagged = sum(r.false_alarm_rate * r.decided_before for r in rates if r.decided_before)
        q = time_quantiles(delays)
        detected = delays[np.isfinite(delays)]
        rows.append(
            {
                "detector": "fading_memory" if detector.kind == "fading" else "chi2_window",
                "window": detector.window,
                "rho": detector.rho if detector.kind == "fading" else float("nan"),
                "alpha": detector.alpha,
                "threshold": detector.threshold,
                "false_alarm_rate": flagged / decided if decided else float("nan"),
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
