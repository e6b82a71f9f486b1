"""The track-oriented MHT of a picture (tracking/mht.py gives the algorithm and its sources), the
same for both engines but for the leaves' filter steps: every hypothesis an EKF's estimate (the
CV model of MODEL.md, or its CT model with omega in the state; Q fixed) or an IMM's (its models
and mode probabilities, gated and scored by the combined prior as the GNN-IMM's tracks are),
predicted, gated and updated by the engine's :class:`LeafSteps` (filters/reference/mht_leaves.py:
filterpy EKFs loaded per leaf; filters/fast/mht_leaves.py: every leaf of a scan in one compiled
call, the fast EKF's and IMM's steps), scored by the track score of tracking/logic.py.

Per scan k, for one run:

1. every live leaf predicted over ``dt`` with the observer's displacement, its gate (the NIS of
   every detection against ``S = H P H^T + R``) and its children: one that missed (score plus
   ``ln(1 - P_D)``, the prior kept), one per gated detection (the EKF's update with it; the
   score plus the detection's increment), each moved by the score's test, and one whose target
   left (tracking/mht.ended_child; an ended leaf's only child is itself); a child whose update
   fails, whose test deletes it or whose ``sqrt(trace P_pos)`` passes ``delete_sigma_m`` is none;
2. every detection pairs with the previous scan's under the speed bound (every pair:
   tracking/initiation.feasible_pairs; Blackman 2004: any detection may be a new target's, and
   a family that repeats a track loses to it and is deleted once its first detection is made
   final), each first detection a new family, each pair a leaf of it started by the two-point
   estimate and its score;
3. the global hypothesis solved (tracking/mht.solve), its live leaves written as the scan's
   tracks (family ids, in the order families were started; a family in no hypothesis, or whose
   leaf in it has ended, is not written: its tracks were false alarms, or its target gone, in
   the likeliest account of the scans), then the branch cap and N-scan pruning (tracking/mht.prune).

The tracker is never given the detections' labels."""

from __future__ import annotations

import math
import typing

import numpy as np

from radar_ekf.filters.gnn_settings import GnnTracker, Tracks, padded_tracks
from radar_ekf.filters.initialise import detection_positions, two_point
from radar_ekf.filters.models import DIM_X
from radar_ekf.geometry import FloatArray
from radar_ekf.tracking.gnn import MISSED
from radar_ekf.tracking.initiation import feasible_pairs
from radar_ekf.tracking.logic import DELETED, ScoreLogic, score_increment, score_step, start_score, two_point_score
from radar_ekf.tracking.mht import Forest, Leaf, ended_child, prune, solve

State = tuple[FloatArray, ...]  # a leaf's estimate: its x and P first, then what its filter keeps (an IMM's models)


class LeafSteps(typing.Protocol):
    """An engine's filter steps over a scan's leaves. A leaf's state is a tuple of arrays whose
    first two are its estimate ``x``, ``P`` (an IMM's combined one: what is gated, written and
    deleted by size); a batch of L leaves stacks each member, (L, ...)."""

    def start(self, x0: FloatArray, P0: FloatArray) -> State:
        """A new leaf's state from the two-point estimate (six states)."""

    def predict(self, batch: State, dt: float, shift: FloatArray) -> State:
        """The priors over ``dt``, ``shift`` = o(k) - o(k-1)."""

    def gate(self, batch: State, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Every detection's NIS (L, M) against each prior (bearing wrapped), and ``ln |S|`` (L,)."""

    def update(self, batch: State, z: FloatArray) -> tuple[State, np.ndarray]:
        """Each prior (G rows) updated with its detection (G, 3): the posteriors and whether each
        failed (S singular, a non-finite state, P not positive definite, an implausible NIS)."""


def _stacked(states: list[State]) -> State:
    return tuple(np.stack(member) for member in zip(*states, strict=True))


def _row(batch: State, i: int) -> State:
    return tuple(member[i] for member in batch)


def track_picture_mht(t: FloatArray, scans: FloatArray, counts: np.ndarray, observer: FloatArray,
                      settings: GnnTracker, steps: LeafSteps) -> Tracks:  # fmt: skip
    """One run's scans (T, M, 3 with their counts (T,)) from ``observer`` (T, 3) tracked by the
    MHT, as the other trackers return them (the last count: cluster-scans past the search cap)."""
    logic = settings.logic
    assert isinstance(logic, ScoreLogic)  # GnnTracker refuses an MHT of another logic
    forest = Forest()
    order = iter(range(2**62))  # the leaves' creation order (tracking/mht.Leaf.order)
    records: list[list[tuple[int, int, FloatArray, FloatArray]]] = []
    previous_z = np.zeros((0, 3))
    next_family, capped, past_cap = 0, 0, 0
    log_death, survive = math.log(settings.death_probability), math.log1p(-settings.death_probability)
    for k in range(t.size):
        z = scans[k, : int(counts[k])]
        if k > 0 and forest.families:
            leaves = forest.leaves()
            live = [leaf for leaf in leaves if leaf.alive]
            grown: dict[int, list[Leaf]] = {family: [] for family in forest.families}
            for leaf in leaves:
                grown[leaf.family].append(ended_child(leaf, k, log_death if leaf.alive else 0.0, next(order)))
            if live:
                priors = steps.predict(_stacked([leaf.state for leaf in live]), float(t[k] - t[k - 1]),
                                       observer[k] - observer[k - 1])  # fmt: skip
                d2, log_det_s = steps.gate(priors, z)
                rows, cols = np.nonzero(d2 <= settings.gate)
                posteriors, failed = steps.update(tuple(member[rows] for member in priors), z[cols])
                updated: list[list[tuple[int, float, State]]] = [[] for _ in live]
                for g, (i, j) in enumerate(zip(rows.tolist(), cols.tolist(), strict=True)):
                    if not failed[g]:
                        increment = score_increment(float(d2[i, j]), float(log_det_s[i]), logic.p_detect,
                                                    logic.false_alarm_density)  # fmt: skip
                        updated[i].append((j, increment, _row(posteriors, g)))
                for i, leaf in enumerate(live):
                    options = [(MISSED, logic.miss_increment, _row(priors, i)), *updated[i]]
                    grown[leaf.family] += _children(leaf, options, k, survive, settings, order)
            forest.families = grown  # every family keeps its ended leaf at least
        if k > 0 and z.shape[0] and previous_z.shape[0]:
            next_family, more = _start_families(forest, next_family, order, previous_z, z, k, t, observer, settings,
                                                steps)  # fmt: skip
            capped += more
        previous_z = z
        solution = solve(forest, settings.k_best, settings.max_search_nodes, settings.max_branches)
        past_cap += solution.past_cap
        records.append([(family, leaf.status, leaf.state[0][:DIM_X], np.sqrt(np.diag(leaf.state[1])[:DIM_X]))
                        for family, leaf in sorted(solution.chosen.items()) if leaf.alive])  # fmt: skip
        prune(forest, solution, k, settings.n_scan, settings.max_branches)
    ids, status, state, sigma = padded_tracks(records)
    return ids, status, state, sigma, capped, past_cap


def _children(leaf: Leaf, options: list[tuple[int, float, State]], k: int, survive: float, settings: GnnTracker,
              order: typing.Iterator[int]) -> list[Leaf]:  # fmt: skip
    """The leaf's live children at scan k, one per option (detection or MISSED, score increment,
    state), moved by the score's test (module docstring, step 1)."""
    logic = settings.logic
    assert isinstance(logic, ScoreLogic)
    children = []
    for j, increment, state in options:
        status, score, best = score_step(leaf.status, leaf.score, leaf.best, survive + increment,
                                         logic.confirm_threshold, logic.delete_threshold, logic.score_drop)  # fmt: skip
        P = state[1]
        if status == DELETED or not P[3, 3] + P[4, 4] + P[5, 5] <= settings.delete_sigma_m**2:  # sqrt(trace P_pos)
            continue
        children.append(Leaf(leaf.family, score, best, status, (*leaf.decisions, (k, j)), state, next(order)))
    return children


def _start_families(forest: Forest, next_family: int, order: typing.Iterator[int], previous_z: FloatArray,
                    z: FloatArray, k: int, t: FloatArray, observer: FloatArray, settings: GnnTracker,
                    steps: LeafSteps) -> tuple[int, int]:  # fmt: skip
    """New families of scan k - 1's detections paired with scan k's (module docstring, step 2);
    the next family id, and the pairs past ``max_tracks`` families, which start none."""
    logic = settings.logic
    assert isinstance(logic, ScoreLogic)
    dt = float(t[k] - t[k - 1])
    before, before_spread = detection_positions(previous_z, observer[k - 1], settings.R)
    after, after_spread = detection_positions(z, observer[k], settings.R)
    pairs = feasible_pairs(before, before_spread, after, after_spread, dt, settings.max_speed_mps)
    if not pairs:
        return next_family, 0
    first, second = (np.array(p) for p in zip(*pairs, strict=True))
    start = two_point(np.array([t[k - 1], t[k]]), np.stack((previous_z[first], z[second]), axis=1),
                      np.stack((observer[k - 1], observer[k])), settings.R)  # fmt: skip
    families: dict[int, int] = {}  # first detection -> its family
    capped = 0
    for p, (a, b) in enumerate(pairs):
        score = two_point_score(logic.initial_score, logic.p_detect, logic.false_alarm_density,
                                settings.max_speed_mps, dt, float(z[b, 0]), float(z[b, 2]))  # fmt: skip
        status, score, best = start_score(score, logic.confirm_threshold, logic.delete_threshold)
        if status == DELETED:
            continue
        if a not in families:
            if len(forest.families) >= settings.max_tracks:
                capped += 1
                continue
            families[a], next_family = next_family, next_family + 1
            forest.families[families[a]] = []
        forest.families[families[a]].append(Leaf(families[a], score, best, status, ((k - 1, a), (k, b)),
                                                 steps.start(start.x0[p], start.P0[p]), next(order)))  # fmt: skip
    return next_family, capped
