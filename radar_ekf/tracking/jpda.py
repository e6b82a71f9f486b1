"""Joint probabilistic data association (JPDA; Fortmann, Bar-Shalom and Scheffe, "Sonar tracking
of multiple targets using joint probabilistic data association", IEEE J. Oceanic Eng. 8(3),
1983; the parametric form of Bar-Shalom, Willett and Tian 2011, sec. 6.2): each track's update
weighs every detection in its gate by the probability that the track made it, over every
feasible joint event of the tracks that share detections.

A joint event assigns each track of a cluster one of its gated detections or none, no
detection to two tracks. With detection j in track i's gate at normalised distance ``d2`` and
``L[i, j] = P_D N(nu; 0, S_i) / beta_FA`` (so ``ln L = -cost[i, j]`` of tracking/gnn.py), the
event's probability is

    P(theta) ~ prod over assigned pairs L[i, j] x prod over tracks without one (1 - P_D P_G)

and the marginals are ``beta[i, j] = sum over events with (i, j) of P(theta) / sum P(theta)``,
``beta[i, none] = 1 - sum_j beta[i, j]``. Tracks that share no gated detection, directly or
through others, are independent: the events are enumerated cluster by cluster (a cluster: the
connected tracks of the gate graph), exactly, in log space shifted by the cluster's most
probable event (two passes: its log, then the sums), so no product underflows to a zero total.

A cluster of more than ``max_events`` joint events is not enumerated: its tracks are marked,
and the caller gives them the cluster's single most probable event (an assignment with the miss
cost ``-ln(1 - P_D P_G)``; the k = 1 case of Murty's k-best ranking, Murty 1968), counted in
the results. Plain loops over arrays: the fast engine compiles this very function."""

from __future__ import annotations

import math

import numpy as np

from radar_ekf.geometry import FloatArray


def clusters_of(cost: FloatArray, detections: int) -> tuple[np.ndarray, int]:
    """Each track's cluster (tracks,) and their number: tracks joined when they gate a common
    detection (``cost[i, j]`` finite, j < ``detections``), transitively; numbered in the order
    of their first track."""
    tracks = cost.shape[0]
    cluster = np.full(tracks, -1, dtype=np.int64)
    stack = np.empty(tracks, dtype=np.int64)
    count = 0
    for first in range(tracks):
        if cluster[first] >= 0:
            continue
        cluster[first] = count
        stack[0] = first
        size = 1
        while size > 0:
            size -= 1
            t = stack[size]
            for j in range(detections):
                if not math.isfinite(cost[t, j]):
                    continue
                for k in range(tracks):
                    if cluster[k] < 0 and math.isfinite(cost[k, j]):
                        cluster[k] = count
                        stack[size] = k
                        size += 1
        count += 1
    return cluster, count


def _walk(members: np.ndarray, options: np.ndarray, counts: np.ndarray, weights: FloatArray, log_miss: float,
          detections: int, shift: float, limit: int, beta: FloatArray) -> tuple[int, float, float]:  # fmt: skip
    """Every feasible joint event of a cluster, depth first (member m takes ``options[m, c]``,
    c = 0 none, else a gated detection, ``weights[m, c]`` its log weight): with ``shift``
    finite, ``exp(ln P - shift)`` added to ``beta`` at each member's choice; returns (the
    events, stopped past ``limit``, their greatest log weight, the sum of exp(ln P - shift))."""
    m = members.size
    choice = np.full(m, -1, dtype=np.int64)
    used = np.zeros(detections, dtype=np.bool_)
    acc = np.zeros(m + 1)
    events, best, total = 0, -math.inf, 0.0
    level = 0
    while level >= 0:
        if choice[level] > 0:
            used[options[level, choice[level]]] = False
        choice[level] += 1
        while choice[level] < counts[level] and choice[level] > 0 and used[options[level, choice[level]]]:
            choice[level] += 1
        if choice[level] >= counts[level]:
            choice[level] = -1
            level -= 1
            continue
        if choice[level] > 0:
            used[options[level, choice[level]]] = True
        acc[level + 1] = acc[level] + (weights[level, choice[level]] if choice[level] > 0 else log_miss)
        if level < m - 1:
            level += 1
            continue
        events += 1
        if events > limit:
            return events, best, total
        best = max(best, acc[m])
        if math.isfinite(shift):
            p = math.exp(acc[m] - shift)
            total += p
            for a in range(m):
                column = options[a, choice[a]] if choice[a] > 0 else detections
                beta[members[a], column] += p
    return events, best, total


def jpda_marginals(cost: FloatArray, detections: int, log_miss: float, max_events: int, beta: FloatArray,
                   over_limit: np.ndarray) -> int:  # fmt: skip
    """The marginal association probabilities into ``beta`` (tracks, detections + 1; the last
    column: no detection) from tracking/gnn.gnn_costs' matrix (its pairs' ``-ln L``; its miss
    columns are not read) and the miss's log weight ``ln(1 - P_D P_G)``; ``over_limit``
    (tracks,) marks the tracks of clusters past ``max_events``, whose rows are left 0. Returns
    the joint events enumerated."""
    tracks = cost.shape[0]
    for i in range(tracks):
        over_limit[i] = False
        for j in range(detections + 1):
            beta[i, j] = 0.0
    cluster, count = clusters_of(cost, detections)
    enumerated = 0
    for c in range(count):
        members = np.flatnonzero(cluster == c)
        m = members.size
        options = np.zeros((m, detections + 1), dtype=np.int64)
        weights = np.zeros((m, detections + 1))
        counts = np.ones(m, dtype=np.int64)
        for a in range(m):
            for j in range(detections):
                if math.isfinite(cost[members[a], j]):
                    options[a, counts[a]] = j
                    weights[a, counts[a]] = -cost[members[a], j]
                    counts[a] += 1
        events, best, _ = _walk(members, options, counts, weights, log_miss, detections, math.nan, max_events, beta)
        if events > max_events:
            for a in range(m):
                over_limit[members[a]] = True
            continue
        enumerated += events
        _, _, total = _walk(members, options, counts, weights, log_miss, detections, best, max_events, beta)
        for a in range(m):
            for j in range(detections + 1):
                beta[members[a], j] /= total
    return enumerated


def most_probable_costs(cost: FloatArray, detections: int, log_miss: float) -> FloatArray:
    """``cost`` with every track's miss column at JPDA's ``-ln(1 - P_D P_G)``: its optimal
    assignment is the most probable joint event of every cluster at once (the clusters are
    independent), which a cluster past the cap is given alone."""
    out = cost.copy()
    for i in range(cost.shape[0]):
        out[i, detections + i] = -log_miss
    return out


def scan_score(cost: FloatArray, beta: FloatArray, i: int, detections: int, log_miss: float) -> float:
    """Track i's score increment with JPDA (tracking/logic.py's score): the log-likelihood ratio
    of the scan given the cluster's events, target against none, ``ln(1 - P_D P_G) - ln
    beta[i, none]`` (for a track alone in its gates, ``ln((1 - P_D P_G) + sum_j L[i, j])``: the
    PDA's scan likelihood over the false-alarm density, as IPDA's, Musicki, Evans and
    Stankovic 1994; detections other tracks claim count as much less as they claim them), and
    ``ln(1 - P_D P_G)`` with none gated. A track of a cluster past the cap, given one detection
    outright (``beta[i, none]`` 0), adds that pair's ``ln L`` as GNN does."""
    if beta[i, detections] > 0.0:
        return log_miss - math.log(beta[i, detections])
    for j in range(detections):
        if beta[i, j] == 1.0:
            return float(-cost[i, j])
    return log_miss


def in_no_gate(cost: FloatArray, detections: int, free: np.ndarray) -> None:
    """``free`` (detections,): the detections no track gates, where JPDA's tracks start."""
    for j in range(detections):
        free[j] = True
        for i in range(cost.shape[0]):
            if math.isfinite(cost[i, j]):
                free[j] = False
                break
