"""A scenario's PCRLBs (bounds.py) along its planned trajectory, from run 0's start:

- ``cv``: the filter's own model, the scenario's base Q (``filter.sigma_w_mps2``) at every
  step: what a tracker could reach if the target moved as the filter assumes;
- ``truth``: the target as it is simulated: its own white acceleration
  (``target.process_noise_mps2``, none in the bundled scenarios) and, during a manoeuvre, the
  best-fitting Gaussian of the manoeuvre's departure from constant velocity
  (bounds.maneuver_noise, from each step's departure from constant velocity).

Both use R of the radar (plus ``observer.gps_sigma_m^2 H_r H_r^T`` for the observer position's
error, the filter's own model of it), ``radar.p_detect``, no measurement outside ``radar.coverage``,
and J(t0) = P0^-1 of run 0's filter
(its start sample and P0, as in run.json). docs/model.md, "Bounds", gives the choices."""

from __future__ import annotations

import numpy as np

from radar_ekf import portable
from radar_ekf.evaluation.bounds import Bound, information_recursion_runs, maneuver_departures, measurement_jacobians
from radar_ekf.experiments.simulation import in_coverage, maneuver_intervals, noise_free_truth
from radar_ekf.filters.base import FilterSetup
from radar_ekf.filters.models import DIM_X, measurement_noise, process_noise
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.schema import Scenario, radar_sigmas


def white_noise_steps(t: FloatArray, sigma: float) -> FloatArray:
    """Q(k) = sigma^2 Gamma Gamma^T over each step into sample k (T, 6, 6); zero at k = 0."""
    steps = np.zeros((t.size, DIM_X, DIM_X))
    if sigma > 0.0:
        for k in range(1, t.size):
            steps[k] = process_noise(float(t[k] - t[k - 1]), sigma)
    return steps


def scenario_bounds(scenario: Scenario, t: FloatArray, setup: FilterSetup) -> list[Bound]:
    """The ``cv`` and ``truth`` bounds of ``scenario`` at the samples ``t`` from ``setup``'s
    start (run 0's filter setup), along its planned trajectory."""
    target_position, target_velocity, observer_position = noise_free_truth(scenario, t)
    bounds = run_bounds(
        scenario, t, observer_position, target_position[None], target_velocity[None],
        [maneuver_intervals(scenario)], [setup],
    )  # fmt: skip
    start = setup.start_index
    return [Bound(name, t[start:], position[0, start:], velocity[0, start:])
            for name, (position, velocity) in bounds.items()]  # fmt: skip


def run_bounds(
    scenario: Scenario,
    t: FloatArray,
    observer_position: FloatArray,
    target_position: FloatArray,
    target_velocity: FloatArray,
    run_maneuvers: list[list[tuple[float, float]]],
    setups: list[FilterSetup],
    seen: np.ndarray | None = None,
) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Both bounds of N runs, each along its own planned (noise-free) target motion
    ``target_position``/``target_velocity`` (N, T, 3) with its manoeuvres and from its own
    filter start: name -> (position, velocity) bounds (N, T), NaN before a run's start and at a
    recorded flight's holes. ``seen`` (N, T): where the radar sees each run's target (the
    simulation's, when the site is the run's own), else from ``radar.coverage``.

    Through a hole the bound coasts: no measurement, the truth continued at constant velocity,
    so the step out of the hole carries the whole hole's departure from constant velocity (what
    a tracker coasting through it faces)."""
    holes = ~np.isfinite(target_position[..., 0])
    if holes.any():
        target_position, target_velocity = coasted_through_holes(t, target_position, target_velocity)
    truth_state = np.concatenate((target_velocity, target_position - observer_position), axis=-1)
    radar = scenario.radar
    R = measurement_noise(
        radar.sigma_range_m, np.radians(radar.sigma_bearing_deg), np.radians(radar.sigma_elevation_deg)
    )
    noise = np.broadcast_to(R, (t.size, 3, 3))
    gps = scenario.observer.gps_sigma_m
    if gps > 0.0:
        H_r = measurement_jacobians(truth_state.reshape(-1, DIM_X))[:, :, 3:6]
        noise = R + gps**2 * portable.matmul(H_r, np.swapaxes(H_r, -1, -2)).reshape((*truth_state.shape[:2], 3, 3))
    # A recorded target departs from constant velocity everywhere, not in its found manoeuvres only.
    spans = [[(float(t[0]), float(t[-1]))]] * len(setups) if scenario.is_recorded else run_maneuvers
    departures = np.stack([maneuver_departures(t, target_position[n], target_velocity[n], spans[n])
                           for n in range(len(setups))])  # fmt: skip
    start = np.array([s.start_index for s in setups])
    P0 = np.stack([s.P0 for s in setups])
    steps = {
        "cv": (white_noise_steps(t, scenario.filter.sigma_w_mps2), None),
        "truth": (white_noise_steps(t, scenario.target.process_noise_mps2), departures),
    }
    covered = seen
    if covered is None and (radar.coverage is not None or holes.any()):
        covered = in_coverage(scenario, truth_state[..., 3:], observer_position) & ~holes
    detection = {"cv": radar.p_detect, "truth": radar.p_detect}
    if radar.clutter is not None:  # the truth's bound with the clutter's information reduction factor
        steps["clutter"] = steps["truth"]
        detection["clutter"] = clutter_information_factor(scenario)
    out = {
        name: information_recursion_runs(t, truth_state, start, P0, shared, drawn, noise, detection[name], covered)
        for name, (shared, drawn) in steps.items()
    }
    for position, velocity in out.values():
        position[holes], velocity[holes] = np.nan, np.nan
    return out


def clutter_information_factor(scenario: Scenario) -> float:
    """q of clutter_bound.py for the scenario's clutter density (whitened by R: lambda
    sigma_r sigma_b sigma_e), ``radar.p_detect`` and ``radar.clutter.bound_gate_probability``."""
    from radar_ekf.evaluation.clutter_bound import information_reduction_factor

    radar = scenario.radar
    assert radar.clutter is not None
    sigmas = radar_sigmas(radar)
    whitened = radar.clutter.density(sigmas) * float(np.prod(sigmas))
    return information_reduction_factor(whitened, radar.p_detect, radar.clutter.bound_gate_probability)[0]


def coasted_through_holes(t: FloatArray, position: FloatArray, velocity: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Truth (N, T, 3) with each hole (NaN) filled at constant velocity from the last sample
    before it (``p(k) = p(j) + (t_k - t_j) v(j)``, ``v(k) = v(j)``); a hole at a run's start is
    continued back from the first sample after it (no bound is made there: no filter has started)."""
    position, velocity = position.copy(), velocity.copy()
    for n in range(position.shape[0]):
        has = np.isfinite(position[n, :, 0])
        if has.all() or not has.any():
            continue
        index = np.where(has, np.arange(t.size), -1)
        last = np.maximum.accumulate(index)
        first = int(np.argmax(has))
        last[last < 0] = first
        fill = ~has
        j = last[fill]
        position[n, fill] = position[n, j] + (t[fill] - t[j])[:, None] * velocity[n, j]
        velocity[n, fill] = velocity[n, j]
    return position, velocity
