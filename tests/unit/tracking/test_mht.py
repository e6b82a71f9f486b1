"""The MHT's global hypotheses and pruning (tracking/mht.py): the branch and bound against brute
force over every compatible choice, and N-scan pruning's rules on hand-built forests."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from radar_ekf.tracking.gnn import MISSED
from radar_ekf.tracking.logic import CONFIRMED
from radar_ekf.tracking.mht import ENDED, Forest, Leaf, ended_child, k_best, prune, solve


def _leaf(family: int, score: float, decisions: tuple[tuple[int, int], ...], order: int, alive: bool = True) -> Leaf:
    return Leaf(family, score, score, CONFIRMED, decisions, None, order, alive)


def _random_forest(rng: np.random.Generator, families: int, detections: int) -> Forest:
    """Families of 1-3 leaves over two scans of ``detections``, scores of either sign."""
    forest = Forest()
    order = 0
    for f in range(families):
        leaves = []
        for _ in range(int(rng.integers(1, 6))):
            picks = tuple((scan, int(rng.integers(-1, detections))) for scan in (0, 1))
            leaves.append(_leaf(f, float(rng.normal(2.0, 3.0)), picks, order))
            order += 1
        forest.families[f] = leaves
    for a, b in itertools.combinations(range(families), 2):
        if rng.random() < 0.15:  # a shared final detection makes them exclusive
            forest.exclusive.setdefault(a, set()).add(b)
            forest.exclusive.setdefault(b, set()).add(a)
    return forest


def _brute_force(forest: Forest) -> list[float]:
    """Every compatible choice's score (a leaf of positive score or none per family, no detection
    twice, no two exclusive families), best first."""
    options = [[None] + [leaf for leaf in leaves if leaf.score > 0.0] for leaves in forest.families.values()]
    totals = []
    for choice in itertools.product(*options):
        picked = [leaf for leaf in choice if leaf is not None]
        keys = [key for leaf in picked for key in leaf.keys]
        families = {leaf.family for leaf in picked}
        if len(keys) == len(set(keys)) and not any(forest.exclusive.get(f, set()) & families for f in families):
            totals.append(sum(leaf.score for leaf in picked))
    return sorted(totals, reverse=True)


@pytest.mark.parametrize("seed", range(40))
def test_k_best_hypotheses_equal_brute_force(seed: int) -> None:
    """The k best scores of every cluster, combined, are the brute force's best; the best one's
    leaves are compatible and score what it says. Exact up to the order of a float sum (1e-9)."""
    rng = np.random.default_rng(seed)
    forest = _random_forest(rng, int(rng.integers(1, 7)), int(rng.integers(1, 5)))
    expected = _brute_force(forest)
    solution = solve(forest, k=3, max_nodes=10**6, max_branches=3)
    chosen = list(solution.chosen.values())
    keys = [key for leaf in chosen for key in leaf.keys]
    assert len(keys) == len(set(keys))
    assert not any(forest.exclusive.get(f, set()) & set(solution.chosen) for f in solution.chosen)
    assert sum(leaf.score for leaf in chosen) == pytest.approx(expected[0], abs=1e-9)
    whole, stopped = k_best(forest.leaves(), forest.exclusive, 5, 10**6)  # every leaf as one search
    assert not stopped
    assert [score for score, _ in whole] == pytest.approx(expected[: len(whole)], abs=1e-9)
    assert len(whole) == min(5, len(expected))


def test_exclusive_families_are_never_chosen_together() -> None:
    forest = Forest()
    forest.families = {0: [_leaf(0, 5.0, ((3, 0),), 0)], 1: [_leaf(1, 4.0, ((3, 1),), 1)]}
    forest.exclusive = {0: {1}, 1: {0}}
    solution = solve(forest, 2, 1000, 1)
    assert set(solution.chosen) == {0}


def test_search_cap_keeps_the_best_found_and_counts_it() -> None:
    forest = Forest()
    forest.families = {f: [_leaf(f, 1.0 + f, ((0, 0),), f), _leaf(f, 0.5, ((0, f + 1),), 10 + f)] for f in range(6)}
    solution = solve(forest, 1, 3, 1)
    assert solution.past_cap == 1
    # the first, greedy descent: family 5 (the best) takes detection 0, the others their second leaf
    assert {f: leaf.order for f, leaf in solution.chosen.items()} == {5: 5, 4: 14, 3: 13, 2: 12, 1: 11, 0: 10}


def test_n_scan_pruning_keeps_the_branches_of_the_chosen_history() -> None:
    """At scan 3 with N = 2, scan 1 becomes final: only the leaves that agree with the chosen one
    there survive, and they drop that decision."""
    forest = Forest()
    forest.families = {0: [_leaf(0, 9.0, ((1, 0), (2, 0), (3, 0)), 0), _leaf(0, 8.0, ((1, 0), (2, MISSED), (3, 1)), 1),
                           _leaf(0, 7.0, ((1, MISSED), (2, 0), (3, 0)), 2)]}  # fmt: skip
    solution = solve(forest, 3, 1000, 1)
    prune(forest, solution, 3, 2, 10)
    leaves = forest.families[0]
    assert [leaf.order for leaf in leaves] == [0, 1]
    assert all(leaf.decisions[0][0] == 2 for leaf in leaves)


def test_a_detection_made_final_deletes_the_families_that_repeat_it() -> None:
    """Family 1 repeats family 0's detection of scan 1; once scan 1 is final (N = 1 at scan 2),
    family 0 is chosen and family 1 deleted; two unchosen families sharing one become exclusive."""
    forest = Forest()
    forest.families = {0: [_leaf(0, 20.0, ((1, 0), (2, 0)), 0)], 1: [_leaf(1, 5.0, ((1, 0), (2, 1)), 1)]}
    solution = solve(forest, 1, 1000, 1)
    assert set(solution.chosen) == {0}
    prune(forest, solution, 2, 1, 10)
    assert set(forest.families) == {0}

    forest = Forest()
    forest.families = {0: [_leaf(0, 20.0, ((2, 0),), 0)], 1: [_leaf(1, 5.0, ((1, 3), (2, 0)), 1)],
                       2: [_leaf(2, 4.0, ((1, 3), (2, 0)), 2)]}  # fmt: skip
    solution = solve(forest, 1, 1000, 1)
    prune(forest, solution, 2, 1, 10)  # scan 1 final: (1, 3) is in families 1 and 2, neither chosen
    assert forest.exclusive == {1: {2}, 2: {1}}
    del forest.families[0]
    solution = solve(forest, 1, 1000, 1)
    assert set(solution.chosen) == {1}  # 5 > 4, and never both
    prune(forest, solution, 3, 1, 10)
    assert set(forest.families) == {1}  # 1 chosen: the exclusive 2 shares a final detection with it


def test_branch_cap_keeps_the_chosen_then_the_ranked_leaves() -> None:
    """Family 1 takes detection 0; the two best hypotheses give family 0 its leaves B (1.0) and
    C (0.5), so a cap of 2 keeps those and drops A (6.0), which no good hypothesis holds."""
    forest = Forest()
    forest.families = {0: [_leaf(0, 6.0, ((5, 0),), 0), _leaf(0, 1.0, ((5, 2),), 1), _leaf(0, 0.5, ((5, 3),), 2)],
                       1: [_leaf(1, 10.0, ((5, 0),), 3)]}  # fmt: skip
    solution = solve(forest, 2, 1000, 2)
    assert solution.chosen[0].order == 1
    prune(forest, solution, 5, 3, 2)
    assert [leaf.order for leaf in forest.families[0]] == [1, 2]


def test_branch_cap_keeps_the_hypothesis_that_the_target_left() -> None:
    """Branches on clutter outscore it, but the family's best ended leaf stays."""
    forest = Forest()
    forest.families = {0: [_leaf(0, 20.0, ((5, 1),), 0), _leaf(0, 19.0, ((5, 2),), 1),
                           _leaf(0, 18.0, ((5, 3),), 2), _leaf(0, 5.0, ((5, ENDED),), 3, alive=False)]}  # fmt: skip
    solution = solve(forest, 1, 1000, 2)
    prune(forest, solution, 5, 3, 2)
    assert [leaf.order for leaf in forest.families[0]] == [0, 3]


def test_an_unchosen_family_keeps_the_branch_the_best_hypothesis_leaves_room_for() -> None:
    """Family 1's best leaf repeats family 0's detection; its other (negative score, so in no
    hypothesis) does not: at scan 2 with N = 1 scan 1 is final along the one that can live on."""
    forest = Forest()
    forest.families = {0: [_leaf(0, 30.0, ((1, 0), (2, 0)), 0)],
                       1: [_leaf(1, 9.0, ((1, 5), (2, 0)), 1), _leaf(1, -1.0, ((1, 6), (2, 1)), 2)]}  # fmt: skip
    solution = solve(forest, 1, 1000, 3)
    assert set(solution.chosen) == {0}
    prune(forest, solution, 2, 1, 3)
    assert [leaf.order for leaf in forest.families[1]] == [2]


def test_the_ended_child_scores_its_death_once() -> None:
    leaf = _leaf(0, 12.0, ((3, 1),), 0)
    ended = ended_child(leaf, 4, -6.9, 1)
    assert (ended.score, ended.alive, ended.decisions) == (12.0 - 6.9, False, ((3, 1), (4, ENDED)))
    later = ended_child(ended, 5, -6.9, 2)
    assert (later.score, later.alive, later.decisions[-1], later.keys) == (12.0 - 6.9, False, (5, MISSED), ((3, 1),))


def test_an_ended_family_is_deleted_once_its_detections_are_final() -> None:
    forest = Forest()
    forest.families = {0: [_leaf(0, 8.0, ((1, 0), (2, ENDED), (3, MISSED)), 0, alive=False)]}
    solution = solve(forest, 1, 1000, 1)
    prune(forest, solution, 3, 3, 3)
    assert 0 in forest.families  # scan 1's detection is not final yet (N = 3)
    solution = solve(forest, 1, 1000, 1)
    prune(forest, solution, 4, 3, 3)
    assert forest.families == {}
