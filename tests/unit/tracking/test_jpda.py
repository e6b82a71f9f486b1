"""JPDA's marginal association probabilities (tracking/jpda.py) against their definition by
brute force: every assignment of every track to one of its gated detections or none, over all
tracks at once (no clusters), on small random gate graphs; the cap on joint events and Murty's
k best events past it; and the IMM-JPDA's modes and weights."""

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
    events = jpda_marginals(cost, detections, log_miss, 10_000, 1, beta, over)
    assert not over.any() and events >= 1
    np.testing.assert_allclose(beta, brute_force(cost, detections, log_miss), rtol=0, atol=1e-12)
    np.testing.assert_allclose(beta.sum(axis=1), 1.0, rtol=0, atol=1e-12)


def test_far_apart_likelihoods_do_not_underflow() -> None:
    """Two tracks contend for one detection with log weights of 800 (exp overflows) and the
    rest near 0: the marginals are still the definition's, computed in shifted log space."""
    cost = np.array([[-800.0, np.inf, 0.0, np.inf], [-790.0, -1.0, np.inf, 0.0]])
    beta = np.empty((2, 3))
    jpda_marginals(cost, 2, -3.0, 100, 1, beta, np.empty(2, dtype=bool))
    # events: (0, 1) weight e^801, (1, 0) e^787 (track 0 missed, -3), (0, none) e^797, ...: track 0 takes 0
    assert beta[0, 0] > 0.999 and abs(beta.sum(axis=1) - 1.0).max() < 1e-12


def test_clusters_join_tracks_through_shared_detections() -> None:
    inf = np.inf
    cost = np.array([[1.0, inf, inf], [1.0, 1.0, inf], [inf, 1.0, inf], [inf, inf, 1.0], [inf, inf, inf]])
    cluster, count = clusters_of(cost, 3)
    assert cluster.tolist() == [0, 0, 0, 1, 2] and count == 3


def test_a_cluster_past_the_cap_is_marked_and_given_its_k_best_events() -> None:
    """Six tracks all gating six detections: 13 327 joint events; with a cap of 1 000 every
    track is marked over the limit, none counted as enumerated, and its rows are the marginals
    of its k best events (rows summing to 1)."""
    rng = np.random.default_rng(3)
    cost = np.full((6, 12), np.inf)
    cost[:, :6] = rng.uniform(-3.0, 3.0, size=(6, 6))
    beta = np.empty((6, 7))
    over = np.empty(6, dtype=bool)
    assert jpda_marginals(cost, 6, -2.0, 1_000, 50, beta, over) == 0
    assert over.all()
    np.testing.assert_allclose(beta.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert jpda_marginals(cost, 6, -2.0, 20_000, 50, beta, over) == 13_327 and not over.any()


def ranked_events(cost: np.ndarray, detections: int, log_miss: float) -> list[tuple[float, tuple[int, ...]]]:
    """Every feasible joint event of all tracks with its cost (minus its log weight), cheapest first."""
    tracks = cost.shape[0]
    choices = [[-1] + [j for j in range(detections) if math.isfinite(cost[i, j])] for i in range(tracks)]
    events = []
    for event in itertools.product(*choices):
        taken = [j for j in event if j >= 0]
        if len(taken) == len(set(taken)):
            events.append((sum(cost[i, j] if j >= 0 else -log_miss for i, j in enumerate(event)), event))
    return sorted(events)


def top_k_marginals(events: list[tuple[float, tuple[int, ...]]], tracks: int, detections: int) -> np.ndarray:
    beta = np.zeros((tracks, detections + 1))
    for c, event in events:
        for i, j in enumerate(event):
            beta[i, j if j >= 0 else detections] += math.exp(-(c - events[0][0]))
    return beta / beta.sum(axis=1, keepdims=True)


@pytest.mark.parametrize("seed", range(30))
def test_murtys_k_best_are_the_k_most_probable_events(seed: int) -> None:
    """One cluster (every track gates the first detection) past a cap of 1 event: its marginals
    are those of its k most probable events by brute force (k drawn from 1 to 12, to 1e-12:
    sums of at most 12 exponentials of order 1), and with k at least its number of events,
    the exact marginals; its events are found in order of cost, so k = 1 is the single best
    assignment (scipy's). Random costs make ties of measure zero."""
    from radar_ekf.tracking.jpda import k_best_marginals

    rng = np.random.default_rng(200 + seed)
    tracks, detections = int(rng.integers(2, 5)), int(rng.integers(1, 5))
    cost = random_costs(rng, tracks, detections)
    cost[:, 0] = rng.uniform(-5.0, 5.0, size=tracks)  # one cluster
    log_miss = math.log(1.0 - 0.9 * 0.999)
    events = ranked_events(cost, detections, log_miss)
    k = int(rng.integers(1, 13))
    beta, over = np.empty((tracks, detections + 1)), np.empty(tracks, dtype=bool)
    jpda_marginals(cost, detections, log_miss, 1, k, beta, over)
    assert over.all()
    np.testing.assert_allclose(beta, top_k_marginals(events[:k], tracks, detections), rtol=0, atol=1e-12)
    exact = np.empty_like(beta)
    jpda_marginals(cost, detections, log_miss, 10_000, 1, exact, over)
    members, options, counts = np.arange(tracks), np.zeros((tracks, detections + 1), dtype=np.int64), np.ones(
        tracks, dtype=np.int64)  # fmt: skip
    for i in range(tracks):
        for j in range(detections):
            if math.isfinite(cost[i, j]):
                options[i, counts[i]], counts[i] = j, counts[i] + 1
    everything = np.empty_like(beta)
    assert k_best_marginals(cost, members, options, counts, log_miss, len(events) + 5, everything) == len(events)
    np.testing.assert_allclose(everything, exact, rtol=0, atol=1e-12)


def test_the_fast_engines_k_best_are_the_references() -> None:
    """The compiled k-best (filters/fast/jpda.py, its own assignment solver in scipy's place)
    gives the same marginals as the reference's on random clusters past the cap (floating
    point: the same sums in the same order, to 1e-12)."""
    from radar_ekf.filters.fast.jpda import jpda_weights

    rng = np.random.default_rng(7)
    for _ in range(20):
        tracks, detections = int(rng.integers(2, 6)), int(rng.integers(1, 6))
        cost = random_costs(rng, tracks, detections)
        cost[:, 0] = rng.uniform(-5.0, 5.0, size=tracks)
        reference, fast = np.empty((tracks, detections + 1)), np.empty((tracks, detections + 1))
        jpda_marginals(cost, detections, -2.0, 1, 10, reference, np.empty(tracks, dtype=bool))
        assert jpda_weights(cost, detections, -2.0, 1, 10, fast) == tracks
        np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-12)


def brute_force_modes(log_normal: np.ndarray, predicted: np.ndarray, gated: np.ndarray, base: float,
                      log_miss: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The IMM-JPDA's definition: the posterior over every joint event and every track's mode
    at once, ``P(theta, r) ~ prod_assigned c_r P_D N_r(z) / beta_FA x prod_missed c_r (1 -
    P_D P_G)``, summed into each track's mode probabilities (tracks, models) and each model's
    association weights given that mode (tracks, models, detections + 1)."""
    tracks, models, detections = log_normal.shape
    choices = [[-1] + [j for j in range(detections) if gated[i, j]] for i in range(tracks)]
    mu = np.zeros((tracks, models))
    weights = np.zeros((tracks, models, detections + 1))
    for event in itertools.product(*choices):
        taken = [j for j in event if j >= 0]
        if len(taken) != len(set(taken)):
            continue
        for modes in itertools.product(range(models), repeat=tracks):
            p = 1.0
            for i, (j, r) in enumerate(zip(event, modes, strict=True)):
                p *= predicted[i, r] * (math.exp(base + log_normal[i, r, j]) if j >= 0 else math.exp(log_miss))
            for i, (j, r) in enumerate(zip(event, modes, strict=True)):
                mu[i, r] += p
                weights[i, r, j if j >= 0 else detections] += p
    weights /= mu[..., None]
    return mu / mu.sum(axis=1, keepdims=True), weights


@pytest.mark.parametrize("seed", range(20))
def test_the_imm_jpda_modes_and_weights_are_their_definition(seed: int) -> None:
    """mixture_costs, the marginals and mode_conditioned together against the joint posterior
    of events and modes by brute force (up to 4 tracks, 4 detections, 3 models), to 1e-12
    (floating point: sums of a few thousand terms of order 1 in another order); each model's
    weights sum to 1."""
    from radar_ekf.tracking.jpda import mixture_costs, mode_conditioned

    rng = np.random.default_rng(100 + seed)
    tracks, detections, models = int(rng.integers(1, 5)), int(rng.integers(0, 5)), int(rng.integers(1, 4))
    gated = rng.random((tracks, detections)) < 0.6
    cost = np.full((tracks, detections + tracks), np.inf)
    cost[:, :detections][gated] = 0.0  # finite: gated (the value is replaced)
    log_normal = rng.uniform(-4.0, 1.0, size=(tracks, models, detections))
    predicted = rng.dirichlet(np.ones(models), size=tracks)
    base, log_miss = math.log(0.9 / 0.5), math.log(1.0 - 0.9 * 0.999)
    log_ratio = np.full((tracks, models, detections), -np.inf)
    mixture_costs(cost, log_normal, predicted, detections, 0.9, 0.5, log_ratio)
    beta, over = np.empty((tracks, detections + 1)), np.empty(tracks, dtype=bool)
    jpda_marginals(cost, detections, log_miss, 10_000, 1, beta, over)
    expected_mu, expected_weights = brute_force_modes(log_normal, predicted, gated, base, log_miss)
    for i in range(tracks):
        mu, weights = np.empty(models), np.empty((models, detections + 1))
        mode_conditioned(cost[i], beta[i], log_ratio[i], predicted[i], detections, mu, weights)
        np.testing.assert_allclose(mu, expected_mu[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(weights, expected_weights[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(weights.sum(axis=1), 1.0, rtol=0, atol=1e-12)


def test_a_pair_no_model_explains_leaves_the_gate_and_a_nan_cluster_misses() -> None:
    """mixture_costs: a pair every model gives ln N = -inf (each S singular) is put out of the
    gate, its log ratios -inf, while a pair one model explains keeps that model's alone; and a
    cluster ranked with no assignment of finite cost (a NaN weight, which the trackers never
    give) has every member missed rather than NaN marginals, in both engines."""
    from radar_ekf.tracking.jpda import mixture_costs

    cost = np.array([[0.0, 0.0, 0.0]])  # one track, two gated detections, its miss column
    log_normal = np.array([[[-np.inf, -2.0], [-np.inf, -np.inf]]])  # (tracks, models, detections)
    log_ratio = np.zeros((1, 2, 2))
    mixture_costs(cost, log_normal, np.array([[0.5, 0.5]]), 2, 0.9, 0.5, log_ratio)
    assert cost[0, 0] == np.inf and (log_ratio[0, :, 0] == -np.inf).all()
    assert np.isfinite(cost[0, 1]) and log_ratio[0, 0, 1] == 0.0 and log_ratio[0, 1, 1] == -np.inf
    from radar_ekf.filters.fast.jpda import k_best_marginals as fast_k_best
    from radar_ekf.tracking.jpda import k_best_marginals

    pairs = np.array([[1.0, np.inf, np.inf], [1.0, np.inf, np.inf]])  # two tracks gating one detection
    members, options, counts = np.arange(2), np.array([[0, 0], [0, 0]]), np.array([2, 2])
    for ranking in (k_best_marginals, fast_k_best):
        beta = np.full((2, 2), -1.0)
        assert ranking(pairs, members, options, counts, np.nan, 5, beta) == 0  # a NaN miss weight
        assert beta.tolist() == [[0.0, 1.0], [0.0, 1.0]]
