"""The fast engine's assignment (filters/fast/assignment.py) is scipy's linear_sum_assignment:
the same pairs, not only the same optimal cost, on random matrices wide and tall, with many
ties (small integer costs) and with forbidden pairs (+inf), feasible or not. Equality is exact:
both run the same shortest-augmenting-path search over the same shifted floats."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from radar_ekf.filters.fast.assignment import INFEASIBLE, INVALID, solve


def fast_pairs(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray] | int:
    rows = np.empty(min(cost.shape), dtype=np.int64)
    cols = np.empty(min(cost.shape), dtype=np.int64)
    found = solve(np.ascontiguousarray(cost, dtype=float), rows, cols)
    return (rows[:found], cols[:found]) if found >= 0 else found


def scipy_pairs(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray] | int:
    """scipy's pairs, or the fast engine's code for why there are none."""
    try:
        rows, cols = linear_sum_assignment(cost)
    except ValueError as exc:  # "cost matrix is infeasible" or "contains invalid numeric entries"
        return INFEASIBLE if "infeasible" in str(exc) else INVALID
    return rows, cols


def random_costs(rng: np.random.Generator, kind: str) -> np.ndarray:
    n, m = rng.integers(0, 9, size=2)
    if kind == "continuous":
        return rng.exponential(10.0, (n, m))
    if kind == "ties":  # integer costs 0 to 3: most assignments have many optimal rivals
        return rng.integers(0, 4, (n, m)).astype(float)
    cost = rng.normal(5.0, 3.0, (n, m))  # forbidden pairs, half of them: often infeasible
    cost[rng.random((n, m)) < 0.5] = np.inf
    return cost


@pytest.mark.parametrize("kind", ["continuous", "ties", "forbidden"])
def test_the_same_pairs_as_scipy(kind: str) -> None:
    rng = np.random.default_rng({"continuous": 1, "ties": 2, "forbidden": 3}[kind])
    infeasible = 0
    for _ in range(600):
        cost = random_costs(rng, kind)
        expected, got = scipy_pairs(cost), fast_pairs(cost)
        if isinstance(expected, int):
            infeasible += 1
            assert got == expected, cost
            continue
        assert not isinstance(got, int), cost
        np.testing.assert_array_equal(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
    assert (infeasible > 20) == (kind == "forbidden")  # the forbidden case did test infeasibility


def test_a_constant_matrix_gives_the_identity_and_empty_matrices_nothing() -> None:
    got = fast_pairs(np.ones((4, 6)))
    assert not isinstance(got, int)
    assert got[0].tolist() == [0, 1, 2, 3] and got[1].tolist() == [0, 1, 2, 3]
    assert solve(np.zeros((0, 3)), np.empty(0, np.int64), np.empty(0, np.int64)) == 0
    assert solve(np.array([[np.nan, 1.0]]), np.empty(1, np.int64), np.empty(1, np.int64)) == INVALID
    assert solve(np.full((2, 2), np.inf), np.empty(2, np.int64), np.empty(2, np.int64)) == INFEASIBLE
    assert scipy_pairs(np.full((2, 2), np.inf)) == INFEASIBLE
