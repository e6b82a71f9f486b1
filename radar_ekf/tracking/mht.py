"""Track-oriented multiple hypothesis tracking (MHT): each track a family of hypotheses (a tree
kept as its leaves), the best global hypothesis of compatible leaves each scan, N-scan pruning
and a cap on branches; what a leaf holds of its filter is opaque here (Blackman 2004, "Multiple
hypothesis tracking for multiple target tracking", IEEE AES Magazine 19(1), sec. IV; Blackman
and Popoli 1999, ch. 16; the pruning settings as MATLAB's ``trackerTOMHT`` has them).

**Leaves.** A leaf is one history of a track: which detection (or none) it took at each scan
since its family's decisions were last made final, its filter's estimate and its score (the
log-likelihood ratio of tracking/logic.py: a miss adds ``ln(1 - P_D)``, a detection its
increment). Each scan every leaf has children: one that missed, one per detection in its gate,
and one whose target left the picture (its score plus ``ln P_death``, then frozen; it takes no
detection and is not written: Blackman 2004's track termination, without which an established
track kept alive by sharing a neighbour's detections outscores its own deletion). Every live
child's score gains ``ln(1 - P_death)``. A family is born of any two detections of successive
scans (Blackman 2004: every detection may be a new target's; tracking/initiation.feasible_pairs:
every pair under the speed bound, so a first detection has a branch per second one); one that
repeats an existing track shares its detections, loses to it in every hypothesis and is deleted
by N-scan pruning once its first detection is made final.

**The global hypothesis.** A global hypothesis takes at most one leaf per family, no two sharing
a detection (nor two families whose final histories share one, below); its score is the sum of
its leaves' (each leaf's score is its history's likelihood ratio against all false alarms, so
the sum is the hypothesis's against all false alarms, Blackman 2004 eq. 6). A leaf of score at
most 0 is no likelier than false alarms and joins no hypothesis. The k best hypotheses of each
cluster (the connected leaves of the conflict graph) are found exactly by a depth-first branch
and bound over its families (best leaves first, bound: the sum of each remaining family's best
positive score: the 0-1 programme Blackman poses, solved exactly); the k best are sought
only in a cluster where the branch cap binds (the best alone elsewhere), and a cluster past
``max_search_nodes`` nodes keeps the best found so far (counted; the search goes on past the
cap until it has found one, which its first, greedy descent does).

**Pruning.** (1) The cap: a family of more than ``max_branches`` leaves keeps its leaf in the
best hypothesis, its best ended leaf (so that the hypothesis that its target left is never
crowded out by branches on clutter), then the leaves in one of its cluster's k best hypotheses,
then the best scores. (2) N-scan pruning: after the solve at scan k, every decision at scan
k - N is made final: a family keeps only the leaves that agree at that scan with its leaf in
the best hypothesis (if none is in it, with its best leaf that shares no detection with the
best hypothesis, else its best), so branches differ over the last N scans alone. A detection
made final in a family of the best hypothesis is that family's: any other family whose final
history holds it is deleted; one made final in several families none of which is in the best
hypothesis makes them exclusive (never in one hypothesis together) until one of them is
chosen, which deletes the others.

Plain Python over small lists, run alike by both engines (filters/mht_tracker.py): numba
compiles none of it, and only the leaves' filter steps are the engine's."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from radar_ekf.tracking.gnn import MISSED

Decision = tuple[int, int]  # (scan, what the leaf did there: a detection's index, MISSED or ENDED)
ENDED = -2  # the decision of a leaf whose target left the picture at that scan


@dataclass
class Leaf:
    """One hypothesis of a family: its undecided history (``decisions``, oldest first, one a
    scan since the family's last final one), its score logic's state and its filter's estimate."""

    family: int
    score: float
    best: float
    status: int
    decisions: tuple[Decision, ...]
    state: Any  # the engine's estimate (x, P); opaque here
    order: int  # creation order: ties broken by it, so every decision is reproducible
    alive: bool = True  # False: its target left the picture (its score frozen, nothing written)
    keys: tuple[Decision, ...] = field(init=False)  # the detections it took among ``decisions``

    def __post_init__(self) -> None:
        self.keys = tuple(d for d in self.decisions if d[1] >= 0)

    def drop_oldest(self) -> None:
        """Its oldest decision made final: no longer part of its undecided history."""
        if self.keys and self.keys[0] == self.decisions[0]:
            self.keys = self.keys[1:]
        self.decisions = self.decisions[1:]


def ended_child(leaf: Leaf, scan: int, log_death: float, order: int) -> Leaf:
    """The child of ``leaf`` at ``scan`` whose target left the picture before it: a live leaf's
    score plus ``ln P_death`` then frozen (an ended leaf's child is itself, one scan on)."""
    if leaf.alive:
        return Leaf(leaf.family, leaf.score + log_death, leaf.best, leaf.status, (*leaf.decisions, (scan, ENDED)),
                    leaf.state, order, alive=False)  # fmt: skip
    return Leaf(leaf.family, leaf.score, leaf.best, leaf.status, (*leaf.decisions, (scan, MISSED)), leaf.state, order,
                alive=False)  # fmt: skip


@dataclass
class Solution:
    """The best global hypothesis (family -> its leaf), every leaf in one of its cluster's k best
    (by ``id``), and the clusters whose search passed its cap."""

    chosen: dict[int, Leaf]
    ranked: set[int]
    past_cap: int


@dataclass
class Forest:
    """Every family's leaves, and the families made exclusive by a shared final detection."""

    families: dict[int, list[Leaf]] = field(default_factory=dict)
    exclusive: dict[int, set[int]] = field(default_factory=dict)

    def leaves(self) -> list[Leaf]:
        return [leaf for family in sorted(self.families) for leaf in self.families[family]]

    def delete(self, family: int) -> None:
        self.families.pop(family, None)
        for other in self.exclusive.pop(family, set()):
            self.exclusive.get(other, set()).discard(family)


def _clusters(leaves: list[Leaf], forest: Forest) -> list[list[Leaf]]:
    """The leaves joined by a shared family, detection or exclusion (union-find), each cluster in
    the leaves' order."""
    parent = list(range(len(leaves)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def join(i: int, j: int) -> None:
        a, b = root(i), root(j)
        if a != b:
            parent[max(a, b)] = min(a, b)

    first_of: dict[Any, int] = {}
    for i, leaf in enumerate(leaves):
        for key in [("family", leaf.family)] + [("detection", d) for d in leaf.keys]:
            if key in first_of:
                join(first_of[key], i)
            else:
                first_of[key] = i
    for i, leaf in enumerate(leaves):
        for other in forest.exclusive.get(leaf.family, ()):
            if ("family", other) in first_of:
                join(i, first_of[("family", other)])
    groups: dict[int, list[Leaf]] = {}
    for i, leaf in enumerate(leaves):
        groups.setdefault(root(i), []).append(leaf)
    return [groups[r] for r in sorted(groups)]


def k_best(cluster: list[Leaf], exclusive: dict[int, set[int]], k: int,
           max_nodes: int) -> tuple[list[tuple[float, list[Leaf]]], bool]:  # fmt: skip
    """The k best global hypotheses of one cluster (score, leaves), best first (ties: the
    earlier leaves'), and whether the search stopped at ``max_nodes`` (module docstring)."""
    by_family: dict[int, list[Leaf]] = {}
    for leaf in cluster:
        if leaf.score > 0.0:
            by_family.setdefault(leaf.family, []).append(leaf)
    for leaves in by_family.values():
        leaves.sort(key=lambda leaf: (-leaf.score, leaf.order))
    families = sorted(by_family, key=lambda f: (-by_family[f][0].score, f))
    if len(families) == 1:  # one family: its k best leaves, then none (what the search gives, at once)
        leaves = by_family[families[0]]
        return [(leaf.score, [leaf]) for leaf in leaves[:k]] + ([(0.0, [])] if len(leaves) < k else []), False
    remaining = [0.0] * (len(families) + 1)  # the bound: each later family's best score
    for i in range(len(families) - 1, -1, -1):
        remaining[i] = remaining[i + 1] + by_family[families[i]][0].score
    found: list[tuple[float, int, list[Leaf]]] = []  # (score, discovery order, leaves), best first
    used: set[Decision] = set()
    chosen_families: set[int] = set()
    path: list[Leaf] = []
    nodes = 0
    stopped = False
    worst = -math.inf  # the k-th best score found, once k are found: the bound to beat

    def visit(i: int, total: float) -> None:
        nonlocal nodes, stopped, worst
        nodes += 1
        if nodes > max_nodes and found:  # the cap stops the search once it holds a hypothesis
            stopped = True
            return
        if i == len(families):
            found.append((total, nodes, list(path)))
            found.sort(key=lambda item: (-item[0], item[1]))
            del found[k:]
            if len(found) == k:
                worst = found[-1][0]
            return
        family = families[i]
        blocked = exclusive.get(family, set()) & chosen_families
        for leaf in [] if blocked else by_family[family]:
            if stopped or total + leaf.score + remaining[i + 1] <= worst:
                break  # the leaves are in order of score: no later one can do better
            keys = leaf.keys
            if any(key in used for key in keys):
                continue
            used.update(keys)
            chosen_families.add(family)
            path.append(leaf)
            visit(i + 1, total + leaf.score)
            path.pop()
            chosen_families.discard(family)
            used.difference_update(keys)
        if not stopped and total + remaining[i + 1] > worst:
            visit(i + 1, total)  # the family in no hypothesis: its leaves are false alarms

    visit(0, 0.0)
    return [(score, leaves) for score, _, leaves in found], stopped


def solve(forest: Forest, k: int, max_nodes: int, max_branches: int) -> Solution:
    """The best global hypothesis over every cluster, the leaves of the k best of each cluster
    where the branch cap binds (a family of more than ``max_branches`` leaves; elsewhere the
    best alone, which is all the cap would read), and the clusters past the search cap."""
    chosen: dict[int, Leaf] = {}
    ranked: set[int] = set()
    past_cap = 0
    for cluster in _clusters(forest.leaves(), forest):
        sizes: dict[int, int] = {}
        for leaf in cluster:
            sizes[leaf.family] = sizes.get(leaf.family, 0) + 1
        binds = max(sizes.values()) > max_branches
        best, stopped = k_best(cluster, forest.exclusive, k if binds else 1, max_nodes)
        past_cap += int(stopped)
        for rank, (_, leaves) in enumerate(best):
            for leaf in leaves:
                ranked.add(id(leaf))
                if rank == 0:
                    chosen[leaf.family] = leaf
    return Solution(chosen, ranked, past_cap)


def prune(forest: Forest, solution: Solution, scan: int, n_scan: int, max_branches: int) -> None:
    """The branch cap, then N-scan pruning at ``scan`` (module docstring), in place."""
    for family, leaves in forest.families.items():
        if len(leaves) > max_branches:
            leaves.sort(key=lambda leaf: (id(leaf) not in solution.ranked, -leaf.score, leaf.order))
            chosen = solution.chosen.get(family)
            ended = next((leaf for leaf in leaves if not leaf.alive and leaf is not chosen), None)
            first = [leaf for leaf in (chosen, ended) if leaf is not None]
            kept = first + [leaf for leaf in leaves if leaf is not chosen and leaf is not ended]
            forest.families[family] = sorted(kept[:max_branches], key=lambda leaf: leaf.order)
    horizon = scan - n_scan
    final_owners: dict[Decision, list[int]] = {}
    taken = {key for leaf in solution.chosen.values() for key in leaf.keys}
    for family in sorted(forest.families):
        leaves = forest.families[family]
        chosen = solution.chosen.get(family)
        if chosen is None:  # its best leaf that the best hypothesis leaves room for, else its best
            chosen = min(leaves, key=lambda leaf: (any(key in taken for key in leaf.keys), -leaf.score, leaf.order))
        while chosen.decisions and chosen.decisions[0][0] <= horizon:
            final = chosen.decisions[0]
            leaves = [leaf for leaf in leaves if leaf.decisions[0] == final]
            for leaf in leaves:
                leaf.drop_oldest()
            if final[1] >= 0:
                final_owners.setdefault(final, []).append(family)
        forest.families[family] = leaves
    doomed = {f for f, leaves in forest.families.items() if not any(leaf.alive or leaf.keys for leaf in leaves)}
    for owners in final_owners.values():
        if len(owners) < 2:
            continue
        picked = [f for f in owners if f in solution.chosen]
        if picked:
            doomed.update(f for f in owners if f != picked[0])
        else:
            for f in owners:
                forest.exclusive.setdefault(f, set()).update(g for g in owners if g != f)
    for family in solution.chosen:
        doomed.update(forest.exclusive.get(family, set()))
    for family in sorted(doomed - {f for f, leaf in solution.chosen.items() if leaf.alive}):
        forest.delete(family)
