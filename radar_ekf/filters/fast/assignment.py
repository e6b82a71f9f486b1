"""The rectangular linear assignment problem, compiled: the optimum scipy's
``linear_sum_assignment`` finds, with the same choices where several assignments cost the same,
so that the fast engine's global-nearest-neighbour decisions are the reference engine's.

The method is the shortest augmenting path of Jonker and Volgenant in the rectangular form of
Crouse ("On implementing 2D rectangular assignment algorithms", IEEE Trans. AES 52(4), 2016,
Algorithm 4 and the dual updates of its eq. 14-15): rows are assigned one at a time, each by a
Dijkstra search over reduced costs ``c[i, j] - u[i] - v[j]`` for the cheapest path to a free
column, and the duals ``u``, ``v`` are moved so that every reduced cost stays non-negative. A
matrix with more rows than columns is solved transposed. Where two columns tie in the search,
the one that is free (ends the path) is taken, and the columns are searched from the last to
the first, as scipy does (its issue 11602: a constant matrix gives the identity); the cost
matrix is shifted by its smallest entry first, as scipy shifts it, so the floats compared are
the same ones. An entry of +inf is a forbidden pair; a matrix with no complete assignment of
finite cost is infeasible.

Compiled as the package docstring says (``cache=True``); called once per scan of a run, never
inlined into a kernel."""

from __future__ import annotations

import numpy as np
from numba import njit

from radar_ekf.geometry import FloatArray

INFEASIBLE = -1  # what solve() returns when no complete assignment of finite cost exists
INVALID = -2  # a NaN or -inf entry


@njit(cache=True, error_model="numpy")
def _shortest_path(cost: FloatArray, u: FloatArray, v: FloatArray, row4col: np.ndarray, start: int,
                   path: np.ndarray, to_column: FloatArray, row_seen: np.ndarray, column_seen: np.ndarray,
                   candidates: np.ndarray) -> tuple[int, float]:  # fmt: skip
    """The cheapest alternating path from row ``start`` to a free column over the reduced
    costs: its last column (-1 if there is none of finite cost) and its length."""
    columns = cost.shape[1]
    for k in range(columns):
        candidates[k] = columns - 1 - k  # searched from the last column to the first
        to_column[k] = np.inf
        column_seen[k] = False
    for k in range(cost.shape[0]):
        row_seen[k] = False
    left = columns
    length = 0.0
    i = start
    while True:
        row_seen[i] = True
        best, best_at = np.inf, -1
        for k in range(left):
            j = candidates[k]
            reduced = length + cost[i, j] - u[i] - v[j]
            if reduced < to_column[j]:
                path[j] = i
                to_column[j] = reduced
            if to_column[j] < best or (to_column[j] == best and row4col[j] == -1):
                best, best_at = to_column[j], k
        length = best
        if best == np.inf:
            return -1, length
        j = candidates[best_at]
        column_seen[j] = True
        left -= 1
        candidates[best_at] = candidates[left]
        if row4col[j] == -1:
            return j, length
        i = row4col[j]


@njit(cache=True, error_model="numpy")
def _solve_wide(cost: FloatArray, col4row: np.ndarray) -> int:
    """Assigns every row of ``cost`` (rows <= columns, entries >= 0) to a column into
    ``col4row``; 0, or :data:`INFEASIBLE`."""
    rows, columns = cost.shape
    u = np.zeros(rows)
    v = np.zeros(columns)
    to_column = np.empty(columns)
    path = np.full(columns, -1, dtype=np.int64)
    row4col = np.full(columns, -1, dtype=np.int64)
    row_seen = np.zeros(rows, dtype=np.bool_)
    column_seen = np.zeros(columns, dtype=np.bool_)
    candidates = np.empty(columns, dtype=np.int64)
    for r in range(rows):
        col4row[r] = -1
    for current in range(rows):
        sink, length = _shortest_path(cost, u, v, row4col, current, path, to_column, row_seen, column_seen,
                                      candidates)  # fmt: skip
        if sink < 0:
            return INFEASIBLE
        u[current] += length  # the duals moved so that every reduced cost stays >= 0
        for i in range(rows):
            if row_seen[i] and i != current:
                u[i] += length - to_column[col4row[i]]
        for j in range(columns):
            if column_seen[j]:
                v[j] -= length - to_column[j]
        j = sink  # the path flipped: each of its columns takes the row before it
        while True:
            i = path[j]
            row4col[j] = i
            j, col4row[i] = col4row[i], j
            if i == current:
                break
    return 0


@njit(cache=True, error_model="numpy")
def solve(cost: FloatArray, rows_out: np.ndarray, columns_out: np.ndarray) -> int:
    """The minimum-cost assignment of ``cost`` (n, m): ``min(n, m)`` pairs written to
    ``rows_out[:k]``, ``columns_out[:k]`` in increasing order of row, as scipy returns them.
    Returns the number of pairs, :data:`INFEASIBLE` or :data:`INVALID`."""
    n, m = cost.shape
    if n == 0 or m == 0:
        return 0
    tall = m < n
    shifted = np.empty((m, n)) if tall else np.empty((n, m))
    low = np.inf
    for i in range(n):
        for j in range(m):
            if cost[i, j] < low:
                low = cost[i, j]
    if low == np.inf:
        return INFEASIBLE  # nothing but forbidden pairs (scipy: "cost matrix is infeasible")
    for i in range(n):
        for j in range(m):
            value = cost[i, j] - low
            if value != value or value == -np.inf:
                return INVALID
            if tall:
                shifted[j, i] = value
            else:
                shifted[i, j] = value
    short = int(min(n, m))
    col4row = np.empty(short, dtype=np.int64)
    if _solve_wide(shifted, col4row) != 0:
        return INFEASIBLE
    if tall:  # the transposed problem's rows are the columns: pairs sorted by their row
        order = np.argsort(col4row, kind="mergesort")
        for k in range(short):
            rows_out[k] = col4row[order[k]]
            columns_out[k] = order[k]
    else:
        for k in range(short):
            rows_out[k] = k
            columns_out[k] = col4row[k]
    return short
