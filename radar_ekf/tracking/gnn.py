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
from dataclasses import dataclass

import numpy as np

from radar_ekf.geometry import FloatArray
from radar_ekf.tracking.logic import DIM_Z, HistoryLogic, ScoreLogic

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


@dataclass(frozen=True)
class GnnTracker:
    """What a global-nearest-neighbour tracker of a picture is given: each track's CV filter
    (``sigma_w_mps2``, the radar's ``R``), the gate (a chi-square quantile of the NIS, 3 dof),
    the detection probability and false-alarm density of its costs, its track logic (M of N,
    or the score's, whose P_D and density are these), the initiation's speed bound and the
    position uncertainty past which a track is deleted. Both engines read exactly these."""

    sigma_w_mps2: float
    R: FloatArray
    gate: float
    p_detect: float
    false_alarm_density: float  # per m rad^2 of (range, bearing, elevation)
    logic: HistoryLogic | ScoreLogic
    max_speed_mps: float
    max_tracks: int = 200  # live tracks at once; a pair past it starts none (counted)
    delete_sigma_m: float = math.inf  # sqrt(trace P_pos) past which any track is deleted

    def __post_init__(self) -> None:
        # every track's miss column must be finite (0 < P_D < 1), so an assignment always exists
        if not 0.0 < self.p_detect < 1.0:
            raise ValueError(f"expected 0 < p_detect < 1 in a tracker's costs, got {self.p_detect}")
        for name in ("false_alarm_density", "gate", "sigma_w_mps2", "max_speed_mps"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"expected {name} > 0, got {getattr(self, name)}")
        if self.max_tracks < 1:
            raise ValueError(f"expected max_tracks >= 1, got {self.max_tracks}")
        if not self.delete_sigma_m > 0.0:
            raise ValueError(f"expected delete_sigma_m > 0, got {self.delete_sigma_m}")
        if isinstance(self.logic, ScoreLogic) and (
            self.logic.p_detect != self.p_detect or self.logic.false_alarm_density != self.false_alarm_density
        ):
            raise ValueError("expected the score logic's P_D and false-alarm density to be the costs'")
