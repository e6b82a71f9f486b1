"""Experiments: one seeded run of a scenario, filtered with the adaptive Q (as configured)
and, on the same measurements, with fixed Q so the adaptive Q's effect is visible."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from radar_ekf.detector import DetectorSettings, window_threshold
from radar_ekf.filters.base import FilterSetup, FilterTrack
from radar_ekf.filters.filterpy_ekf import run_filterpy_ekf
from radar_ekf.geometry import FloatArray
from radar_ekf.initialise import initial_estimate
from radar_ekf.metrics import (
    ConvergenceRow,
    DetectorRates,
    convergence_table,
    detector_rates,
    nees,
    parameter_errors,
    phase_masks,
    target_parameters,
)
from radar_ekf.models import measurement_noise
from radar_ekf.scenario import Scenario
from radar_ekf.simulate import Simulation, simulate

ADAPTIVE = "adaptive_q"
FIXED = "fixed_q"


def detector_settings(scenario: Scenario, adapt: bool) -> DetectorSettings:
    det = scenario.detector
    return DetectorSettings(det.window, det.alpha, window_threshold(det.window, det.alpha), det.q_factor, adapt)


def filter_setup(scenario: Scenario, sim: Simulation, adapt: bool) -> FilterSetup:
    """The numeric setup of one filter run: initial estimate, R, sigma_w, detector."""
    radar = scenario.radar
    R = measurement_noise(
        radar.sigma_range_m, np.radians(radar.sigma_bearing_deg), np.radians(radar.sigma_elevation_deg)
    )
    start = initial_estimate(sim.t, sim.z, sim.observer_position, R, scenario.filter.init, scenario.filter.p0_sigma)
    return FilterSetup(
        start.index, start.t0, start.x0, start.P0, R, scenario.filter.sigma_w_mps2, detector_settings(scenario, adapt)
    )


@dataclass
class FilterRun:
    """One filter's output on one run, with its derived parameters and statistics."""

    name: str
    setup: FilterSetup
    track: FilterTrack
    estimate: dict[str, FloatArray]
    errors: dict[str, FloatArray]
    nees: FloatArray
    convergence: list[ConvergenceRow]
    detector: DetectorRates


@dataclass
class RunResult:
    scenario: Scenario
    sim: Simulation
    truth: dict[str, FloatArray]
    filters: dict[str, FilterRun] = field(default_factory=dict)


def tolerances_of(scenario: Scenario) -> dict[str, float]:
    """Acceptance tolerance per parameter (deg, m/s, deg)."""
    conv = scenario.convergence
    return {"course": conv.course_tol_deg, "speed": conv.speed_tol_mps, "elevation": conv.elevation_tol_deg}


def filters_to_run(scenario: Scenario) -> dict[str, bool]:
    """Filter name -> adapt Q. With the detector disabled only the fixed-Q filter runs."""
    return {ADAPTIVE: True, FIXED: False} if scenario.detector.enabled else {FIXED: False}


def evaluate_track(
    name: str, scenario: Scenario, sim: Simulation, setup: FilterSetup, track: FilterTrack, truth: dict[str, FloatArray]
) -> FilterRun:
    estimate = target_parameters(track.x)
    errors = parameter_errors(estimate, truth)
    tolerances = tolerances_of(scenario)
    phases = phase_masks(sim.t, track.estimated, sim.maneuvers)
    return FilterRun(
        name=name,
        setup=setup,
        track=track,
        estimate=estimate,
        errors=errors,
        nees=nees(track.x - sim.true_state, track.P),
        convergence=convergence_table(name, sim.t, errors, tolerances, phases),
        detector=detector_rates(sim.t, track.window_sum, track.maneuver, sim.maneuvers),
    )


def run_single(scenario: Scenario, run_index: int = 0) -> RunResult:
    """Simulate run ``run_index`` and filter it with each configured filter (reference engine)."""
    sim = simulate(scenario, run_index)
    result = RunResult(scenario, sim, target_parameters(sim.true_state))
    for name, adapt in filters_to_run(scenario).items():
        setup = filter_setup(scenario, sim, adapt)
        track = run_filterpy_ekf(sim.t, sim.z, sim.observer_position, setup)
        result.filters[name] = evaluate_track(name, scenario, sim, setup, track, result.truth)
    return result
