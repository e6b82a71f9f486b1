"""The PCRLB recursion (radar_ekf/evaluation/bounds.py) against a second implementation written
differently, and the manoeuvre noise against its definition."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from radar_ekf.evaluation.bounds import (
    information_recursion,
    information_recursion_runs,
    maneuver_departures,
    maneuver_noise,
    measurement_jacobians,
)
from radar_ekf.experiments.bounds import scenario_bounds, white_noise_steps
from radar_ekf.experiments.simulation import maneuver_intervals, noise_free_truth, simulate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.filters.models import measurement_jacobian, measurement_noise
from radar_ekf.scenario.loading import load_scenario

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"
# Floating point: the two recursions order their operations differently over ~800 steps of
# 6x6 algebra whose covariances span ~1e-2..1e7 (condition ~1e9); what they bound, sqrt(trace)
# of a block, is dominated by the large eigenvalues and agrees far closer than that.
AGREEMENT = 1e-9


def covariance_form(
    t: np.ndarray, truth: np.ndarray, start: int, P0: np.ndarray, Q: np.ndarray, R: np.ndarray, p_detect: float
) -> tuple[np.ndarray, np.ndarray]:
    """The same bound as a Kalman covariance recursion: P = F P F^T + Q, then the three
    measurements one at a time as scalars after whitening R = L L^T (H' = L^-1 H, unit noise,
    each scaled by 1/p_d), with the scalar update P -= P h h^T P / (h^T P h + 1/p_d). Equal to
    the information form J = (F P F^T + Q)^-1 + p_d H^T R^-1 H by the matrix inversion lemma."""
    P = P0.copy()
    position, velocity = [np.sqrt(P[3, 3] + P[4, 4] + P[5, 5])], [np.sqrt(P[0, 0] + P[1, 1] + P[2, 2])]
    for k in range(start + 1, t.size):
        dt = t[k] - t[k - 1]
        F = np.eye(6)
        for i in range(3):
            F[3 + i, i] = dt
        P = F @ P @ F.T + Q[k]
        L = np.linalg.cholesky(R[k])
        whitened = np.linalg.solve(L, measurement_jacobian(truth[k]))
        for h in whitened:
            Ph = P @ h
            P = P - np.outer(Ph, Ph) / (h @ Ph + 1.0 / p_detect)
        P = 0.5 * (P + P.T)
        position.append(np.sqrt(P[3, 3] + P[4, 4] + P[5, 5]))
        velocity.append(np.sqrt(P[0, 0] + P[1, 1] + P[2, 2]))
    return np.array(position), np.array(velocity)


def scenario_inputs(name: str, overrides: tuple[str, ...] = ()) -> tuple:
    scenario = load_scenario(SCENARIOS / name, overrides)
    batch = simulate_batch(scenario, [0])
    setup = filter_setups(scenario, batch.t, batch.z, batch.observer_used, True)[0]
    position, velocity, observer = noise_free_truth(scenario, batch.t)
    truth = np.hstack((velocity, position - observer))
    radar = scenario.radar
    R = measurement_noise(
        radar.sigma_range_m, np.radians(radar.sigma_bearing_deg), np.radians(radar.sigma_elevation_deg)
    )
    return scenario, batch.t, setup, truth, np.broadcast_to(R, (batch.t.size, 3, 3)), position, velocity


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("s2.yaml", ()),
        ("s2.yaml", ("radar.p_detect=0.7", "radar.time_jitter_s=0.2", "target.process_noise_mps2=0.5")),
        ("s1.yaml", ()),
    ],
)
def test_information_recursion_equals_the_covariance_form(name: str, overrides: tuple[str, ...]) -> None:
    scenario, t, setup, truth, R, position, velocity = scenario_inputs(name, overrides)
    for Q in (
        white_noise_steps(t, scenario.filter.sigma_w_mps2),
        white_noise_steps(t, scenario.target.process_noise_mps2)
        + maneuver_noise(t, position, velocity, maneuver_intervals(scenario)),
    ):
        got = information_recursion(t, truth, setup.start_index, setup.P0, Q, R, scenario.radar.p_detect)
        want = covariance_form(t, truth, setup.start_index, setup.P0, Q, R, scenario.radar.p_detect)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g, w, rtol=AGREEMENT, atol=0.0)


def test_scenario_bounds_are_the_recursions_with_the_scenario_noise() -> None:
    """scenario_bounds wires the recursions as documented: ``cv`` with Q(sigma_w), ``truth``
    with the manoeuvre's noise and no white noise (s2 has none); they start at run 0's t0 from
    sqrt(trace P0), coincide until the turn, and the truth bound rises only inside it."""
    scenario, t, setup, _, _, _, _ = scenario_inputs("s2.yaml")
    cv, true = scenario_bounds(scenario, t, setup)
    assert (cv.name, true.name) == ("cv", "truth")
    assert cv.t[0] == setup.t0 == true.t[0]
    assert cv.position_rmse_m[0] == pytest.approx(np.sqrt(np.trace(setup.P0[3:, 3:])), rel=1e-15)
    start, end = maneuver_intervals(scenario)[0]
    assert (start, round(end, 1)) == (300.0, 341.7)
    before = true.t < start
    # The bound is monotone in Q: no noise before the turn (truth) bounds below sigma_w's (cv).
    assert (true.position_rmse_m[before][1:] < cv.position_rmse_m[before][1:]).all()
    # The turn's noise lifts the truth bound at once.
    rising = np.diff(true.position_rmse_m) > 0
    assert rising[(true.t[1:] > start) & (true.t[1:] <= start + 5)].all()


def test_maneuver_noise_is_the_departure_from_constant_velocity_in_the_turn_only() -> None:
    scenario, t, _, _, _, position, velocity = scenario_inputs("s2.yaml")
    Q = maneuver_noise(t, position, velocity, maneuver_intervals(scenario))
    inside = np.array([np.abs(q).max() > 0 for q in Q])
    assert np.flatnonzero(inside).tolist() == list(range(301, 343))  # steps into samples 301..342 overlap 300..341.7
    k = 320
    w = np.concatenate((velocity[k] - velocity[k - 1], position[k] - position[k - 1] - velocity[k - 1]))
    np.testing.assert_array_equal(Q[k], np.outer(w, w))
    # 400 m/s at 3 deg/s: the velocity turns by 2 * 400 * sin(1.5 deg) = 20.9 m/s per second.
    assert np.linalg.norm(w[:3]) == pytest.approx(2 * 400 * np.sin(np.radians(1.5)), rel=1e-12)
    # A noise-free CV step has none (Phi x is exact): the departure is zero off the manoeuvre.
    k = 200
    np.testing.assert_allclose(position[k], position[k - 1] + velocity[k - 1], rtol=0, atol=1e-9)


def test_scenario_bounds_add_the_observer_position_error_to_R() -> None:
    """With GPS error on the observer, R(k) = R + sigma^2 H_r H_r^T at the truth (the filters'
    own model of it): scenario_bounds equals the recursion given that R explicitly, and the
    error loosens the bound."""
    scenario, t, setup, truth, R, _, _ = scenario_inputs("s2.yaml", ("observer.gps_sigma_m=30",))
    with_gps = np.array(
        [R[k] + 30.0**2 * (lambda Hr: Hr @ Hr.T)(measurement_jacobian(truth[k])[:, 3:6]) for k in range(t.size)]
    )
    Q = white_noise_steps(t, scenario.filter.sigma_w_mps2)
    want = information_recursion(t, truth, setup.start_index, setup.P0, Q, with_gps, 1.0)
    cv = scenario_bounds(scenario, t, setup)[0]
    np.testing.assert_allclose(cv.position_rmse_m, want[0], rtol=1e-12)
    np.testing.assert_allclose(cv.velocity_rmse_mps, want[1], rtol=1e-12)
    without = information_recursion(t, truth, setup.start_index, setup.P0, Q, R, 1.0)[0]
    assert (cv.position_rmse_m[1:] > without[1:]).all()


def test_no_bound_for_a_run_whose_filter_never_starts() -> None:
    _, t, setup, truth, R, _, _ = scenario_inputs("s2.yaml")
    position, velocity = information_recursion(t, truth, t.size, setup.P0, white_noise_steps(t, 0.1), R, 1.0)
    assert position.size == velocity.size == 0


def test_more_detections_tighten_the_bound() -> None:
    _, t, setup, truth, R, _, _ = scenario_inputs("s2.yaml")
    Q = white_noise_steps(t, 0.1)
    tight = information_recursion(t, truth, setup.start_index, setup.P0, Q, R, 1.0)[0]
    loose = information_recursion(t, truth, setup.start_index, setup.P0, Q, R, 0.5)[0]
    assert (tight[1:] < loose[1:]).all()


def test_outside_coverage_a_step_has_no_measurement() -> None:
    """Covered everywhere: the same floats as without the mask. A gap of 30 scans: the bound
    grows through it by the prediction alone (each step above the one before) and shrinks again
    after it; before it nothing changes, after it the bound is nowhere lower."""
    _, t, setup, truth, R, _, _ = scenario_inputs("s2.yaml")
    Q = white_noise_steps(t, 0.1)
    start = np.array([setup.start_index])
    args = (t, truth[None], start, setup.P0[None], Q, None, R, 1.0)
    plain = information_recursion_runs(*args)
    everywhere = information_recursion_runs(*args, np.ones((1, t.size), dtype=bool))
    for a, b in zip(plain, everywhere, strict=True):
        np.testing.assert_array_equal(a, b)
    covered = np.ones((1, t.size), dtype=bool)
    covered[0, 400:430] = False
    position, _ = information_recursion_runs(*args, covered)
    assert (np.diff(position[0, 399:430]) > 0).all() and position[0, 440] < position[0, 429]
    np.testing.assert_array_equal(position[0, :400], plain[0][0, :400])
    assert (position[0, 400:] >= plain[0][0, 400:]).all()


def test_runs_at_once_equal_one_run_at_a_time() -> None:
    """information_recursion_runs over runs with their own starts, P0, departures (a turn each)
    and R per run equals the covariance form run by run, NaN before each start; a run whose P0
    is not positive definite has no bound after its start and leaves the others alone."""
    scenario, t, _, truth, R, position, velocity = scenario_inputs("s2.yaml", ("observer.gps_sigma_m=5",))
    batch = simulate_batch(scenario, range(4))
    setups = filter_setups(scenario, batch.t, batch.z, batch.observer_used, True)
    starts = np.array([s.start_index for s in setups]) + np.array([0, 3, 7, 0])
    P0 = np.stack([s.P0 for s in setups])
    P0[3] = -P0[3]  # not positive definite
    shifted = [[(300.0 + 10 * n, 340.0 + 10 * n)] for n in range(4)]
    departures = np.stack([maneuver_departures(t, position, velocity, m) for m in shifted])
    per_run_R = np.broadcast_to(R, (4, *R.shape)) * np.array([1.0, 2.0, 0.5, 1.0])[:, None, None, None]
    shared = white_noise_steps(t, 0.05)
    truths = np.broadcast_to(truth, (4, *truth.shape))
    got = information_recursion_runs(t, truths, starts, P0, shared, departures, per_run_R, 0.9)
    for n in range(3):
        Q = shared + departures[n][:, :, None] * departures[n][:, None, :]
        want = covariance_form(t, truth, int(starts[n]), P0[n], Q, per_run_R[n], 0.9)
        for g, w in zip(got, want, strict=True):
            assert np.isnan(g[n, : starts[n]]).all()
            np.testing.assert_allclose(g[n, starts[n] :], w, rtol=AGREEMENT, atol=0.0)
    assert np.isnan(got[0][3, starts[3] + 1 :]).all()


def test_measurement_jacobians_are_the_same_floats() -> None:
    _, _, _, truth, _, _, _ = scenario_inputs("s2.yaml")
    stacked = measurement_jacobians(truth)
    for k in range(0, truth.shape[0], 37):
        np.testing.assert_array_equal(stacked[k], measurement_jacobian(truth[k]))


def test_through_a_hole_the_truth_coasts_and_the_exit_carries_the_departure() -> None:
    """coasted_through_holes: inside a hole constant velocity from the last sample before it,
    so every departure from constant velocity inside it is zero and the step out of it carries
    the whole hole's (the departure one step over the hole would have, floating point)."""
    from radar_ekf.experiments.bounds import coasted_through_holes

    t = np.arange(0.0, 40.0, 4.0)
    rng = np.random.default_rng(3)
    velocity = np.cumsum(rng.normal(0.0, 2.0, (1, t.size, 3)), axis=1) + 100.0
    position = np.cumsum(velocity * 4.0, axis=1)
    holed_p, holed_v = position.copy(), velocity.copy()
    holed_p[0, 3:6], holed_v[0, 3:6] = np.nan, np.nan  # scans 3, 4, 5 without truth
    filled_p, filled_v = coasted_through_holes(t, holed_p, holed_v)
    np.testing.assert_array_equal(filled_p[0, ~np.isnan(holed_p[0, :, 0])], position[0, ~np.isnan(holed_p[0, :, 0])])
    w = maneuver_departures(t, filled_p[0], filled_v[0], [(float(t[0]), float(t[-1]))])
    assert np.abs(w[3:6]).max() < 1e-9 * np.abs(position).max()  # inside the hole: none
    over = position[0, 6] - position[0, 2] - (t[6] - t[2]) * velocity[0, 2]  # one step across the hole
    np.testing.assert_allclose(w[6, 3:], over, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(w[6, :3], velocity[0, 6] - velocity[0, 2])
