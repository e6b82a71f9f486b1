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

A cluster of more than ``max_events`` joint events is not enumerated: its marginals are those
of its ``k_best`` most probable joint events alone, ranked by Murty's algorithm (Murty, "An
algorithm for ranking all the assignments in order of increasing cost", Operations Research
16(3), 1968; the partition as Cox and Miller, "On finding ranked assignments with application
to multitarget tracking and motion correspondence", IEEE Trans. AES 31(1), 1995, give it) over
the cluster's assignment matrix (its gated pairs' ``-ln L`` and each track's own miss column at
``-ln(1 - P_D P_G)``); its tracks are marked and counted in the results. Plain loops over
arrays: the fast engine compiles these very functions, with its own assignment solver
(filters/fast/assignment.py, scipy's pairs) in place of scipy's."""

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


def jpda_marginals(cost: FloatArray, detections: int, log_miss: float, max_events: int, k_best: int,
                   beta: FloatArray, over_limit: np.ndarray) -> int:  # fmt: skip
    """The marginal association probabilities into ``beta`` (tracks, detections + 1; the last
    column: no detection) from tracking/gnn.gnn_costs' matrix (its pairs' ``-ln L``; its miss
    columns are not read) and the miss's log weight ``ln(1 - P_D P_G)``; ``over_limit``
    (tracks,) marks the tracks of clusters past ``max_events``, whose rows are the marginals of
    their ``k_best`` most probable events (:func:`k_best_marginals`). Returns the joint events
    enumerated exactly."""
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
            k_best_marginals(cost, members, options, counts, log_miss, k_best, beta)
            continue
        enumerated += events
        _, _, total = _walk(members, options, counts, weights, log_miss, detections, best, max_events, beta)
        for a in range(m):
            for j in range(detections + 1):
                beta[members[a], j] /= total
    return enumerated


def _assign(cost: FloatArray, rows_out: np.ndarray, columns_out: np.ndarray) -> int:
    """The minimum-cost assignment of ``cost`` (n <= m columns) by scipy's
    ``linear_sum_assignment``: n pairs in ``rows_out``, ``columns_out`` (rows in order), or -1
    when no complete assignment of finite cost exists (the fast engine compiles its own,
    filters/fast/assignment.solve, in its place)."""
    from scipy.optimize import linear_sum_assignment

    try:
        rows, columns = linear_sum_assignment(cost)
    except ValueError:  # "cost matrix is infeasible"
        return -1
    rows_out[: rows.size] = rows
    columns_out[: columns.size] = columns
    return int(rows.size)


def _constrained(base: FloatArray, forced: np.ndarray, forbidden: np.ndarray, out: FloatArray) -> None:
    """``base`` with a node's constraints: ``forbidden`` pairs at +inf, and each row forced to a
    column (``forced[a] >= 0``) left only that column, which no other row may take."""
    rows, columns = base.shape
    for a in range(rows):
        for c in range(columns):
            out[a, c] = math.inf if forbidden[a, c] else base[a, c]
    for a in range(rows):
        if forced[a] >= 0:
            for c in range(columns):
                if c != forced[a]:
                    out[a, c] = math.inf
            for b in range(rows):
                if b != a:
                    out[b, forced[a]] = math.inf


def k_best_marginals(cost: FloatArray, members: np.ndarray, options: np.ndarray, counts: np.ndarray,
                     log_miss: float, k_best: int, beta: FloatArray) -> int:  # fmt: skip
    """A cluster's marginals into its members' rows of ``beta`` from its ``k_best`` most
    probable joint events (fewer if it has fewer), found in order by Murty's partition: the
    best assignment of the cluster's matrix (member a, column c < g its c-th gated detection of
    the cluster, column g + a its miss), then, each time the best node of the list is taken,
    its children, the t-th forbidding its assignment's t-th free pair and forcing the free
    pairs before it. Each event weighs ``exp(-(cost - best cost))``; returns the events used."""
    m, detections = members.size, beta.shape[1] - 1
    seen = np.zeros(detections, dtype=np.bool_)
    for a in range(m):
        for c in range(1, counts[a]):
            seen[options[a, c]] = True
    gated = np.flatnonzero(seen)
    g = gated.size
    base = np.full((m, g + m), math.inf)
    for a in range(m):
        base[a, g + a] = -log_miss
        for c in range(g):
            base[a, c] = cost[members[a], gated[c]]
    capacity = k_best * m + 1  # at most k_best - 1 nodes make children, at most m each: never full
    node_cost = np.full(capacity, math.inf)
    node_pick = np.zeros((capacity, m), dtype=np.int64)
    node_forced = np.full((capacity, m), -1, dtype=np.int64)
    node_forbidden = np.zeros((capacity, m, g + m), dtype=np.bool_)
    open_node = np.zeros(capacity, dtype=np.bool_)
    work = np.empty((m, g + m))
    rows, columns = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    nodes = 0
    if _assign(base, rows, columns) == m:
        total_cost = 0.0
        for a in range(m):
            node_pick[0, a] = columns[a]
            total_cost += base[a, columns[a]]
        node_cost[0], open_node[0], nodes = total_cost, True, 1
    weights = np.zeros((m, g + 1))  # the kept events' weights by member and choice (g: none)
    used, best, total = 0, math.nan, 0.0
    while used < k_best:
        pick = -1
        for n in range(nodes):  # the open node of least cost, the first of equals
            if open_node[n] and (pick < 0 or node_cost[n] < node_cost[pick]):
                pick = n
        if pick < 0:
            break
        open_node[pick] = False
        if used == 0:
            best = node_cost[pick]
        p = math.exp(-(node_cost[pick] - best))
        total += p
        for a in range(m):
            c = node_pick[pick, a]
            weights[a, c if c < g else g] += p
        used += 1
        if used == k_best:
            break  # the k-th event taken: its children would never be
        forced = node_forced[pick].copy()
        forbidden = node_forbidden[pick].copy()
        for a in range(m):  # the children: free pair a forbidden, the free pairs before it forced
            if forced[a] >= 0:
                continue
            forbidden[a, node_pick[pick, a]] = True
            _constrained(base, forced, forbidden, work)
            if _assign(work, rows, columns) == m:
                child_cost = 0.0
                for b in range(m):
                    child_cost += work[b, columns[b]]
                if math.isfinite(child_cost):
                    node_cost[nodes] = child_cost
                    for b in range(m):
                        node_pick[nodes, b] = columns[b]
                        node_forced[nodes, b] = forced[b]
                    node_forbidden[nodes] = forbidden
                    open_node[nodes] = True
                    nodes += 1
            forbidden[a, node_pick[pick, a]] = False
            forced[a] = node_pick[pick, a]
    if used == 0:  # no complete assignment of finite cost (a NaN cost): every member missed
        weights[:, g] = 1.0
        total = 1.0
    for a in range(m):
        for c in range(g):
            beta[members[a], gated[c]] = weights[a, c] / total
        beta[members[a], detections] = weights[a, g] / total
    return used


def scan_score(cost: FloatArray, beta: FloatArray, i: int, detections: int, log_miss: float) -> float:
    """Track i's score increment with JPDA (tracking/logic.py's score): the log-likelihood ratio
    of the scan given the cluster's events, target against none, ``ln(1 - P_D P_G) - ln
    beta[i, none]`` (for a track alone in its gates, ``ln((1 - P_D P_G) + sum_j L[i, j])``: the
    PDA's scan likelihood over the false-alarm density, as IPDA's, Musicki, Evans and
    Stankovic 1994; detections other tracks claim count as much less as they claim them), and
    ``ln(1 - P_D P_G)`` with none gated. A track of a cluster past the cap that misses in none
    of its k best events (``beta[i, none]`` 0) adds ``sum_j beta[i, j] ln L[i, j]``: with one
    event, that pair's ``ln L`` as GNN does."""
    if beta[i, detections] > 0.0:
        return log_miss - math.log(beta[i, detections])
    increment, gated = 0.0, False
    for j in range(detections):
        if math.isfinite(cost[i, j]):
            gated = True
            if beta[i, j] > 0.0:
                increment -= beta[i, j] * cost[i, j]
    return increment if gated else log_miss


def in_no_gate(cost: FloatArray, detections: int, free: np.ndarray) -> None:
    """``free`` (detections,): the detections no track gates, where JPDA's tracks start."""
    for j in range(detections):
        free[j] = True
        for i in range(cost.shape[0]):
            if math.isfinite(cost[i, j]):
                free[j] = False
                break


def mixture_costs(cost: FloatArray, log_normal: FloatArray, predicted: FloatArray, detections: int,
                  p_detect: float, false_alarm_density: float, log_ratio: FloatArray) -> None:  # fmt: skip
    """The IMM-JPDA's costs in place (Blom and Bloem, "Probabilistic data association avoiding
    track coalescence", IEEE Trans. AC 45(2), 2000, sec. 4: each track's detection likelihood
    the mixture of its models'): for every gated pair (``cost[i, j]`` finite; the gate the
    combined prior's, as the GNN-IMM's),

        cost[i, j] = -ln(P_D sum_r c_r N(nu_ij^r; 0, S_i^r) / beta_FA)

    from ``log_normal[i, r, j] = ln N(nu_ij^r; 0, S_i^r)`` (model r's prior) and the predicted
    mode probabilities ``predicted[i, r] = c_r``; ``log_ratio[i, r, j]`` gets
    ``ln(c_r N_r / sum_s c_s N_s)``, the probability of model r given that the track made j
    (-inf for a model of ``c_r = 0``). The sum is taken shifted by its largest term. A model
    whose S is singular has ``log_normal`` -inf; a pair no model can explain leaves the gate."""
    tracks, models = log_normal.shape[0], log_normal.shape[1]
    base = math.log(p_detect / false_alarm_density)
    for i in range(tracks):
        for j in range(detections):
            if not math.isfinite(cost[i, j]):
                continue
            top = -math.inf
            for r in range(models):
                if predicted[i, r] > 0.0:
                    top = max(top, math.log(predicted[i, r]) + log_normal[i, r, j])
            total = 0.0
            for r in range(models):
                if predicted[i, r] > 0.0 and math.isfinite(top):
                    total += math.exp(math.log(predicted[i, r]) + log_normal[i, r, j] - top)
            if not math.isfinite(top):  # no model can have made it (every model's S singular): out of the gate
                cost[i, j] = math.inf
                for r in range(models):
                    log_ratio[i, r, j] = -math.inf
                continue
            log_mixture = top + math.log(total)
            cost[i, j] = -(base + log_mixture)
            for r in range(models):
                log_ratio[i, r, j] = (math.log(predicted[i, r]) + log_normal[i, r, j] - log_mixture
                                      if predicted[i, r] > 0.0 else -math.inf)  # fmt: skip


def mode_conditioned(cost_row: FloatArray, beta_row: FloatArray, log_ratio: FloatArray, predicted: FloatArray,
                     detections: int, mu: FloatArray, model_beta: FloatArray) -> None:  # fmt: skip
    """One IMM-JPDA track's posterior mode probabilities into ``mu`` (models,) and each model's
    association weights into ``model_beta`` (models, detections + 1; the last: none), from the
    track's marginals ``beta_row`` and :func:`mixture_costs`' ``log_ratio`` (models, detections)
    (Blom and Bloem 2000, eq. 25-27: the joint posterior of event and mode summed either way):

        mu_r            = c_r beta_none + sum_j beta_j exp(log_ratio[r, j])
        model_beta[r,j] = beta_j exp(log_ratio[r, j]) / mu_r,   model_beta[r, none] = c_r beta_none / mu_r

    so each model's weights sum to 1 and ``sum_r mu_r = 1`` (divided by its sum, 1 to rounding);
    with one model, JPDA's own. A
    model of ``mu_r = 0`` gets weights 0 (its caller leaves it at its prior)."""
    models = predicted.size
    for r in range(models):
        acc = predicted[r] * beta_row[detections]
        for j in range(detections):
            if math.isfinite(cost_row[j]) and beta_row[j] > 0.0:
                acc += beta_row[j] * math.exp(log_ratio[r, j])
        mu[r] = acc
    for r in range(models):
        for j in range(detections):
            model_beta[r, j] = 0.0
            if mu[r] > 0.0 and math.isfinite(cost_row[j]) and beta_row[j] > 0.0:
                model_beta[r, j] = beta_row[j] * math.exp(log_ratio[r, j]) / mu[r]
        model_beta[r, detections] = predicted[r] * beta_row[detections] / mu[r] if mu[r] > 0.0 else 0.0
    total = 0.0
    for r in range(models):
        total += mu[r]
    for r in range(models):  # 1 to rounding already: divided so that it cannot drift over scans
        mu[r] = mu[r] / total
