"""What a tracker of a picture of many targets is given, read alike by both engines
(filters/reference/gnn_tracker.py, filters/fast/gnn_tracker.py), as filters/base.FilterSetup is
for one target: each track's filter (an EKF and its Q policy, or an IMM), the gate, the GNN costs' P_D and false-alarm
density (tracking/gnn.py), the track logic (tracking/logic.py), the initiation's speed bound,
the cap on live tracks and the position sigma that deletes a track."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radar_ekf.filters.base import ImmSettings, TurnModel
from radar_ekf.filters.detector import DetectorSettings
from radar_ekf.filters.models import DIM_X
from radar_ekf.geometry import FloatArray
from radar_ekf.tracking.logic import HistoryLogic, ScoreLogic

GNN, JPDA, MHT = "gnn", "jpda", "mht"
EMPTY = -1  # a slot of the padded track arrays that holds no track
# one run's tracks as both engines' trackers give them: (T, K) ids and statuses, (T, K, 6)
# states and sigmas, the pairs that started no track (the cap), JPDA's track-scans past its cap
Tracks = tuple[np.ndarray, np.ndarray, FloatArray, FloatArray, int, int]


@dataclass(frozen=True)
class GnnTracker:
    """What a tracker of a picture is given, global nearest neighbour, JPDA or the MHT
    (``association``; the MHT's pruning: ``n_scan``, ``max_branches``, ``k_best``):
    each track's filter (``sigma_w_mps2``, the radar's ``R``, and its manoeuvre detector and Q
    policy, filters/detector.py, run on the track's own NIS values; or an IMM), the gate (a
    chi-square quantile of the NIS, 3 dof, of probability ``gate_probability``),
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
    detector: DetectorSettings | None = None  # each track's Q policy; None: Q fixed
    turn: TurnModel | None = None  # each track's CT model (omega in the state); None: CV
    imm: ImmSettings | None = None  # each track an IMM of these models (sigma_w, detector and turn unused)
    association: str = GNN  # GNN: one assignment a scan; JPDA: every gated detection weighed (tracking/jpda.py)
    gate_probability: float = 0.999  # P_G of ``gate``: JPDA's miss weight 1 - P_D P_G
    hit_threshold: float = 0.2  # JPDA: a track whose association probability reaches it scores a hit
    max_joint_events: int = 10_000  # JPDA: a cluster of more joint events gets the marginals of its k best
    k_best_events: int = 100  # JPDA: those k, ranked by Murty's algorithm (tracking/jpda.k_best_marginals)
    n_scan: int = 3  # MHT: decisions older than this many scans are made final (tracking/mht.py)
    max_branches: int = 3  # MHT: leaves a track keeps at most (MATLAB trackerTOMHT's default)
    k_best: int = 5  # MHT: global hypotheses of a cluster whose leaves the cap keeps first
    max_search_nodes: int = 100_000  # MHT: a cluster's branch and bound stops here (counted)
    death_probability: float = 1e-3  # MHT: each scan's probability that a target leaves (its ended leaves)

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
        if self.imm is not None and (self.turn is not None or (self.detector is not None and self.detector.adapt)):
            raise ValueError("expected an IMM per track without a CT model or a Q policy beside it")
        if self.association not in (GNN, JPDA, MHT):
            raise ValueError(f"expected association {GNN}, {JPDA} or {MHT}, got {self.association!r}")
        if self.association == MHT and (not isinstance(self.logic, ScoreLogic)
                                        or (self.detector is not None and self.detector.adapt)):  # fmt: skip
            raise ValueError("expected the MHT with the score logic and an EKF of fixed Q (or an IMM) per hypothesis")
        if min(self.n_scan, self.max_branches, self.k_best, self.max_search_nodes) < 1:
            raise ValueError("expected n_scan, max_branches, k_best and max_search_nodes >= 1")
        if not 0.0 < self.death_probability < 1.0:
            raise ValueError(f"expected 0 < death_probability < 1, got {self.death_probability}")
        if not 0.0 < self.gate_probability < 1.0 or not 0.0 < self.hit_threshold <= 1.0 or self.max_joint_events < 1:
            raise ValueError("expected 0 < gate_probability < 1, 0 < hit_threshold <= 1 and max_joint_events >= 1")
        if self.k_best_events < 1:
            raise ValueError(f"expected k_best_events >= 1, got {self.k_best_events}")
        if isinstance(self.logic, ScoreLogic) and (
            self.logic.p_detect != self.p_detect or self.logic.false_alarm_density != self.false_alarm_density
        ):
            raise ValueError("expected the score logic's P_D and false-alarm density to be the costs'")


def padded_tracks(records: list[list[tuple[int, int, FloatArray, FloatArray]]],
            ) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:  # fmt: skip
    """Each scan's live tracks ``(id, status, x, sigma)`` as both engines' trackers return them:
    padded (T, K) ids and statuses (``EMPTY`` slots) and (T, K, 6) states and sigmas."""
    width = max((len(r) for r in records), default=0)
    ids = np.full((len(records), width), EMPTY, dtype=np.int64)
    status = np.full((len(records), width), EMPTY, dtype=np.int64)
    state = np.full((len(records), width, DIM_X), np.nan)
    sigma = np.full((len(records), width, DIM_X), np.nan)
    for k, record in enumerate(records):
        for slot, (ident, stat, x, s) in enumerate(record):
            ids[k, slot], status[k, slot], state[k, slot], sigma[k, slot] = ident, stat, x, s
    return ids, status, state, sigma
