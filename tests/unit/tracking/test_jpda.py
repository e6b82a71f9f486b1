"""JPDA's marginal association probabilities (tracking/jpda.py) against their definition by
brute force: every assignment of every track to one of its gated detections or none, over all
tracks at once (no clusters), on small random gate graphs; and the cap on joint events."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from radar_ekf.tracking.jpda import clusters_of, jpda_marginals


def brute_force(cost: np.ndarray, detections: int, log_miss: float) -> np.ndarray:
    """beta (tracks, detections + 1) by summing P(theta) over every feasible joint event."""
    tracks = cost.shape[0]
    choices = [[-1] + [j for j in range(detections) if math.isfinite(cost[i, j])] for i in range(tracks)]
    beta = np.zeros((tracks, detections + 1))
    total = 0.0
    for event in itertools.product(*choices):
        taken = [j for j in event if j >= 0]
        if len(taken) != len(set(taken)):
            continue
        p = math.exp(sum(-cost[i, j] if j >= 0 else log_miss for i, j in enumerate(event)))
        total += p
        for i, j in enumerate(event):
            beta[i, j if j >= 0 else detections] += p
    return beta / total


def random_costs(rng: np.random.Generator, tracks: int, detections: int) -> np.ndarray:
    cost = rng.uniform(-5.0, 5.0, size=(tracks, detections + tracks))
    cost[:, :detections][rng.random((tracks, detections)) < 0.5] = np.inf  # outside the gate
    return cost


@pytest.mark.parametrize("seed", range(40))
def test_the_marginals_are_their_definition(seed: int) -> None:
    """To 1e-12 (floating point: sums of at most a few hundred exponentials of order 1, in
    another order), with rows summing to 1."""
    rng = np.random.default_rng(seed)
    tracks, detections = int(rng.integers(1, 6)), int(rng.integers(0, 6))
    cost = random_costs(rng, tracks, detections)
    log_miss = math.log(1.0 - 0.9 * 0.999)
    beta = np.empty((tracks, detections + 1))
    over = np.empty(tracks, dtype=bool)
    events = jpda_marginals(cost, detections, log_miss, 10_000, beta, over)
    assert not over.any() and events >= 1
    np.testing.assert_allclose(beta, brute_force(cost, detections, log_miss), rtol=0, atol=1e-12)
    np.testing.assert_allclose(beta.sum(axis=1), 1.0, rtol=0, atol=1e-12)


def test_far_apart_likelihoods_do_not_underflow() -> None:
    """Two tracks contend for one detection with log weights of 800 (exp overflows) and the
    rest near 0: the marginals are still the definition's, computed in shifted log space."""
    cost = np.array([[-800.0, np.inf, 0.0, np.inf], [-790.0, -1.0, np.inf, 0.0]])
    beta = np.empty((2, 3))
    jpda_marginals(cost, 2, -3.0, 100, beta, np.empty(2, dtype=bool))
    # events: (0, 1) weight e^801, (1, 0) e^787 (track 0 missed, -3), (0, none) e^797, ...: track 0 takes 0
    assert beta[0, 0] > 0.999 and abs(beta.sum(axis=1) - 1.0).max() < 1e-12


def test_clusters_join_tracks_through_shared_detections() -> None:
    inf = np.inf
    cost = np.array([[1.0, inf, inf], [1.0, 1.0, inf], [inf, 1.0, inf], [inf, inf, 1.0], [inf, inf, inf]])
    cluster, count = clusters_of(cost, 3)
    assert cluster.tolist() == [0, 0, 0, 1, 2] and count == 3


def test_a_cluster_past_the_cap_is_marked_and_left_to_the_caller() -> None:
    """Six tracks all gating six detections: 13 327 joint events; with a cap of 1 000 every
    track is marked over the limit and its row left 0, the enumerated count 0."""
    cost = np.zeros((6, 12))
    beta = np.empty((6, 7))
    over = np.empty(6, dtype=bool)
    assert jpda_marginals(cost, 6, -2.0, 1_000, beta, over) == 0
    assert over.all() and (beta == 0.0).all()
    assert jpda_marginals(cost, 6, -2.0, 20_000, beta, over) == 13_327 and not over.any()
