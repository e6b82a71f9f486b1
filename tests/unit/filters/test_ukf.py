"""The unscented reference engine (filters/reference/ukf.py) against the EKF engine.

The motion model is linear, so the two filters' predictions are the same (the unscented
transform of a linear map is exact); they differ only in how the update treats h. Where h is
nearly linear over the prior's spread they must agree to a small fraction of the filter's own
standard deviation, and they must handle missed detections, the bearing crossing +-180 deg
and failures alike.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pytest

from radar_ekf.experiments.simulation import Simulation, simulate
from radar_ekf.experiments.single import filter_setup
from radar_ekf.filters.base import FAILED_NOT_PD, FAILED_SINGULAR_S, FilterSetup, FilterTrack
from radar_ekf.filters.models import control_matrix, measurement_function, process_noise, transition_matrix
from radar_ekf.filters.reference import ukf as filterpy_ukf
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.filters.reference.ukf import SigmaPointParameters, measurement_mean, run_filterpy_ukf
from radar_ekf.geometry import FloatArray, wrap_pi
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.stats import chi2_quantile
from tests.conftest import SCENARIOS
from tests.unit.filters.engine_agreement import assert_engines_agree

S2 = SCENARIOS / "s2.yaml"

# A straight target 60 km out, measured with 1 m and 0.01 deg noise.
LONG_RANGE = [
    "target.maneuvers=[]",
    "target.initial_range_m=60000",
    "radar.sigma_range_m=1",
    "radar.sigma_bearing_deg=0.01",
    "radar.sigma_elevation_deg=0.01",
    "duration_s=200",
]
# A straight target 5 km due south of the observer, at first 100 m east of the meridian, on
# course 90 at 18 m/s while the observer makes 20 m/s east: it drifts west across due south
# at 2 m/s relative, crossing at t = 50 s, so for ~15 samples its bearing is within the
# filter's cross-range uncertainty (and the 29 m of bearing noise) of +-180 deg. The sigma
# points' bearings then straddle the wrap, and the noisy measured bearings flip sign.
CROSSING = [
    "target.maneuvers=[]",
    "target.initial_range_m=5001",
    "target.initial_bearing_deg=178.854",  # 5001 sin(178.854 deg) = 100 m east
    "target.course_deg=90",
    "target.speed_mps=18",
    "duration_s=100",
]
SETTLED = 20  # samples after the initialisation left out of the tight comparisons


class Case(NamedTuple):
    sim: Simulation
    setup: FilterSetup
    ekf: FilterTrack
    ukf: FilterTrack


def run_case(overrides: list[str], seed: int = 0) -> Case:
    scenario = load_scenario(S2, overrides=overrides)
    sim = simulate(scenario, seed)
    setup = filter_setup(scenario, sim, adapt=True)
    ekf = run_filterpy_ekf(sim.t, sim.z, sim.observer_used, setup)
    ukf = run_filterpy_ukf(sim.t, sim.z, sim.observer_used, setup)
    return Case(sim, setup, ekf, ukf)


def sigma_units(case: Case) -> FloatArray:
    """``|x_UKF - x_EKF| / sqrt(diag P_EKF)`` per sample and state component."""
    sigma = np.sqrt(np.einsum("tii->ti", case.ekf.P))
    difference: FloatArray = np.abs(case.ukf.x - case.ekf.x) / sigma
    return difference


def nis_difference(case: Case) -> FloatArray:
    """``|NIS_UKF - NIS_EKF| / max(NIS_EKF, 1)``: relative, except that a NIS near 0 (an
    innovation near 0) is not allowed to turn a tiny absolute difference into a large one."""
    difference: FloatArray = np.abs(case.ukf.nis - case.ekf.nis) / np.maximum(case.ekf.nis, 1.0)
    return difference


@pytest.fixture(scope="module")
def long_range() -> Case:
    return run_case(LONG_RANGE)


@pytest.fixture(scope="module")
def crossing() -> Case:
    return run_case(CROSSING)


def test_sigma_point_defaults_weights() -> None:
    points = SigmaPointParameters()
    merwe = points.merwe()  # filterpy's MerweScaledSigmaPoints(6, alpha, beta, kappa)
    assert points.lambda_ == pytest.approx(-4.5)
    assert points.central_weight == pytest.approx(-3.0)
    assert merwe.Wm[0] == pytest.approx(points.central_weight)
    assert merwe.Wc[0] == pytest.approx(-0.25)
    np.testing.assert_allclose(merwe.Wm[1:], 1.0 / 3.0)
    assert merwe.Wm.sum() == pytest.approx(1.0)


def test_long_range_low_noise_ukf_matches_ekf(long_range: Case) -> None:
    """At 60 km with 0.01 deg and 1 m noise, h is nearly linear over the sigma points.

    The predictions are identical, so the filters differ only by the second-order terms of h
    over the prior spread, in units of the measurement sigma: for the bearing about
    ``sigma_c^2 / (R^2 sigma_B) <= sigma_B = 1.7e-4`` (cross-range sigma ``sigma_c <= R
    sigma_B``); for the range, whose surface curves across the line of sight, about
    ``sigma_c^2 / (2 R sigma_R) <= R sigma_B^2 / (2 sigma_R) = 9e-4``. So the estimates should
    differ by ~1e-3 sigma. Measured (seeds 0-2): max 4.9e-4 sigma after the first 20 samples,
    8.4e-3 sigma over the first 20 (where P0 from two-point differencing is wide); NIS
    relative differences 1.1e-4 after 20 samples. The tolerances below leave a factor of
    about 10 (5e-3 sigma, 2e-3 NIS) and, over the first samples, the 0.05 sigma of the brief.
    """
    case = long_range
    start = case.setup.start_index
    assert case.ekf.failed_at == -1
    assert case.ukf.failed_at == -1
    np.testing.assert_array_equal(case.ukf.estimated, case.ekf.estimated)
    difference = sigma_units(case)
    assert np.nanmax(difference[start + 1 :]) < 0.05
    assert np.nanmax(difference[start + 1 + SETTLED :]) < 5e-3
    # The covariances agree too: the unscented S differs from H P H^T + R only to second order.
    ratio = np.sqrt(np.einsum("tii->ti", case.ukf.P) / np.einsum("tii->ti", case.ekf.P))
    assert np.nanmax(np.abs(ratio[start + 1 + SETTLED :] - 1.0)) < 1e-4  # measured 1.4e-7
    np.testing.assert_array_equal(np.isnan(case.ukf.nis), np.isnan(case.ekf.nis))
    assert np.nanmax(nis_difference(case)[start + 1 + SETTLED :]) < 2e-3
    assert np.nanmax(nis_difference(case)[start + 1 :]) < 0.05  # measured <= 5.8e-3
    np.testing.assert_array_equal(case.ukf.maneuver, case.ekf.maneuver)


def merwe_weights() -> FloatArray:
    points = SigmaPointParameters()
    weights: FloatArray = points.merwe().Wm
    return weights


def test_circular_mean_straddling_180_deg() -> None:
    """Measurement sigma points of a prior at bearing 179.95 deg whose spread (up to 0.2 deg
    along the Cholesky directions, none along the velocity ones) reaches across +-180 deg:
    their circular mean is 179.95 deg (the points are symmetric about it), where a plain
    weighted mean of the wrapped bearings is about -60 deg. (With the central weight -3 and
    12 outer weights of 1/3, k outer points near +180 deg and the rest near -180 deg put the
    plain mean at about ``pi (2 k - 21) / 3``: here k = 10, -60 deg.)"""
    weights = merwe_weights()
    spread_deg = np.array([0.1, 0.02, 0.2, 0.01, 0.0, 0.0])
    bearings = wrap_pi(np.radians(179.95 + np.concatenate(([0.0], spread_deg, -spread_deg))))
    assert np.count_nonzero(bearings < 0.0) == 2  # two points wrapped to about -179.9 deg
    sigmas = np.column_stack((np.linspace(59_000.0, 61_000.0, 13), bearings, np.radians(np.linspace(-0.1, 0.1, 13))))
    mean = measurement_mean(sigmas, weights)
    assert mean[1] == pytest.approx(np.radians(179.95), abs=1e-12)
    plain = float(weights @ sigmas[:, 1])
    assert plain == pytest.approx(-np.pi / 3.0, abs=np.radians(1.0))
    # Range and elevation are plain weighted means.
    assert mean[0] == pytest.approx(float(weights @ sigmas[:, 0]), rel=1e-15)
    assert mean[2] == pytest.approx(float(weights @ sigmas[:, 2]), abs=1e-15)


def test_circular_mean_matches_the_unwrapped_mean() -> None:
    """Off-symmetric points across the wrap: the circular mean is the weighted mean of the
    bearings unwrapped to (0, 2 pi) (180.15 deg here) plus the third-order term. With ``d_i``
    the deviations from that mean, ``atan2(sum w sin, sum w cos) = mean + atan(sum w sin d /
    sum w cos d)`` and ``sum w sin d = -sum w d^3 / 6`` to fifth order (2.8e-8 rad)."""
    weights = merwe_weights()
    bearings = np.radians(np.array([179.95] + [179.9, -179.9, 179.8, -179.7, 179.85, -179.95] * 2))
    sigmas = np.column_stack((np.full(13, 60_000.0), bearings, np.zeros(13)))
    mean = measurement_mean(sigmas, weights)
    unwrapped = np.mod(bearings, 2.0 * np.pi)
    reference = float(weights @ unwrapped)
    third_order = -float(weights @ (unwrapped - reference) ** 3) / 6.0
    assert float(wrap_pi(mean[1] - reference)) == pytest.approx(third_order, rel=1e-3)


def test_circular_mean_equals_arithmetic_mean_away_from_the_wrap() -> None:
    weights = merwe_weights()
    rng = np.random.default_rng(3)
    relative = np.array([3000.0, 1000.0, 200.0]) + rng.normal(0.0, 5.0, (13, 3))
    sigmas = np.array([measurement_function(np.concatenate((np.zeros(3), r))) for r in relative])
    mean, plain = measurement_mean(sigmas, weights), weights @ sigmas
    np.testing.assert_array_equal(mean[[0, 2]], plain[[0, 2]])
    # Bearings spread over a few mrad: the means differ by the third-order term (1.7e-6 rad;
    # the rest, 2e-4 of it, is the ``1 / sum w cos d`` factor, of second order in d).
    d = sigmas[:, 1] - plain[1]
    assert mean[1] - plain[1] == pytest.approx(-float(weights @ d**3) / 6.0, rel=1e-3)


def test_bearing_crossing_south_is_tracked_like_the_ekf(crossing: Case) -> None:
    """No failure and no NIS jump across +-180 deg, and the UKF still agrees with the EKF.

    A consistent filter's NIS (chi-square, 3 dof) exceeds ``chi2.ppf(1 - 1e-6, 3) = 30.7`` at
    a given sample with probability 1e-6, so over these 98 updates with probability < 1e-4.
    A bearing residual left unwrapped is ~2 pi, a NIS of ``(2 pi / 0.33 deg)^2 ~ 1e6``.
    Agreement: the nonlinearity figures of the long-range test are here sigma_B = 5.8e-3 and
    ``R sigma_B^2 / (2 sigma_R) = 8e-3``; measured (seeds 0-2) max 0.031 sigma and NIS 0.0097
    after 20 samples. An arithmetic mean of the measurement sigma points in place of the
    circular one gives 0.55-29 sigma and 0.27-0.92 (see the next test).
    """
    case = crossing
    start = case.setup.start_index
    true_bearing = np.degrees(np.arctan2(case.sim.relative_position[:, 0], case.sim.relative_position[:, 1]))
    assert true_bearing[0] > 178.0
    assert true_bearing[-1] < -178.0
    assert np.count_nonzero(np.diff(np.sign(case.sim.z[:, 1])) != 0) > 5  # measured bearings flip sign
    assert case.ukf.failed_at == -1
    assert case.ekf.failed_at == -1
    assert case.ukf.estimated[start + 1 :].all()
    bound = chi2_quantile(1.0 - 1e-6, 3)
    assert np.nanmax(case.ukf.nis) < bound  # measured 12.7
    assert np.nanmax(case.ekf.nis) < bound
    assert np.nanmax(sigma_units(case)[start + 1 + SETTLED :]) < 0.1
    assert np.nanmax(nis_difference(case)[start + 1 + SETTLED :]) < 0.05


def test_crossing_comparison_detects_an_arithmetic_mean(monkeypatch: pytest.MonkeyPatch) -> None:
    """The crossing test can fail: with a plain weighted mean of the measurement sigma points,
    the mean of points straddling +-180 deg lands far from 180 deg, and the UKF leaves the EKF."""
    plain: Callable[[FloatArray, FloatArray], FloatArray] = lambda sigmas, weights: weights @ sigmas  # noqa: E731
    monkeypatch.setattr(filterpy_ukf, "measurement_mean", plain)
    case = run_case(CROSSING)
    start = case.setup.start_index
    assert np.nanmax(sigma_units(case)[start + 1 + SETTLED :]) > 0.1 or (
        np.nanmax(nis_difference(case)[start + 1 + SETTLED :]) > 0.05
    )


def test_missed_detections_predict_only_like_the_ekf() -> None:
    """NaN rows of z (one gap in straight flight, one during the turn while the detector is
    declaring a manoeuvre): predict only, NIS and window sum NaN, decision and Q scale carried
    over, exactly as the EKF engine does."""
    scenario = load_scenario(S2, overrides=["duration_s=400"])
    sim = simulate(scenario, 0)
    gaps = [np.arange(40, 45), np.arange(320, 325)]
    z = sim.z.copy()
    for gap in gaps:
        z[gap] = np.nan
    setup = filter_setup(scenario, sim, adapt=True)
    ekf = run_filterpy_ekf(sim.t, z, sim.observer_used, setup)
    ukf = run_filterpy_ukf(sim.t, z, sim.observer_used, setup)
    assert ukf.failed_at == -1
    assert ekf.failed_at == -1
    np.testing.assert_array_equal(ukf.estimated, ekf.estimated)
    np.testing.assert_array_equal(np.isnan(ukf.nis), np.isnan(ekf.nis))
    np.testing.assert_array_equal(np.isnan(ukf.window_sum), np.isnan(ekf.window_sum))
    np.testing.assert_array_equal(ukf.q_scale, ekf.q_scale)
    np.testing.assert_array_equal(ukf.maneuver, ekf.maneuver)
    q_factor = setup.detector.q_factor
    phi, B = transition_matrix(1.0), control_matrix()
    for gap, manoeuvring in zip(gaps, (False, True), strict=True):
        before = gap[0] - 1
        assert ukf.maneuver[before] == manoeuvring  # the case this gap is meant to cover
        assert np.isnan(ukf.nis[gap]).all()
        assert np.isnan(ukf.window_sum[gap]).all()
        assert (ukf.maneuver[gap] == manoeuvring).all()
        assert (ukf.q_scale[np.append(gap, gap[-1] + 1)] == (q_factor if manoeuvring else 1.0)).all()
        for k in gap:
            u = sim.observer_used[k] - sim.observer_used[k - 1]
            np.testing.assert_allclose(ukf.x[k], phi @ ukf.x[k - 1] + B @ u, rtol=1e-12, atol=1e-9)
            expected_P = phi @ ukf.P[k - 1] @ phi.T + ukf.q_scale[k] * process_noise(1.0, setup.sigma_w)
            np.testing.assert_allclose(ukf.P[k], expected_P, rtol=1e-9, atol=1e-9)
    sigma = np.sqrt(np.einsum("tii->ti", ekf.P))
    gap_rows = np.concatenate(gaps)
    # Predictions from agreeing posteriors agree: measured (seeds 0-2) max 6e-3 sigma in the
    # gaps, 0.05 sigma over the whole run (s2's 0.33 deg noise at a few km, and the close pass).
    assert np.max(np.abs(ukf.x[gap_rows] - ekf.x[gap_rows]) / sigma[gap_rows]) < 0.03


def test_failures_are_recorded_not_raised() -> None:
    """A non-PD P0 is caught where filterpy factors it for the sigma points (FAILED_NOT_PD,
    not a scipy LinAlgError); a non-finite R gives FAILED_SINGULAR_S at the same sample as
    the EKF's."""
    scenario = load_scenario(S2, overrides=[*CROSSING, "duration_s=20"])
    case_sim = simulate(scenario, 0)
    setup = filter_setup(scenario, case_sim, adapt=True)
    first = setup.start_index + 1
    track = run_filterpy_ukf(case_sim.t, case_sim.z, case_sim.observer_used, dataclasses.replace(setup, P0=-setup.P0))
    assert (track.failed_at, track.failed_reason) == (first, FAILED_NOT_PD)
    assert not track.estimated[first:].any()
    bad_R = dataclasses.replace(setup, R=np.full((3, 3), np.nan))
    ukf = run_filterpy_ukf(case_sim.t, case_sim.z, case_sim.observer_used, bad_R)
    ekf = run_filterpy_ekf(case_sim.t, case_sim.z, case_sim.observer_used, bad_R)
    assert (ukf.failed_at, ukf.failed_reason) == (ekf.failed_at, ekf.failed_reason) == (first, FAILED_SINGULAR_S)
    assert ukf.q_scale[first] == ekf.q_scale[first] == 1.0


UKF_GAPS = {"radar.p_detect": 0.85, "radar.time_jitter_s": 0.3, "observer.gps_sigma_m": 15.0,
            "filter.observer_sigma_m": 15.0}  # fmt: skip


@pytest.mark.parametrize(
    ("changes", "points"),
    [
        ({}, (0.5, 2.0, 0.0)),
        # each case is 20 runs of filterpy's UKF (~7 s): the fast tier keeps the first
        pytest.param(UKF_GAPS, (0.5, 2.0, 0.0), marks=pytest.mark.slow),
        pytest.param({}, (1.0, 2.0, -3.0), marks=pytest.mark.slow),
    ],
    ids=["s2", "s2-gaps-jitter-gps", "s2-julier-kappa"],
)
def test_fast_ukf_equals_filterpy(changes: dict, points: tuple[float, float, float]) -> None:
    """20 seeds of s2 with the paper's adaptive Q: the numba UKF against filterpy's, positions
    within 1e-6 m and velocities within 1e-8 m/s at every step (only the order of
    floating-point operations differs), flags, Q scales and failures identical; also with
    missed detections, jittered samples and a GPS-noisy observer, and with other sigma points."""
    from radar_ekf.experiments.filter_choice import resolve_filter
    from radar_ekf.experiments.filter_runs import run_filter
    from radar_ekf.experiments.simulation import simulate_batch
    from radar_ekf.scenario.filter_entries import UkfFilter
    from tests.conftest import scenario_with

    scenario = scenario_with("s2", **changes)
    alpha, beta, kappa = points
    entry = UkfFilter(name="ukf", kind="ukf", q_policy="chi2_window",
                      sigma_points={"alpha": alpha, "beta": beta, "kappa": kappa})  # fmt: skip
    resolved = resolve_filter(scenario, entry)
    batch = simulate_batch(scenario, range(20))
    _, ref, _ = run_filter(scenario, batch, resolved, "filterpy")
    _, fast, _ = run_filter(scenario, batch, resolved, "fast")
    np.testing.assert_array_equal(fast.failed_at, ref.failed_at)
    assert_engines_agree(fast, ref)
    assert ref.maneuver.any() and (ref.q_scale > 1).any(), "the turn raises flags that raise Q"


def test_fast_ukf_records_the_same_failures() -> None:
    """The reference engine's failures (test_failures_are_recorded_not_raised), on the fast one."""
    from radar_ekf.filters.fast.ukf import run_fast_ukf

    scenario = load_scenario(S2, overrides=[*CROSSING, "duration_s=20"])
    case_sim = simulate(scenario, 0)
    setup = filter_setup(scenario, case_sim, adapt=True)
    first = setup.start_index + 1
    truth = case_sim.filter_truth[None]
    for bad in (dataclasses.replace(setup, P0=-setup.P0), dataclasses.replace(setup, R=np.full((3, 3), np.nan))):
        ref = run_filterpy_ukf(case_sim.t, case_sim.z, case_sim.observer_used, bad)
        fast = run_fast_ukf(case_sim.t, case_sim.z[None], case_sim.observer_used, truth, [bad])
        assert (int(fast.failed_at[0]), int(fast.reasons[0])) == (ref.failed_at, ref.failed_reason)
        assert ref.failed_at == first and not np.isfinite(fast.x[0, first:]).any()
