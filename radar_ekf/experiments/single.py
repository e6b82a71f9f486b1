"""One run: a seeded simulated run of a scenario filtered with the adaptive Q (as configured)
and, on the same measurements, with fixed Q so the adaptive Q's effect is visible; or recorded
measurements filtered with a track config. Both end in the same per-filter evaluation."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.evaluation.bounds import Bound
from radar_ekf.evaluation.metrics import (
    ConvergenceRow,
    DetectorRates,
    convergence_table,
    detector_rates,
    nees,
    parameter_errors,
    parameter_sigmas,
    phase_masks,
    target_parameters,
)
from radar_ekf.experiments.bounds import scenario_bounds
from radar_ekf.experiments.simulation import Simulation, realised_scenario, simulate
from radar_ekf.filters.base import AssociationSettings, FilterSetup, FilterTrack, TurnModel
from radar_ekf.filters.detector import DetectorSettings
from radar_ekf.filters.initialise import initial_estimates
from radar_ekf.filters.models import constrain_estimate, measurement_noise
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.schema import Scenario, TrackConfig
from radar_ekf.sensor.measurement_files import Measurements

ADAPTIVE = "adaptive_q"


FIXED = "fixed_q"


FilterSource = Scenario | TrackConfig  # both carry radar (sigmas), filter and detector sections


def detector_settings(scenario: FilterSource, adapt: bool) -> DetectorSettings:
    det = scenario.detector
    return DetectorSettings.sliding(det.window, det.alpha, det.q_factor, adapt)


def filter_setups(
    scenario: FilterSource,
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    adapt: bool,
    sigma_rows: FloatArray | None = None,
    detector: DetectorSettings | None = None,
    sigma_w: float | None = None,
    turn: TurnModel | None = None,
    association: AssociationSettings | None = None,
    max_speed: float = math.inf,
    restart_after: float = math.inf,
    max_climb_rate: float = math.inf,
) -> list[FilterSetup]:
    """The numeric setup of one filter on each run of ``z`` (N, T, 3): initial estimate, R,
    sigma_w, detector (the scenario's unless ``detector`` / ``sigma_w`` are given), the CT
    model's settings ``turn`` (None: constant velocity), its ``association`` in clutter, the
    bounds ``max_speed`` and ``max_climb_rate`` on every updated estimate's speed and climb rate
    (m/s), the gap ``restart_after`` (s) after which a detection restarts the track. The
    initialisation is computed for all runs at once, from the target's own detections ``z``
    (a track is started on the target: track initiation in clutter is not modelled), and held
    to the speed and climb-rate bounds as an update's estimate is (models.constrain_estimate):
    a start followed by a gap coasts on it."""
    radar = scenario.radar
    R = measurement_noise(
        radar.sigma_range_m, np.radians(radar.sigma_bearing_deg), np.radians(radar.sigma_elevation_deg)
    )
    start = initial_estimates(t, z, observer, R, scenario.filter.init, scenario.filter.p0_sigma, sigma_rows)
    detector = detector_settings(scenario, adapt) if detector is None else detector
    sigma_w = scenario.filter.sigma_w_mps2 if sigma_w is None else sigma_w
    observer_sigma = scenario.filter.observer_sigma_m
    x0 = start.x0
    if math.isfinite(max_speed) or math.isfinite(max_climb_rate):
        x0 = start.x0.copy()
        for n in range(x0.shape[0]):  # a run never started has a NaN x0: outside no bound
            constrain_estimate(x0[n], start.P0[n], max_speed, math.inf, max_climb_rate)
    return [
        FilterSetup(
            int(start.index[n]),
            float(start.t0[n]),
            x0[n],
            start.P0[n],
            R,
            sigma_w,
            detector,
            observer_sigma,
            turn,
            association,
            max_speed,
            restart_after,
            max_climb_rate,
        )
        for n in range(z.shape[0])
    ]


def filter_setup(scenario: Scenario, sim: Simulation, adapt: bool) -> FilterSetup:
    """:func:`filter_setups` of a single run."""
    return filter_setups(scenario, sim.t, sim.z[None], sim.observer_used[None], adapt)[0]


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
    engine: str = "filterpy"
    bounds: list[Bound] = field(default_factory=list)  # the PCRLBs from this run's start (bounds.csv)


def tolerances_of(scenario: Scenario) -> dict[str, float]:
    """Acceptance tolerance per parameter (deg, m/s, deg)."""
    conv = scenario.convergence
    return {"course": conv.course_tol_deg, "speed": conv.speed_tol_mps, "elevation": conv.elevation_tol_deg}


def filters_to_run(scenario: FilterSource) -> dict[str, bool]:
    """Filter name -> adapt Q. With the detector disabled only the fixed-Q filter runs."""
    return {ADAPTIVE: True, FIXED: False} if scenario.detector.enabled else {FIXED: False}


def evaluate_track(
    name: str, scenario: Scenario, sim: Simulation, setup: FilterSetup, track: FilterTrack, truth: dict[str, FloatArray]
) -> FilterRun:
    estimate = target_parameters(track.x)
    errors = parameter_errors(estimate, truth)
    tolerances = tolerances_of(scenario)
    phases = phase_masks(sim.t, setup.t0, sim.maneuvers)
    return FilterRun(
        name=name,
        setup=setup,
        track=track,
        estimate=estimate,
        errors=errors,
        nees=nees(track.x - sim.filter_truth, track.P),
        convergence=convergence_table(name, sim.t, errors, tolerances, phases),
        detector=detector_rates(sim.t, track.window_sum, track.maneuver, sim.maneuvers),
    )


def run_single(scenario: Scenario, run_index: int = 0, engine: str = "filterpy", source: str = "") -> RunResult:
    """Simulate run ``run_index`` and filter it with each configured filter. A run with fewer
    than two detections cannot start the filter: that is an InputError naming ``source``
    (the scenario file) and ``radar.p_detect`` (a Monte Carlo counts such runs instead)."""
    sim = simulate(scenario, run_index)
    result = RunResult(scenario, sim, target_parameters(sim.true_state), engine=engine)
    for name, adapt in filters_to_run(scenario).items():
        setup = filter_setup(scenario, sim, adapt)
        if setup.start_index >= sim.t.size:
            detections = int(np.isfinite(sim.z[:, 0]).sum())
            raise InputError(
                source or scenario.name,
                "radar.p_detect",
                f"run {run_index} has {detections} detection(s) in {scenario.duration_s:g} s at p_detect "
                f"{scenario.radar.p_detect:g}, and the filter needs two to start",
            )
        if engine == "fast":
            from radar_ekf.filters.fast.ekf import run_fast_ekf

            batch_track = run_fast_ekf(sim.t, sim.z[None], sim.observer_used[None], sim.filter_truth[None], [setup])
            track = batch_track.run(0)
        elif engine == "filterpy":
            track = run_filterpy_ekf(sim.t, sim.z, sim.observer_used, setup)
        else:
            raise ValueError(f"unknown engine {engine!r}")
        result.filters[name] = evaluate_track(name, scenario, sim, setup, track, result.truth)
    # the initialisation is the same for every filter; a random target: the run's own draw
    result.bounds = scenario_bounds(realised_scenario(scenario, sim.seed), sim.t, setup)
    return result


@dataclass
class TrackedFilter:
    """One filter on a recorded measurement file: no truth, so no errors or NEES."""

    name: str
    setup: FilterSetup
    track: FilterTrack
    estimate: dict[str, FloatArray]
    sigmas: dict[str, FloatArray]


@dataclass
class TrackResult:
    config: TrackConfig
    measurements: Measurements
    filters: dict[str, TrackedFilter]
    engine: str


def track_measurements(config: TrackConfig, meas: Measurements, engine: str = "filterpy") -> TrackResult:
    """Filter a recorded measurement file with each configured filter (adaptive and fixed Q)."""
    filters: dict[str, TrackedFilter] = {}
    association = None
    if config.association is not None:
        from radar_ekf.experiments.filter_choice import association_settings

        association = association_settings(config, config.association)
    for name, adapt in filters_to_run(config).items():
        setup = filter_setups(
            config, meas.t, meas.z[None], meas.observer[None], adapt, meas.sigma_rows, association=association
        )[0]
        if engine == "fast":
            from radar_ekf.filters.fast.ekf import run_fast_ekf

            no_truth = np.zeros((1, meas.t.size, 6))  # NEES needs a truth; recorded data has none
            rows = None if meas.sigma_rows is None else meas.sigma_rows[None]
            clutter = None if meas.clutter is None else meas.clutter[None]
            counts = None if meas.clutter_count is None else meas.clutter_count[None]
            track = run_fast_ekf(
                meas.t, meas.z[None], meas.observer[None], no_truth, [setup], sigma_rows=rows, clutter=clutter,
                clutter_count=counts,
            ).run(0)  # fmt: skip
        elif engine == "filterpy":
            track = run_filterpy_ekf(
                meas.t, meas.z, meas.observer, setup, meas.sigma_rows, meas.clutter, meas.clutter_count
            )
        else:
            raise ValueError(f"unknown engine {engine!r}")
        filters[name] = TrackedFilter(
            name, setup, track, target_parameters(track.x), parameter_sigmas(track.x, track.P)
        )
    return TrackResult(config, meas, filters, engine)
