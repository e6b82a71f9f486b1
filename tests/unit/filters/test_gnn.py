"""Global nearest neighbour's decisions (tracking/gnn.py): the costs are minus the score
increments of tracking/logic.py, bit for bit; the assignment maximises the scan's likelihood
ratio (checked against every assignment on small scans); and the fast engine takes the same
detection for every track as the reference engine, on random scans."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from radar_ekf.filters.fast import gnn as fast_gnn
from radar_ekf.stats import chi2_quantile
from radar_ekf.tracking.gnn import MISSED, assigned_detections, gnn_costs, unassigned
from radar_ekf.tracking.logic import score_increment

GATE = chi2_quantile(0.999, 3)
P_D, BETA = 0.9, 1e-6


def random_scan(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    tracks, detections = int(rng.integers(0, 6)), int(rng.integers(0, 9))
    d2 = rng.chisquare(3, (tracks, detections)) * rng.choice([1.0, 4.0], (tracks, detections))
    log_det_s = rng.normal(-9.0, 2.0, tracks)
    return d2, log_det_s


def test_the_costs_are_minus_the_score_increments() -> None:
    d2 = np.array([[1.5, 30.0], [4.0, 0.2]])
    log_det_s = np.array([-8.0, -10.5])
    cost = gnn_costs(d2, log_det_s, GATE, P_D, BETA)
    assert cost[0, 0] == -score_increment(1.5, -8.0, P_D, BETA)
    assert cost[1, 1] == -score_increment(0.2, -10.5, P_D, BETA)
    assert cost[0, 1] == math.inf  # past the gate
    assert cost[0, 2] == cost[1, 3] == -math.log(1.0 - P_D)
    assert cost[0, 3] == cost[1, 2] == math.inf  # another track's miss column


@pytest.mark.parametrize("seed", range(30))
def test_the_assignment_maximises_the_scans_likelihood_ratio(seed: int) -> None:
    """Against every way to give each track one detection or none (no detection twice)."""
    d2, log_det_s = random_scan(np.random.default_rng(seed))
    tracks, detections = d2.shape
    cost = gnn_costs(d2, log_det_s, GATE, P_D, BETA)
    taken = assigned_detections(cost, detections)
    best = math.inf
    for choice in itertools.product(range(-1, detections), repeat=tracks):
        used = [j for j in choice if j >= 0]
        if len(used) != len(set(used)):
            continue
        total = sum(cost[i, j] if j >= 0 else cost[i, detections + i] for i, j in enumerate(choice))
        best = min(best, total)
    got = sum(cost[i, j] if j != MISSED else cost[i, detections + i] for i, j in enumerate(taken))
    assert got == pytest.approx(best, rel=1e-12, abs=1e-12)  # floating point: sums in another order
    assert sorted([*taken[taken != MISSED], *unassigned(taken, detections)]) == list(range(detections))


def test_the_fast_engine_takes_the_same_detections() -> None:
    rng = np.random.default_rng(11)
    for _ in range(500):
        d2, log_det_s = random_scan(rng)
        tracks, detections = d2.shape
        cost = gnn_costs(d2, log_det_s, GATE, P_D, BETA)
        compiled = fast_gnn.gnn_costs(d2, log_det_s, GATE, P_D, BETA)
        np.testing.assert_array_equal(compiled, cost)  # the same function compiled: the same floats
        taken = np.empty(tracks, dtype=np.int64)
        assert fast_gnn.assigned_detections(compiled, detections, taken) == 0
        np.testing.assert_array_equal(taken, assigned_detections(cost, detections))
