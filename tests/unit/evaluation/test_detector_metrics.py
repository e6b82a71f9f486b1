"""The detector's window and threshold, convergence times and the chi-square bands."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from radar_ekf.evaluation.metrics import convergence_table, convergence_times, mean_chi2_band, nees
from radar_ekf.filters.detector import DetectorSettings, SlidingChi2Detector, window_threshold
from radar_ekf.geometry import FloatArray
from radar_ekf.stats import chi2_quantile


def convergence_time(t: FloatArray, error: FloatArray, tolerance: float, phase: np.ndarray) -> float | None:
    """:func:`convergence_times` of one run; ``None`` = not converged."""
    value = float(convergence_times(t, error[None, :], tolerance, phase)[0])
    return None if np.isnan(value) else value


@pytest.mark.parametrize(("alpha", "expected"), [(0.05, 25.00), (0.01, 30.58), (0.001, 37.70)])
def test_threshold_values_of_model_md(alpha: float, expected: float) -> None:
    assert window_threshold(5, alpha) == pytest.approx(expected, abs=0.005)


@pytest.mark.parametrize(("p", "dof"), [(0.99, 15), (0.025, 300), (0.975, 600), (1e-6, 3), (0.5, 1)])
def test_chi2_quantile_equals_scipy_stats(p: float, dof: int) -> None:
    assert chi2_quantile(p, dof) == pytest.approx(chi2.ppf(p, dof), rel=1e-12)


def test_window_sum_and_decisions() -> None:
    settings = DetectorSettings(window=3, alpha=0.01, threshold=10.0, q_factor=10.0, adapt=True)
    det = SlidingChi2Detector(settings)
    values = [1.0, 2.0, 3.0, 8.0, 0.5, 0.5, 0.5]
    out = [det.push(v) for v in values]
    sums = [s for s, _ in out]
    assert np.isnan(sums[0]) and np.isnan(sums[1])
    assert sums[2:] == [6.0, 13.0, 11.5, 9.0, 1.5]
    assert [flag for _, flag in out] == [False, False, False, True, True, False, False]
    assert det.q_scale_after(True) == 10.0 and det.q_scale_after(False) == 1.0
    fixed = SlidingChi2Detector(DetectorSettings(3, 0.01, 10.0, 10.0, adapt=False))
    assert fixed.q_scale_after(True) == 1.0


def test_convergence_time_definition() -> None:
    t = np.arange(10.0)
    phase = np.ones(10, dtype=bool)
    assert convergence_time(t, np.zeros(10), 1.0, phase) == 0.0  # never out: the phase's start
    err = np.array([5, 5, 0.5, 2, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1])
    assert convergence_time(t, err, 1.0, phase) == 4.0  # after the last excursion
    err_end = err.copy()
    err_end[-1] = 3.0
    assert convergence_time(t, err_end, 1.0, phase) is None  # out at the end: not converged
    assert convergence_time(t, -err, 1.0, phase) == 4.0  # the absolute error counts
    assert convergence_time(t, np.full(10, 1.0), 1.0, phase) == 0.0  # the tolerance is inclusive
    part = t >= 6
    assert convergence_time(t, err, 1.0, part) == 6.0
    assert convergence_time(t, err, 1.0, np.zeros(10, dtype=bool)) is None


def test_solution_is_the_latest_parameter() -> None:
    t = np.arange(10.0)
    errors = {
        "course": np.r_[np.full(3, 9.0), np.zeros(7)],
        "speed": np.r_[np.full(6, 9.0), np.zeros(4)],
        "elevation": np.zeros(10),
    }
    tolerances = {"course": 3.0, "speed": 1.0, "elevation": 1.0}
    rows = convergence_table("f", t, errors, tolerances, {"before_maneuver": np.ones(10, dtype=bool)})
    found = {r.parameter: r.converged_at_s for r in rows}
    assert found == {"course": 3.0, "speed": 6.0, "elevation": 0.0, "solution": 6.0}
    errors["speed"][-1] = 9.0
    rows = convergence_table("f", t, errors, tolerances, {"before_maneuver": np.ones(10, dtype=bool)})
    assert {r.parameter: r.converged_at_s for r in rows}["solution"] is None


def test_bands_of_model_md() -> None:
    """MODEL.md: NEES with N = 100: [5.34, 6.70]; NIS with N = 100: [2.54, 3.50]."""
    low, high = mean_chi2_band(6, 100)
    assert (round(low, 2), round(high, 2)) == (5.34, 6.70)
    low, high = mean_chi2_band(3, 100)
    assert (round(low, 2), round(high, 2)) == (2.54, 3.50)


def test_nees_of_known_errors() -> None:
    cov = np.tile(np.diag([4.0, 1.0, 1.0, 9.0, 9.0, 1.0]), (2, 1, 1))
    err = np.array([[2.0, 0, 0, 3.0, 0, 0], [np.nan] * 6])
    out = nees(err, cov)
    assert out[0] == pytest.approx(2.0) and np.isnan(out[1])
