"""The fading-memory detector on a manoeuvre-free scenario: its false-alarm rate is the tail
probability of its statistic at its threshold (a binomial bound), and that tail is close to
alpha (the book's chi-square approximation)."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.filters.detector import DetectorSettings, FadingMemoryChi2Detector, fading_threshold
from radar_ekf.filters.fast.ekf import run_fast_ekf
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.scenario.loading import load_scenario
from tests.conftest import SCENARIOS

pytestmark = pytest.mark.slow  # statistical: thousands of decisions per bound

RHO = 0.8
ALPHA = 0.05
# A straight target 20 km out whose truth has the filter's own process noise (0.1 m/s^2): the
# filter is consistent, so its NIS values are independent chi2(3) draws.
MATCHED_STRAIGHT = [
    "target.maneuvers=[]",
    "target.initial_range_m=20000",
    "target.initial_bearing_deg=45",
    "target.course_deg=90",
    "target.process_noise_mps2=0.1",
]


def exact_tail(rho: float, threshold: float, draws: int = 1_000_000) -> tuple[float, float]:
    """P(D >= threshold) for D = sum_j rho^j chi2_j(3) in steady state, by simulation (80 terms:
    rho^80 < 1e-7), with its standard error."""
    rng = np.random.default_rng(20261212)
    total = np.zeros(draws)
    for _ in range(80):
        total = rho * total + rng.chisquare(3, draws)
    p = float(np.mean(total >= threshold))
    return p, float(np.sqrt(p * (1 - p) / draws))


def test_fading_statistic_and_decisions() -> None:
    """D(k) = rho D(k-1) + eps(k); no decision until 1 / (1 - rho) = 5 values are in."""
    settings = DetectorSettings.fading(RHO, 0.01, 10.0)
    assert settings.window == 5 and settings.threshold == pytest.approx(26.0905, abs=1e-4)
    detector = FadingMemoryChi2Detector(settings)
    expected = 0.0
    for k, value in enumerate([3.0, 2.0, 40.0, 1.0, 0.5, 0.0, 0.0, 0.0]):
        expected = RHO * expected + value
        total, flag = detector.push(value)
        if k < 4:
            assert np.isnan(total) and not flag
        else:
            assert total == pytest.approx(expected, rel=1e-15)
            assert flag == (expected >= settings.threshold)
    assert detector.q_scale_after(True) == 10.0 and detector.q_scale_after(False) == 1.0


def test_moment_matched_threshold_is_close_to_alpha() -> None:
    """The book's approximation (1 + rho) D ~ chi2(3 (1 + rho) / (1 - rho)) matches two moments;
    the true tail at its threshold is 5.3 % for alpha = 5 % (simulated; the third cumulant of D
    is larger than the approximation's, so the true tail is heavier). A wrong degrees of
    freedom or a missing 1 / (1 + rho) scale moves it by a factor of several."""
    p, se = exact_tail(RHO, fading_threshold(RHO, ALPHA))
    assert abs(p - ALPHA) < 0.1 * ALPHA
    assert se < 0.01 * ALPHA


def test_fading_false_alarm_rate_on_a_manoeuvre_free_track() -> None:
    """400 runs; decisions every 40 steps from step 100 on (18 per run). 40 steps apart the
    statistic has forgotten all but rho^40 = 1e-4 of its past and a consistent filter's
    innovations are white, so the 7200 decisions are independent Bernoulli draws of the tail
    probability p: the count of flags is binomial, and |rate - p| <= 3.29 sd holds with
    probability 0.999. Q stays fixed (q_factor 1) so a flag does not change later NIS values."""
    scenario = load_scenario(SCENARIOS / "s2.yaml", MATCHED_STRAIGHT)
    batch = simulate_batch(scenario, range(400))
    detector = DetectorSettings.fading(RHO, ALPHA, 1.0, adapt=False)
    setups = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=False, detector=detector)
    track = run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups)
    decisions = track.maneuver[:, 100::40]
    n = decisions.size
    p, _ = exact_tail(RHO, detector.threshold)
    rate = float(decisions.mean())
    bound = 3.29 * np.sqrt(p * (1 - p) / n)
    assert abs(rate - p) <= bound, (rate, p, bound)
    # The same runs on the reference engine make the same decisions (a few runs suffice).
    for i in range(3):
        ref = run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], setups[i])
        assert np.array_equal(ref.maneuver, track.maneuver[i])
        np.testing.assert_allclose(ref.window_sum, track.window_sum[i], rtol=1e-9, equal_nan=True)
