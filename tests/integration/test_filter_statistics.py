"""The filter on simulated data: consistency where the model is right, bearing wrap, and the
adaptive-Q bookkeeping. Fixed seeds; every bound is a chi-square or binomial one."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.evaluation.metrics import mean_chi2_band
from radar_ekf.experiments.single import ADAPTIVE, FIXED, run_single
from radar_ekf.scenario.loading import scenario_from_data
from radar_ekf.scenario.schema import Scenario
from radar_ekf.stats import chi2_quantile

pytestmark = pytest.mark.slow  # statistical: NEES and NIS over many runs

RUNS = 50


def without_adaptation(scenario: Scenario) -> Scenario:
    return scenario.model_copy(update={"detector": scenario.detector.model_copy(update={"enabled": False})})


@pytest.fixture(scope="module")
def consistent_runs() -> list:
    """50 runs of a manoeuvre-free track whose truth has the filter's own process noise
    (sigma_w = 0.5 m/s^2 in both): the one setting where the EKF should be consistent."""
    from tests.conftest import straight_scenario

    scenario = without_adaptation(straight_scenario(process_noise_mps2=0.5, sigma_w_mps2=0.5, duration_s=300.0))
    return [run_single(scenario, i).filters[FIXED] for i in range(RUNS)]


def test_average_nees_over_runs_inside_99_percent_band(consistent_runs: list) -> None:
    """ANEES at a step over N = 50 runs: N * ANEES ~ chi2(6 N) for a consistent filter, so it lies
    in [chi2.ppf(0.005, 300)/50, chi2.ppf(0.995, 300)/50] = [5.15, 6.93] with 99 % probability.
    Checked at the middle and the last step (a few steps apart, nearly independent)."""
    nees = np.array([run.nees for run in consistent_runs])
    low, high = mean_chi2_band(6, RUNS, 0.99)
    for k in (150, nees.shape[1] - 1):
        assert low <= nees[:, k].mean() <= high, f"ANEES at step {k}"


def test_time_averaged_nis_inside_99_percent_band(consistent_runs: list) -> None:
    """One run's NIS values are independent over time for a consistent filter (Bar-Shalom
    5.4.2), so their mean over N steps lies in [chi2.ppf(0.005, 3N)/N, chi2.ppf(0.995, 3N)/N]."""
    nis = consistent_runs[0].track.nis
    values = nis[np.isfinite(nis)]
    low, high = mean_chi2_band(3, values.size, 0.99)
    assert low <= values.mean() <= high
    pooled = np.concatenate([run.track.nis[np.isfinite(run.track.nis)] for run in consistent_runs])
    low, high = mean_chi2_band(3, pooled.size, 0.99)
    assert low <= pooled.mean() <= high, "NIS pooled over all runs and steps"


def test_false_alarm_rate_close_to_alpha(consistent_runs: list) -> None:
    """Flags on a non-manoeuvring target happen at rate alpha = 0.01. Flags at neighbouring
    steps are correlated (successive windows share L - 1 NIS values), so the standard error
    comes from the spread of the 50 independent runs' own rates: |rate - alpha| <= 4 SE."""
    per_run = []
    for run in consistent_runs:
        decided = np.isfinite(run.track.window_sum)
        per_run.append(run.track.maneuver[decided].mean())
    rates = np.array(per_run)
    standard_error = rates.std(ddof=1) / np.sqrt(rates.size)
    assert abs(rates.mean() - 0.01) <= 4 * standard_error


def crossing_south_scenario() -> Scenario:
    """A stationary radar; the target 10 km out at bearing 175 deg flies slowly west and crosses
    due south (bearing +-180 deg) at t = 43.6 s. Its bearing moves 0.11 deg/s against a noise of
    0.33 deg, so for tens of steps the measured and predicted bearings fall on either side of
    +-180 deg. alpha = 1e-6 makes any flag a real anomaly."""
    return scenario_from_data(
        {
            "name": "crossing-south",
            "duration_s": 120,
            "seed": 11,
            "target": {"initial_range_m": 10_000, "initial_bearing_deg": 175, "course_deg": 270, "speed_mps": 20},
            "observer": {"speed_mps": 0},
            "radar": {"dt_s": 1, "sigma_range_m": 10, "sigma_bearing_deg": 0.33, "sigma_elevation_deg": 0.33},
            "filter": {"sigma_w_mps2": 0.5},
            "detector": {"alpha": 1e-6},
        },
        "crossing-south (test)",
    )


def test_bearing_crossing_due_south_gives_no_spurious_detection() -> None:
    result = run_single(crossing_south_scenario())
    z_bearing = result.sim.z[:, 1]
    assert np.any(z_bearing > 3.0) and np.any(z_bearing < -3.0), "the track must cross +-180 deg"
    track = result.filters[ADAPTIVE].track
    assert not track.maneuver.any()
    # Per step P(NIS > chi2.ppf(1 - 1e-7, 3)) = 1e-7: over 118 steps a false failure has odds 1.2e-5.
    assert np.nanmax(track.nis) < chi2_quantile(1 - 1e-7, 3)


def test_the_wrap_test_can_fail(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the wrap the same track raises a detection at the crossing: the test above
    is sensitive to exactly the defect it guards against."""
    import radar_ekf.filters.reference.update as engine

    monkeypatch.setattr(engine, "measurement_residual", lambda z, zhat: np.asarray(z) - np.asarray(zhat))
    result = run_single(crossing_south_scenario())
    track = result.filters[ADAPTIVE].track
    assert track.maneuver.any()
    crossing = result.sim.t[np.flatnonzero(np.diff(np.sign(result.sim.z[:, 1])))]
    assert np.nanmax(track.nis) > 1e4 and crossing.size


def test_q_scale_follows_the_previous_decision(s2: Scenario) -> None:
    """q_scale[k] multiplies Q in the prediction to sample k: the factor after a flag at k - 1."""
    result = run_single(s2)
    adaptive, fixed = result.filters[ADAPTIVE].track, result.filters[FIXED].track
    k = np.flatnonzero(adaptive.estimated)
    assert k[0] == 2  # two-point initialisation: x0 at t = 1 s, the first update at t = 2 s
    expected = np.where(adaptive.maneuver[k[:-1]], s2.detector.q_factor, 1.0)
    np.testing.assert_array_equal(adaptive.q_scale[k[1:]], expected)
    assert adaptive.q_scale[k[0]] == 1.0
    assert np.all(fixed.q_scale[k] == 1.0)
    assert adaptive.maneuver.any(), "the turn is detected"
    # Both filters see the same measurements, so they agree until the first flag.
    first_flag = int(np.flatnonzero(adaptive.maneuver)[0])
    np.testing.assert_array_equal(adaptive.x[k[0] : first_flag + 1], fixed.x[k[0] : first_flag + 1])
    assert not np.array_equal(adaptive.x[first_flag + 1], fixed.x[first_flag + 1])


def test_a_matched_ekf_reaches_the_pcrlb() -> None:
    """Where the filter's model is the truth's (white acceleration of 0.1 m/s^2 in both, no
    manoeuvre), the EKF is close to optimal and its RMSE must sit at the PCRLB: at or above it
    but for sampling error, and not far above it. 400 runs; the pooled RMSE over a phase is a
    mean of squared errors over N runs of a 3-vector, whose relative standard error is at most
    sqrt(2 / N) = 7.1 % on the MSE (one dominant component, every step of the phase fully
    correlated: the worst case), 3.5 % on the RMSE: 3 sigma is 10.6 %. Both bounds (cv and
    truth) are the same recursion here."""
    from radar_ekf.experiments.bound_sums import first_run_bounds
    from radar_ekf.experiments.monte_carlo import run_monte_carlo
    from tests.conftest import straight_scenario

    runs = 400
    scenario = without_adaptation(straight_scenario(process_noise_mps2=0.1, sigma_w_mps2=0.1, duration_s=600.0))
    mc = run_monte_carlo(scenario, runs, engine="fast", filters_wanted=[FIXED])
    summary = mc.filters[FIXED]
    bounds = first_run_bounds(scenario)
    assert [b.name for b in bounds] == ["cv", "truth"]
    np.testing.assert_allclose(bounds[0].position_rmse_m, bounds[1].position_rmse_m, rtol=1e-12)
    tolerance = 3 * np.sqrt(2 / runs) / 2
    for low, high in ((30, 100), (100, 300), (300, 601)):
        steps = (mc.t >= low) & (mc.t < high)
        for kind, bound in (("position", bounds[1].on(mc.t)[0]), ("velocity", bounds[1].on(mc.t)[1])):
            # the bound pooled as pooled_rmse pools errors: each step weighted by the runs estimated there
            weights = summary.sums.runs[steps].astype(float)
            pooled_bound = np.sqrt((weights * bound[steps] ** 2).sum() / weights.sum())
            ratio = summary.sums.pooled_rmse(kind, steps) / pooled_bound
            assert 1 - tolerance <= ratio <= 1 + tolerance, (kind, low, high, ratio)
