"""A Monte Carlo batch: many seeded runs of a scenario (run i from ``SeedSequence(seed)``
child i), filtered with adaptive and fixed Q on the reference or the fast engine, and
evaluated run by run and step by step."""

from __future__ import annotations

import time
import typing
from dataclasses import dataclass

import numpy as np

from radar_ekf.experiments.single import ADAPTIVE, filter_setups, filters_to_run, tolerances_of
from radar_ekf.filters.base import BatchTrack, FilterSetup
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.geometry import FloatArray
from radar_ekf.metrics import (
    DetectorRates,
    convergence_arrays,
    detector_rates,
    nees,
    parameter_errors,
    phase_masks,
    step_statistics,
    target_parameters,
)
from radar_ekf.scenario.schema import Scenario
from radar_ekf.simulate import BatchSimulation, simulate_batch


@dataclass
class FilterBatch:
    """One filter over the N runs of a Monte Carlo batch."""

    name: str
    setups: list[FilterSetup]
    track: BatchTrack
    errors: dict[str, FloatArray]  # (N, T)
    convergence: dict[tuple[str, str], FloatArray]  # (phase, parameter) -> (N,), NaN = not converged
    steps: dict[str, FloatArray]  # per-step statistics over runs (metrics.step_statistics)
    detector: list[DetectorRates]  # per run

    @property
    def diverged(self) -> np.ndarray:
        return np.asarray(self.track.failed_at >= 0)


@dataclass
class MonteCarloResult:
    scenario: Scenario
    batch: BatchSimulation
    engine: str
    filters: dict[str, FilterBatch]
    filter_seconds: float
    prefix: tuple[int, ...] = ()


def filter_batch(
    scenario: Scenario, batch: BatchSimulation, adapt: bool, engine: str
) -> tuple[list[FilterSetup], BatchTrack]:
    """Run one filter over every run of ``batch`` with the chosen engine."""
    setups = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt)
    if engine == "fast":
        from radar_ekf.filters.fast.ekf import run_fast_ekf  # numba: imported only when used

        return setups, run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups)
    if engine != "filterpy":
        raise ValueError(f"unknown engine {engine!r}")
    truth = batch.filter_truth
    tracks = [run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], s) for i, s in enumerate(setups)]
    return setups, BatchTrack.stack(tracks, [nees(tr.x - truth[i], tr.P) for i, tr in enumerate(tracks)])


def evaluate_batch(
    name: str,
    scenario: Scenario,
    batch: BatchSimulation,
    setups: list[FilterSetup],
    track: BatchTrack,
    truth: dict[str, FloatArray],
) -> FilterBatch:
    estimate = target_parameters(track.x)
    errors = parameter_errors(estimate, truth)
    # Runs may start at different samples (missed detections): phases start at the earliest;
    # a run's samples before its own start have no estimate and count as out of tolerance.
    phases = phase_masks(batch.t, min(s.t0 for s in setups), batch.maneuvers)
    return FilterBatch(
        name=name,
        setups=setups,
        track=track,
        errors=errors,
        convergence=convergence_arrays(batch.t, errors, tolerances_of(scenario), phases),
        steps=step_statistics(batch.filter_truth, track.x, track.nees, track.nis, track.maneuver, errors),
        detector=[
            detector_rates(batch.t, track.window_sum[i], track.maneuver[i], batch.maneuvers) for i in range(batch.runs)
        ],
    )


def run_monte_carlo(
    scenario: Scenario,
    runs: int,
    engine: str = "fast",
    prefix: tuple[int, ...] = (),
    filters_wanted: typing.Sequence[str] | None = None,
) -> MonteCarloResult:
    """``runs`` seeded runs (run i from ``SeedSequence(root).spawn``'s child i, or from
    ``spawn_key = (*prefix, i)`` in a sweep cell), each filtered by every configured filter
    (or by ``filters_wanted``: names from ``adaptive_q``, ``fixed_q``)."""
    batch = simulate_batch(scenario, range(runs), prefix)
    truth = target_parameters(batch.true_state)
    filters: dict[str, FilterBatch] = {}
    seconds = 0.0
    chosen = filters_to_run(scenario) if filters_wanted is None else {n: n == ADAPTIVE for n in filters_wanted}
    for name, adapt in chosen.items():
        started = time.perf_counter()
        setups, track = filter_batch(scenario, batch, adapt, engine)
        seconds += time.perf_counter() - started
        filters[name] = evaluate_batch(name, scenario, batch, setups, track, truth)
    return MonteCarloResult(scenario, batch, engine, filters, seconds, prefix)
