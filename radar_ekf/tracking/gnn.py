"""Global nearest neighbour: one assignment of a scan's detections to the tracks, the one that
maximises the scan's likelihood ratio (Blackman and Popoli 1999, sec. 6.5; Blackman 2004,
"Multiple hypothesis tracking for multiple target tracking", sec. III).

For track i with innovation covariance S_i, and detection j at normalised distance
``d2[i, j] = nu^T S_i^-1 nu`` (the bearing innovation wrapped), the cost of pairing them is
minus the detection's score increment (tracking/logic.py), and the cost of track i taking no
detection is minus the miss's:

    cost[i, j]       = -(ln(P_D / ((2 pi)^(M/2) beta_FA sqrt|S_i|)) - d2[i, j] / 2)   if d2 <= gate
                     = +inf (forbidden)                                               otherwise
    cost[i, M_d + i] = -ln(1 - P_D)          (track i's own "not detected" column; +inf for others)

so an assignment that minimises the sum over tracks maximises the scan's log-likelihood ratio
of "these detections are these targets' and the rest false alarms" against "all false
alarms". Every track has its own miss column, so a complete assignment always exists and the
only ties are of equal likelihoods (measure zero for real detections). The detections no track
takes start tentative tracks.

The reference engine solves it with scipy's ``linear_sum_assignment``; the fast engine with
filters/fast/assignment.py, which gives the same pairs; both build the costs here."""

from __future__ import annotations

import math

import numpy as np

from radar_ekf.geometry import FloatArray
from radar_ekf.tracking.logic import DIM_Z

MISSED = -1  # a track that takes no detection this scan


def gnn_costs(d2: FloatArray, log_det_s: FloatArray, gate: float, p_detect: float,
              false_alarm_density: float) -> FloatArray:  # fmt: skip
    """The cost matrix (tracks, detections + tracks) of the module docstring, from each
    track-detection pair's NIS ``d2`` (tracks, detections) and each track's ``ln |S|``.
    Loops and scalars only, the increment written out as tracking/logic.score_increment has
    it: the fast engine compiles this very function."""
    tracks, detections = d2.shape
    cost = np.full((tracks, detections + tracks), np.inf)
    base = math.log(p_detect / false_alarm_density) - 0.5 * DIM_Z * math.log(2.0 * math.pi)
    for i in range(tracks):
        for j in range(detections):
            if d2[i, j] <= gate:
                cost[i, j] = -(base - 0.5 * log_det_s[i] - 0.5 * d2[i, j])
        cost[i, detections + i] = -math.log(1.0 - p_detect)
    return cost


def assigned_detections(cost: FloatArray, detections: int) -> np.ndarray:
    """The detection each track takes (tracks,), :data:`MISSED` for its miss column, from the
    reference engine's assignment (scipy's ``linear_sum_assignment``)."""
    taken = np.full(cost.shape[0], MISSED, dtype=np.int64)
    if cost.shape[0] == 0:
        return taken
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(cost)
    real = cols < detections
    taken[rows[real]] = cols[real]
    return taken


def unassigned(taken: np.ndarray, detections: int) -> np.ndarray:
    """The detections (indices, in the scan's order of range) no track took: where tracks start."""
    free = np.ones(detections, dtype=bool)
    free[taken[taken != MISSED]] = False
    return np.flatnonzero(free)
