"""Track logic (tracking/logic.py): the M-of-N history and the score's sequential test decide
as their definitions say, the score increment is the log of the detection's Gaussian
likelihood over the false-alarm density, and numba compiles both steps to the same decisions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy.stats import multivariate_normal

from radar_ekf.tracking.logic import (
    CONFIRMED,
    DELETED,
    TENTATIVE,
    HistoryLogic,
    ScoreLogic,
    history_step,
    score_increment,
    score_step,
    start_history,
    start_score,
    start_two_point,
    two_point_score,
)


def run_history(hits: str, logic: HistoryLogic) -> list[int]:
    """The status after each scan of ``hits`` ('1' a hit, '0' a miss), the first scan the
    detection that started the track."""
    state = start_history(logic.confirm_hits)
    statuses = [state[0]]
    for mark in hits[1:]:
        if state[0] == DELETED:
            break
        state = history_step(*state, mark == "1", logic.confirm_hits, logic.confirm_scans, logic.delete_misses)
        statuses.append(state[0])
    return statuses


T, C, D = TENTATIVE, CONFIRMED, DELETED


@pytest.mark.parametrize(
    ("hits", "logic", "expected"),
    [
        ("11", HistoryLogic(2, 3, 3), [T, C]),
        ("101", HistoryLogic(2, 3, 3), [T, T, C]),
        ("100", HistoryLogic(2, 3, 3), [T, T, D]),  # 2 misses of the first 3: 2 hits cannot come
        ("1011000", HistoryLogic(2, 3, 3), [T, T, C, C, C, C, D]),  # K = 3 misses in a row
        ("10110100", HistoryLogic(2, 3, 3), [T, T, C, C, C, C, C, C]),  # never 3 misses in a row
        ("1011", HistoryLogic(3, 4, 2), [T, T, T, C]),
        ("1001", HistoryLogic(3, 4, 2), [T, T, D]),  # 2 misses > N - M = 1
        ("10", HistoryLogic(1, 3, 1), [C, D]),  # 1 of N: confirmed on its first detection
    ],
)
def test_history_logic(hits: str, logic: HistoryLogic, expected: list[int]) -> None:
    assert run_history(hits, logic) == expected


def test_a_two_point_start_counts_both_detections() -> None:
    """A track started by two-point initiation is two scans old with two hits: 3 of 4 confirms
    it on its next hit, 3 of 3 deletes it on its first miss, 2 of N confirms it at once."""
    three_of_four = start_two_point(3)
    assert three_of_four == (TENTATIVE, 0b11, 2, 0)
    assert history_step(*three_of_four, True, 3, 4, 3)[0] == CONFIRMED
    assert history_step(*three_of_four, False, 3, 4, 3)[0] == TENTATIVE  # 2 of 3 so far: 4th scan decides
    assert history_step(*start_two_point(3), False, 3, 3, 3)[0] == DELETED
    assert start_two_point(2)[0] == CONFIRMED


def test_bad_history_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="M <= N"):
        HistoryLogic(4, 3, 3)
    with pytest.raises(ValueError, match="K >= 1"):
        HistoryLogic(2, 3, 0)


def test_wald_thresholds_and_the_miss_increment() -> None:
    logic = ScoreLogic(p_detect=0.9, false_confirmation=1e-4, true_deletion=1e-3)
    assert logic.confirm_threshold == pytest.approx(math.log(0.999 / 1e-4), rel=1e-15)
    assert logic.delete_threshold == pytest.approx(math.log(1e-3 / 0.9999), rel=1e-15)
    assert logic.miss_increment == pytest.approx(math.log(0.1), rel=1e-15)
    assert logic.initial_score == pytest.approx(math.log(0.1), rel=1e-15)


@pytest.mark.parametrize("seed", range(10))
def test_a_detections_increment_is_its_log_likelihood_ratio(seed: int) -> None:
    """dL = ln(P_D N(nu; 0, S) / beta_FA), N from scipy: the two agree to floating point."""
    rng = np.random.default_rng(seed)
    scale = np.diag([5.0, 0.05, 0.05])  # m, rad, rad: scipy's check of S wants it well conditioned
    root = rng.normal(size=(3, 3))
    S = scale @ (root @ root.T + np.eye(3)) @ scale
    nu = rng.multivariate_normal(np.zeros(3), S)
    nis = float(nu @ np.linalg.solve(S, nu))
    expected = math.log(0.85) + float(multivariate_normal(np.zeros(3), S).logpdf(nu)) - math.log(2e-6)
    got = score_increment(nis, float(np.linalg.slogdet(S)[1]), 0.85, 2e-6)
    assert got == pytest.approx(expected, rel=1e-10, abs=1e-10)  # floating point: two factorisations of S


def test_score_logic_confirms_deletes_and_drops() -> None:
    logic = ScoreLogic(score_drop=5.0)
    args = (logic.confirm_threshold, logic.delete_threshold, logic.score_drop)
    status, score, best = score_step(TENTATIVE, logic.initial_score, -math.inf, 12.0, *args)
    assert status == CONFIRMED and best == score
    status, score, best = score_step(status, score, best, -4.0, *args)
    assert status == CONFIRMED  # 4 below its best: within the drop
    status, score, best = score_step(status, score, best, -1.5, *args)
    assert status == DELETED  # 5.5 below its best
    status, _, _ = score_step(TENTATIVE, logic.initial_score, -math.inf, -7.0, *args)
    assert status == DELETED


def test_bad_score_settings_are_refused() -> None:
    for kwargs in ({"p_detect": 1.0}, {"false_alarm_density": 0.0}, {"false_confirmation": 0.5}):
        with pytest.raises(ValueError, match="expected"):
            ScoreLogic(**kwargs)  # type: ignore[arg-type]


def test_numba_compiles_the_same_decisions() -> None:
    """The fast engine compiles these very functions: on random hit sequences both give the
    same states, scan by scan."""
    compiled_history, compiled_score = njit(history_step), njit(score_step)
    assert njit(score_increment)(4.2, -3.1, 0.9, 1e-6) == score_increment(4.2, -3.1, 0.9, 1e-6)
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = int(rng.integers(1, 5))
        n, k = int(rng.integers(m, 7)), int(rng.integers(1, 4))
        state = start_history(m)
        for hit in rng.random(20) < 0.6:
            expected = history_step(*state, bool(hit), m, n, k)
            assert compiled_history(*state, bool(hit), m, n, k) == expected
            state = expected
        score = (TENTATIVE, -2.0, -math.inf)
        for increment in rng.normal(0.5, 3.0, 20):
            expected_score = score_step(*score, float(increment), 9.2, -6.9, 8.0)
            assert compiled_score(*score, float(increment), 9.2, -6.9, 8.0) == expected_score
            score = expected_score


def test_a_two_point_starts_volume_is_the_speed_balls_in_measurement_space() -> None:
    """V of L(2) against the ball's volume in (range, bearing, elevation) found by Monte Carlo:
    points uniform in a measurement-space box around the detection, the share whose Cartesian
    point lies within v_max dt of it. The two agree within 4 binomial standard errors of the
    share (the curvature over a 1.6 km ball at 20 km is far below that)."""
    from radar_ekf.geometry import polar_to_cartesian

    r, b, e, reach = 20_000.0, 0.3, 0.2, 1600.0
    centre = polar_to_cartesian(r, b, e)
    half = np.array([1.05 * reach, 1.05 * reach / (r * math.cos(e)) * 1.1, 1.05 * reach / r * 1.1])
    rng = np.random.default_rng(3)
    points = np.array([r, b, e]) + rng.uniform(-1.0, 1.0, size=(400_000, 3)) * half
    inside = np.linalg.norm(polar_to_cartesian(*points.T) - centre, axis=-1) <= reach
    box = float(np.prod(2.0 * half))
    share = inside.mean()
    # L(2) - L(1) = ln(P_D / (beta_FA V)): with P_D = beta_FA = 1 it is -ln V
    volume = math.exp(-two_point_score(0.0, 1.0, 1.0, reach, 1.0, r, e))
    error = math.sqrt(share * (1.0 - share) / inside.size) * box
    assert abs(share * box - volume) <= 4.0 * error


def test_a_two_point_start_is_confirmed_or_deleted_at_once_only_past_a_threshold() -> None:
    assert start_score(9.5, 9.2, -6.9) == (CONFIRMED, 9.5, 9.5)
    assert start_score(1.0, 9.2, -6.9) == (TENTATIVE, 1.0, -math.inf)
    assert start_score(-7.0, 9.2, -6.9) == (DELETED, -7.0, -math.inf)
    compiled = njit(two_point_score)
    assert compiled(-9.0, 0.9, 7.8e-5, 400.0, 4.0, 6e4, 0.1) == pytest.approx(
        two_point_score(-9.0, 0.9, 7.8e-5, 400.0, 4.0, 6e4, 0.1), rel=1e-14
    )  # floating point: numba's log and cos against the C library's
