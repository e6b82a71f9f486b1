"""Clutter in the simulation (clutter.py), track loss (track_loss.py) and the information
reduction factor of the bound in clutter (clutter_bound.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import gammainc

from radar_ekf.evaluation.clutter_bound import information_reduction_factor, scan_scores
from radar_ekf.evaluation.track_loss import NEVER, loss_steps, lost_share_by_step, regained
from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.geometry import cartesian_to_polar
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.scenario.schema import radar_sigmas
from radar_ekf.sensor.clutter import clutter_regions
from radar_ekf.stats import chi2_quantile
from tests.conftest import SCENARIOS


@pytest.fixture(scope="module")
def clutter_batch():  # type: ignore[no-untyped-def]
    scenario = load_scenario(SCENARIOS / "s2-clutter.yaml", overrides=["duration_s=200", "target.maneuvers=[]"])
    return scenario, simulate_batch(scenario, range(12))


def test_false_alarms_are_poisson_and_uniform_in_their_region(clutter_batch) -> None:  # type: ignore[no-untyped-def]
    """The mean count over 12 x 201 scans is the region's lambda V within 4 standard errors of a
    Poisson mean (sqrt(mean / scans)), every point lies in its scan's region, and each
    coordinate's place in the region is uniform: its mean within 4 standard errors of 1/2
    (1 / sqrt(12 n))."""
    scenario, batch = clutter_batch
    sigmas = np.array(radar_sigmas(scenario.radar))
    clutter = scenario.radar.clutter
    mean = clutter.expected_per_scan(tuple(sigmas))
    counts = batch.clutter_count
    assert abs(counts.mean() - mean) <= 4 * math.sqrt(mean / counts.size)
    h_true = cartesian_to_polar(batch.target_position - batch.observer_position)
    low, high = clutter_regions(h_true, sigmas, np.array(clutter.cell_sigmas))
    valid = ~np.isnan(batch.clutter[..., 0])
    assert np.array_equal(valid.sum(axis=-1), counts)
    place = (batch.clutter - low[:, :, None, :]) / (high - low)[:, :, None, :]
    inside = place[valid]
    assert np.all((inside >= 0.0) & (inside <= 1.0))
    assert np.all(np.abs(inside.mean(axis=0) - 0.5) <= 4 / math.sqrt(12 * inside.shape[0]))
    # the target lies at least half a cell inside its region
    margin = np.minimum(h_true - low, high - h_true) / sigmas
    assert np.all(margin.min(axis=(0, 1)) >= np.array(clutter.cell_sigmas) / 2 - 1e-9)


def test_a_runs_clutter_is_its_own(clutter_batch) -> None:  # type: ignore[no-untyped-def]
    """Run 7 simulated alone has the same false alarms as in the batch (its own stream)."""
    scenario, batch = clutter_batch
    alone = simulate_batch(scenario, [7])
    width = int(alone.clutter_count.max())
    np.testing.assert_array_equal(alone.clutter_count[0], batch.clutter_count[7])
    np.testing.assert_array_equal(alone.clutter[0], batch.clutter[7, :, :width])
    assert np.isnan(batch.clutter[7, :, width:]).all()


def test_loss_is_the_first_of_enough_scans_past_the_limit() -> None:
    d = np.array([
        [np.nan, 1, 12, 12, 1, 12, 12, 12, 1, 1],      # lost at 5 (three in a row from 5)
        [np.nan, 1, 12, 12, np.nan, 12, 1, 1, 1, 1],   # 2, 3, (hole), 5: lost at 2
        [np.nan, 1, 1, 1, 1, 1, 1, 1, 1, 1],           # never, but failed at 6
        [np.nan, 1, 12, 12, 1, 1, 1, 1, 1, 1],         # never
    ])  # fmt: skip
    lost = loss_steps(d, np.array([-1, -1, 6, -1]), 10.0, 3)
    np.testing.assert_array_equal(lost, [5, 2, 6, NEVER])
    np.testing.assert_allclose(lost_share_by_step(lost, 10), [0, 0, 0.25, 0.25, 0.25, 0.5, 0.75, 0.75, 0.75, 0.75])


def test_a_lost_run_is_regained_when_it_ends_within_the_limit_and_did_not_fail() -> None:
    d = np.array([[np.nan, 12, 12, 12, 3], [np.nan, 12, 12, 12, 12], [np.nan, 1, 1, 3, np.nan], [np.nan, 1, 1, 1, 1]])
    failed = np.array([-1, -1, 4, -1])
    lost = loss_steps(d, failed, 10.0, 3)
    np.testing.assert_array_equal(lost, [1, 1, 4, NEVER])
    np.testing.assert_array_equal(regained(d, lost, 10.0, failed), [True, False, False, False])


def test_the_information_reduction_factor_without_clutter_is_exact() -> None:
    """lambda = 0: q = P_D P(chi2_5 <= gamma), within 4 Monte Carlo standard errors."""
    for p_detect, gate in ((1.0, 0.99), (0.8, 0.9)):
        q, error = information_reduction_factor(0.0, p_detect, gate, samples=100_000)
        exact = p_detect * gammainc(2.5, chi2_quantile(gate, 3) / 2)
        assert abs(q - exact) <= 4 * error


def test_the_information_reduction_factor_agrees_with_a_scan_by_scan_estimator() -> None:
    """An estimator written apart from clutter_bound.scan_scores, a scan at a time from the
    definition: the Poisson count, the false alarms uniform in the gate's ball by rejection from
    its cube, the target detected with P_D and kept if inside the gate, the score
    P_D sum_i N_i z_i / ((1 - P_D P_G) lambda + P_D sum_i N_i). Within 4 combined standard errors."""
    p_detect, gate, density = 0.8, 0.95, 0.03
    gamma = chi2_quantile(gate, 3)
    radius = math.sqrt(gamma)
    mean_count = density * 4 / 3 * math.pi * gamma**1.5
    rng = np.random.default_rng(7)
    values = []
    for _ in range(20_000):
        points = []
        for _ in range(int(rng.poisson(mean_count))):
            while True:
                point = rng.uniform(-radius, radius, 3)
                if point @ point <= gamma:
                    points.append(point)
                    break
        target = rng.standard_normal(3)
        if rng.random() < p_detect and target @ target <= gamma:
            points.append(target)
        weights = [math.exp(-0.5 * (p @ p)) / (2 * math.pi) ** 1.5 for p in points]
        denominator = (1 - p_detect * gate) * density + p_detect * sum(weights)
        score = p_detect * sum((w * p for w, p in zip(weights, points, strict=True)), np.zeros(3)) / denominator
        values.append(score @ score / 3)
    mine, mine_error = float(np.mean(values)), float(np.std(values, ddof=1) / math.sqrt(len(values)))
    q, error = information_reduction_factor(density, p_detect, gate, samples=200_000)
    assert abs(q - mine) <= 4 * math.hypot(error, mine_error), (q, mine, error, mine_error)


def test_the_information_reduction_factor_agrees_with_a_count_by_count_estimator() -> None:
    """A second estimator: the scans drawn count by count (Poisson weights summed exactly up to a
    tail of 1e-12) and with the target in the gate or not (weights P_D P_G and 1 - P_D P_G),
    against the plain one; within 4 combined standard errors, and q falls with the density."""
    p_detect, gate = 0.9, 0.99
    gamma = chi2_quantile(gate, 3)
    volume = 4 / 3 * math.pi * gamma**1.5
    previous = 1.0
    for density in (0.005, 0.0125, 0.05):
        q, error = information_reduction_factor(density, p_detect, gate, samples=200_000)
        rng = np.random.default_rng(2024)
        mean_count = density * volume
        total, variance = 0.0, 0.0
        m = 0
        while True:
            weight_m = math.exp(-mean_count + m * math.log(mean_count) - math.lgamma(m + 1))
            if m > mean_count and weight_m < 1e-12:
                break
            for detected, weight in ((True, p_detect * gate), (False, 1 - p_detect * gate)):
                n = 20_000
                scores = scan_scores(rng, n, density, p_detect, gate, np.full(n, m), np.full(n, detected)) / 3.0
                total += weight_m * weight * scores.mean()
                variance += (weight_m * weight) ** 2 * scores.var(ddof=1) / n
            m += 1
        assert abs(q - total) <= 4 * math.hypot(error, math.sqrt(variance)), (density, q, total)
        assert q < previous
        previous = q
