"""The generalised optimal sub-pattern assignment metric (GOSPA) between a scan's true targets
and its confirmed tracks, and its three parts.

Rahmathullah, Garcia-Fernandez and Svensson, "Generalized optimal sub-pattern assignment
metric", FUSION 2017, eq. (1) and Proposition 1 with alpha = 2: for the sets X (truths) and Y
(track estimates), a base distance d (Euclidean, on 3-D position by default), a cutoff c > 0
and an order p >= 1,

    GOSPA(X, Y)^p = min over partial assignments g of
                    sum over (i, j) in g of d(x_i, y_j)^p  +  c^p / 2 (|X| + |Y| - 2 |g|)

where a partial assignment pairs each truth with at most one track and each track with at
most one truth. A pair at distance c or more is never better than leaving both unassigned (c^p
either way), so the minimum is a full rectangular assignment of the costs ``min(d, c)^p``
(scipy's ``linear_sum_assignment``, Crouse's shortest augmenting path), in which the pairs
at the cutoff count as one missed target and one false track. The three parts add up to
``GOSPA^p``:

- localisation: the sum of ``d^p`` over the assigned pairs closer than c;
- missed: ``c^p / 2`` for every truth no track is assigned to;
- false: ``c^p / 2`` for every track assigned to no truth.

The same assignment, with the same cutoff, pairs each truth with a track for every metric
that needs one (:func:`assigned_pairs`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf.geometry import FloatArray


@dataclass(frozen=True)
class GospaScan:
    """One scan's GOSPA, its parts (terms of ``gospa ** order``) and who was paired with whom."""

    gospa: float
    localisation: float
    missed: float
    false: float
    truth_of_track: np.ndarray  # (tracks,): the truth each track is assigned to, -1 for none


def distances(truths: FloatArray, tracks: FloatArray) -> FloatArray:
    """The Euclidean base distance between every truth (n, k) and every track (m, k): (n, m)."""
    difference = truths[:, None, :] - tracks[None, :, :]
    return np.asarray(np.sqrt(np.sum(difference * difference, axis=-1)), dtype=float)


def assigned_pairs(distance: FloatArray, cutoff: float, order: float) -> tuple[np.ndarray, np.ndarray]:
    """The truths and tracks (row and column indices) paired by the GOSPA assignment of the
    distances (n, m): the optimal assignment of ``min(d, c)^p`` with the pairs at the cutoff or
    beyond left out, in order of truth."""
    if distance.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(np.minimum(distance, cutoff) ** order)
    close = distance[rows, cols] < cutoff
    return rows[close].astype(np.int64), cols[close].astype(np.int64)


def gospa_scan(truths: FloatArray, tracks: FloatArray, cutoff: float, order: float = 2.0) -> GospaScan:
    """GOSPA (alpha = 2) between the truths (n, k) and the tracks (m, k) of one scan."""
    if not cutoff > 0.0 or not order >= 1.0:
        raise ValueError(f"GOSPA needs a cutoff c > 0 and an order p >= 1, got c={cutoff!r}, p={order!r}")
    distance = distances(truths, tracks)
    rows, cols = assigned_pairs(distance, cutoff, order)
    half = cutoff**order / 2.0
    localisation = float(np.sum(distance[rows, cols] ** order))
    missed = half * (truths.shape[0] - rows.size)
    false = half * (tracks.shape[0] - cols.size)
    truth_of_track = np.full(tracks.shape[0], -1, dtype=np.int64)
    truth_of_track[cols] = rows
    total = localisation + missed + false
    return GospaScan(total ** (1.0 / order), localisation, missed, false, truth_of_track)
