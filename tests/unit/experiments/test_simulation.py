"""Truth kinematics of Table 1's tracks and the measurement noise."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.experiments.simulation import simulate
from radar_ekf.geometry import cartesian_to_polar, wrap_180, wrap_pi
from radar_ekf.scenario.schema import Scenario
from radar_ekf.scenario.seeds import run_seed
from radar_ekf.stats import chi2_quantile
from radar_ekf.truth.planned import observer_start, plan_segments, target_segments, trajectory
from tests.conftest import scenario_with, straight_scenario


def fine_truth(scenario: Scenario, step: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(0.0, scenario.duration_s + step / 2, step)
    origin = observer_start(scenario.observer)
    obs = scenario.observer
    observer, _ = trajectory(plan_segments(origin, obs.course_deg, obs.speed_mps, obs.climb_rate_mps, []), t)
    position, velocity = trajectory(target_segments(scenario.target, origin), t)
    return t, observer, position, velocity


@pytest.mark.parametrize("name", ["s1", "s2"])
def test_speed_is_constant_through_the_turn(name: str, request: pytest.FixtureRequest) -> None:
    scenario: Scenario = request.getfixturevalue(name)
    _, _, _, velocity = fine_truth(scenario)
    np.testing.assert_allclose(np.hypot(velocity[:, 0], velocity[:, 1]), scenario.target.speed_mps, rtol=1e-13)
    assert np.all(velocity[:, 2] == 0.0)


@pytest.mark.parametrize(("name", "final", "sweep"), [("s1", 235.0, 100.0), ("s2", 295.0, 125.0)])
def test_turn_rate_final_course_and_timing(
    name: str, final: float, sweep: float, request: pytest.FixtureRequest
) -> None:
    """3 deg/s clockwise from the initial course to Table 1's final course, starting at 300 s."""
    scenario: Scenario = request.getfixturevalue(name)
    step = 0.01
    t, _, _, velocity = fine_truth(scenario, step)
    course = np.degrees(np.arctan2(velocity[:, 0], velocity[:, 1]))  # from north, clockwise
    rate = wrap_180(np.diff(course)) / step
    turn_end = 300.0 + sweep / 3.0
    inside = (t[:-1] > 300.0 + step) & (t[1:] < turn_end - step)
    before = t[1:] < 300.0
    after = t[:-1] > turn_end + step
    np.testing.assert_allclose(rate[inside], 3.0, rtol=1e-9)
    assert np.all(np.abs(rate[before]) < 1e-9) and np.all(np.abs(rate[after]) < 1e-9)
    np.testing.assert_allclose(wrap_180(course[t > turn_end] - final), 0.0, atol=1e-9)
    np.testing.assert_allclose(wrap_180(course[t < 300.0] - scenario.target.course_deg), 0.0, atol=1e-9)


@pytest.mark.parametrize("name", ["s1", "s2"])
def test_position_integrates_velocity_exactly(name: str, request: pytest.FixtureRequest) -> None:
    """Central differences of the sampled positions equal the velocities to O(dt^2 |a'|):
    the arc is integrated in closed form, not by Euler steps (which would be O(dt |a|) off)."""
    scenario: Scenario = request.getfixturevalue(name)
    step = 0.01
    t, _, position, velocity = fine_truth(scenario, step)
    numeric = (position[2:] - position[:-2]) / (2 * step)
    # In the turn the third derivative of position (the jerk) has magnitude v omega^2, so the
    # central difference is off by at most v omega^2 dt^2 / 6 (1.8e-5 m/s for s2); round-off
    # adds eps |x| / dt < 1e-8 m/s.
    omega = np.radians(3.0)
    bound = 1.001 * scenario.target.speed_mps * omega**2 * step**2 / 6 + 1e-8
    kink = np.zeros(t.size - 2, dtype=bool)  # the samples that straddle the turn's start and end
    for edge in (300.0, 300.0 + (125.0 if name == "s2" else 100.0) / 3.0):
        kink |= np.abs(t[1:-1] - edge) <= step
    assert np.max(np.abs(numeric - velocity[1:-1])[~kink]) < bound
    # Sampling does not change the path: the 1 s grid of simulate() lands on the fine one.
    sim = simulate(scenario)
    k_fine = np.searchsorted(t, sim.t[::40] - step / 2)
    np.testing.assert_allclose(sim.target_position[::40], position[k_fine], atol=1e-6)


@pytest.mark.parametrize(("name", "distance_km", "time_s"), [("s1", 1.323, 5.30), ("s2", 0.374, 7.50)])
def test_closest_approach_of_table_1_tracks(
    name: str, distance_km: float, time_s: float, request: pytest.FixtureRequest
) -> None:
    """MODEL.md: the target passes about 1.3 km (s1) and 0.37 km (s2) from the observer within
    8 s. The expected values come from the relative velocity: d = |r0 x v| / |v|, t = -r0.v / |v|^2."""
    scenario: Scenario = request.getfixturevalue(name)
    speed, course = scenario.target.speed_mps, np.radians(scenario.target.course_deg)
    relative_velocity = np.array([speed * np.sin(course) - scenario.observer.speed_mps, speed * np.cos(course)])
    r0 = np.array([0.0, scenario.target.initial_range_m])
    analytic_d = abs(r0[0] * relative_velocity[1] - r0[1] * relative_velocity[0]) / np.linalg.norm(relative_velocity)
    analytic_t = -(r0 @ relative_velocity) / (relative_velocity @ relative_velocity)
    t, observer, position, _ = fine_truth(scenario, 0.001)
    distance = np.linalg.norm(position - observer, axis=1)
    k = int(np.argmin(distance))
    assert distance[k] == pytest.approx(analytic_d, abs=1e-3)
    assert t[k] == pytest.approx(analytic_t, abs=1e-3)
    assert distance[k] / 1000 == pytest.approx(distance_km, abs=0.001)
    assert t[k] == pytest.approx(time_s, abs=0.01)


def test_initial_geometry(s2: Scenario) -> None:
    sim = simulate(s2)
    np.testing.assert_allclose(sim.relative_position[0], [0.0, 3000.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(sim.observer_position[10], [200.0, 0.0, 0.0], atol=1e-9)
    assert sim.t.size == 801 and sim.t[-1] == 800.0
    assert sim.maneuvers == [(300.0, pytest.approx(300.0 + 125.0 / 3.0))]


def test_measurement_noise_has_the_stated_covariance(s2: Scenario) -> None:
    """Normalised measurement errors over 801 x 3 draws: their sum of squares is chi-square
    with 2403 degrees of freedom; check it inside the two-sided 99.9 % interval."""
    sim = simulate(s2)
    truth = cartesian_to_polar(sim.relative_position)
    error = sim.z - truth
    error[:, 1] = wrap_pi(error[:, 1])
    sigmas = np.array([10.0, np.radians(0.33), np.radians(0.33)])
    statistic = float(np.sum((error / sigmas) ** 2))
    dof = error.size
    assert chi2_quantile(0.0005, dof) < statistic < chi2_quantile(0.9995, dof)
    assert np.all(sim.z[:, 1] > -np.pi) and np.all(sim.z[:, 1] <= np.pi)


def test_seeds_are_reproducible_and_independent_of_run_count(s2: Scenario) -> None:
    a, b = simulate(s2, 0), simulate(s2, 0)
    np.testing.assert_array_equal(a.z, b.z)
    assert not np.array_equal(simulate(s2, 1).z, a.z)
    children = np.random.SeedSequence(s2.seed).spawn(5)
    for i, child in enumerate(children):
        assert run_seed(s2.seed, i).generate_state(4).tolist() == child.generate_state(4).tolist()
    other = scenario_with("s2", seed=3)
    assert not np.array_equal(simulate(other).z, a.z)


def test_process_noise_offsets_follow_the_filter_model() -> None:
    """With truth process noise sigma, velocity increments over one sample are N(0, sigma^2 dt^2)
    per axis (eq. 2, 9): their sum of squares / (sigma dt)^2 is chi-square with 3 (T - 1) dof."""
    sigma = 0.8
    scenario = straight_scenario(process_noise_mps2=sigma, duration_s=2000.0)
    sim = simulate(scenario)
    increments = np.diff(sim.target_velocity, axis=0)
    statistic = float(np.sum(increments**2) / sigma**2)
    dof = increments.size
    assert chi2_quantile(0.0005, dof) < statistic < chi2_quantile(0.9995, dof)
    noiseless = simulate(straight_scenario(process_noise_mps2=0.0, duration_s=2000.0))
    np.testing.assert_array_equal(noiseless.z.shape, sim.z.shape)
    # Switching process noise on leaves the measurement noise stream untouched.
    np.testing.assert_allclose(
        sim.z[0] - cartesian_to_polar(sim.relative_position[0]),
        noiseless.z[0] - cartesian_to_polar(noiseless.relative_position[0]),
        rtol=1e-12,
    )
