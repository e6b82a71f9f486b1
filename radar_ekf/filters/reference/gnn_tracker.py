"""The reference engine's tracker of a picture of many targets: global nearest neighbour (or
JPDA, tracking/jpda.py: every gated detection weighed by its marginal, a PDA update per track;
with an IMM per track the IMM-JPDA, each gated detection's likelihood the mixture of the models')
over one filterpy EKF per track (the CV model of MODEL.md, or its CT model with omega in the
state: reference/ekf.py's TurningEKF; our HJacobian/Hx and wrapped residual; or an IMM of them,
track_imm.py),
started by two-point initiation and confirmed and deleted by its track logic (M of N, or the
score's sequential test; tracking/logic.py), or deleted when its position's uncertainty passes
the stated size.

Per scan k, for one run (tracking/ holds every decision, so the fast engine can make the same):

1. each live track predicted over ``dt`` with the observer's displacement ``u = o(k) - o(k-1)``,
   its Q scaled by its own Q policy (filters/detector.py on the track's NIS values: the factor
   its last decision set, 1 for a fixed Q and for a new track);
2. its innovation covariance ``S = H P H^T + R`` and every detection's NIS against it
   (the bearing innovation wrapped); the GNN costs and their assignment (tracking/gnn.py);
3. a track that took a detection is updated with it (Joseph form, filterpy's) and its NIS
   pushed into its detector; a track whose update fails (update.py's checks) is deleted; each
   track's logic moves (tracking/logic.py:
   a hit or a miss, and for the score the detection's NIS and ``ln |S|``), then a track whose
   ``sqrt(trace P_pos)`` passes ``delete_sigma_m`` is deleted;
4. the detections no track took pair with the previous scan's leftovers into new tentative
   tracks (tracking/initiation.py), their state the two-point estimate (filters/initialise.py).

Each scan's live tracks are written in the order they were started (metrics follow their ids); the tracker is
never given the detections' labels."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from radar_ekf.filters.base import NIS_IMPLAUSIBLE
from radar_ekf.filters.detector import FadingMemoryChi2Detector, SlidingChi2Detector, make_detector
from radar_ekf.filters.gnn_settings import JPDA, GnnTracker, padded_tracks
from radar_ekf.filters.initialise import detection_positions, two_point
from radar_ekf.filters.models import (
    DIM_X,
    measurement_function,
    measurement_jacobian,
    measurement_residual,
)
from radar_ekf.filters.reference.association import innovations_of, weighted_update
from radar_ekf.filters.reference.ekf import base_process_noise, make_ekf, set_transition
from radar_ekf.filters.reference.track_imm import TrackImm, process_noises
from radar_ekf.filters.reference.update import update_with
from radar_ekf.geometry import FloatArray
from radar_ekf.tracking.gnn import MISSED, assigned_detections, gnn_costs, unassigned
from radar_ekf.tracking.initiation import initiation_pairs
from radar_ekf.tracking.jpda import (
    in_no_gate,
    jpda_marginals,
    mixture_costs,
    mode_conditioned,
    scan_score,
)
from radar_ekf.tracking.logic import (
    CONFIRMED,
    DELETED,
    HistoryLogic,
    ScoreLogic,
    history_step,
    score_increment,
    score_step,
    start_score,
    start_two_point,
    two_point_score,
)


@dataclass
class _Track:
    ident: int
    ekf: ExtendedKalmanFilter | None  # its EKF, or None for an IMM track
    status: int
    hits: int = 0  # the history logic's bits, scans lived and misses in a row
    scans: int = 0
    misses: int = 0
    score: float = 0.0  # the score logic's score and best score
    best: float = 0.0
    detector: SlidingChi2Detector | FadingMemoryChi2Detector | None = None  # its Q policy's
    q_scale: float = 1.0
    imm: TrackImm | None = None  # its models, with an IMM per track (track_imm.py)

    def estimate(self) -> tuple[FloatArray, FloatArray]:
        """The track's estimate (the combined one of an IMM), in its filter's states."""
        if self.imm is not None:
            return self.imm.estimate()
        assert self.ekf is not None
        return self.ekf.x[:, 0], self.ekf.P


@dataclass(frozen=True)
class PictureTracks:
    """One run's tracks, scan by scan: (T, K) ids and statuses (``EMPTY`` slots), (T, K, 6)
    states ``[v, r]`` (r relative to the observer the tracker was given) and the square roots
    of their covariances' diagonals, and how many pairs of detections started no track because
    ``max_tracks`` were live (``capped``). The engines make the same decisions up to floating
    point (a NIS exactly at the gate could differ)."""

    track_id: np.ndarray
    status: np.ndarray
    state: FloatArray
    sigma: FloatArray
    capped: int
    approximated: int = 0  # JPDA: track-scans whose cluster passed the cap, given its k best events

    def confirmed_positions(self, observer: FloatArray) -> FloatArray:
        """The confirmed tracks' absolute positions (T, K, 3), NaN elsewhere."""
        out = self.state[..., 3:] + observer[:, None, :]
        out[self.status != CONFIRMED] = np.nan
        return np.asarray(out)


def track_picture(t: FloatArray, scans: FloatArray, counts: np.ndarray, observer: FloatArray,
                  settings: GnnTracker) -> PictureTracks:  # fmt: skip
    """One run's scans (T, M, 3 with their counts (T,)) from ``observer`` (T, 3) tracked."""
    logic, R = settings.logic, settings.R
    live: list[_Track] = []
    records: list[list[tuple[int, int, FloatArray, FloatArray]]] = []
    previous = np.zeros((0, 3))
    previous_z = np.zeros((0, 3))
    next_id, capped, approximated = 0, 0, 0
    for k in range(t.size):
        z = scans[k, : int(counts[k])]
        if k > 0:
            dt = float(t[k] - t[k - 1])
            Q = base_process_noise(dt, settings.sigma_w_mps2, settings.turn)
            q_models = process_noises(settings.imm, dt) if settings.imm is not None else []
            u = (observer[k] - observer[k - 1]).reshape(3, 1)
            for track in live:
                if track.imm is not None:
                    track.imm.predict(dt, u, q_models)
                    continue
                assert track.ekf is not None
                set_transition(track.ekf, dt, settings.turn)  # Phi(dt), or the CT Jacobian at the track's state
                track.ekf.Q = track.q_scale * Q
                track.ekf.predict(u=u)
        d2 = np.empty((len(live), z.shape[0]))
        log_det_s = np.empty(len(live))
        for i, track in enumerate(live):
            x, P = track.estimate()  # a CT track's omega does not enter h, so H P H^T is that of [v, r]
            x = x[:DIM_X]
            H = measurement_jacobian(x)
            S = H @ P[:DIM_X, :DIM_X] @ H.T + R
            log_det_s[i] = float(np.linalg.slogdet(S)[1])
            predicted = measurement_function(x)
            for j in range(z.shape[0]):
                nu = measurement_residual(z[j], predicted)
                d2[i, j] = float(nu @ np.linalg.solve(S, nu))
        cost = gnn_costs(d2, log_det_s, settings.gate, settings.p_detect, settings.false_alarm_density)
        jpda = settings.association == JPDA
        taken = np.full(len(live), MISSED, dtype=np.int64)
        log_ratio = _imm_jpda_costs(live, cost, z, settings) if jpda and settings.imm is not None else None
        if jpda:  # every gated detection weighed; tracks start from those in no gate
            beta, over = jpda_weights(cost, z.shape[0], settings)
            approximated += over
            ungated = np.empty(z.shape[0], dtype=bool)
            in_no_gate(cost, z.shape[0], ungated)
            free = np.flatnonzero(ungated)
        else:
            taken = assigned_detections(cost, z.shape[0])
            free = unassigned(taken, z.shape[0])
        for i, track in enumerate(live):
            hit = taken[i] != MISSED
            if jpda:
                failed, hit = _jpda_update(track, i, cost, beta, d2, z, settings, log_ratio)
                if failed != 0:
                    track.status = DELETED
                    continue
            elif hit and track.imm is not None:  # every model updated; the NIS is the combined prior's
                failed = track.imm.update(z[taken[i]], R)
                if failed != 0 or not d2[i, taken[i]] <= NIS_IMPLAUSIBLE:
                    track.status = DELETED
                    continue
            elif hit:
                assert track.ekf is not None
                failed, nis = update_with(track.ekf, z[taken[i]], R)
                if failed != 0:
                    track.status = DELETED  # a failed update ends the track, never the run
                    continue
                if track.detector is not None:
                    track.q_scale = track.detector.q_scale_after(track.detector.push(nis)[1])
            if isinstance(logic, HistoryLogic):
                track.status, track.hits, track.scans, track.misses = history_step(
                    track.status, track.hits, track.scans, track.misses, hit,
                    logic.confirm_hits, logic.confirm_scans, logic.delete_misses,
                )  # fmt: skip
            else:
                increment = (score_increment(d2[i, taken[i]], log_det_s[i], logic.p_detect, logic.false_alarm_density)
                             if hit else logic.miss_increment)  # fmt: skip
                if jpda:
                    increment = scan_score(cost, beta, i, z.shape[0],
                                           math.log(1.0 - settings.p_detect * settings.gate_probability))  # fmt: skip
                track.status, track.score, track.best = score_step(
                    track.status, track.score, track.best, increment,
                    logic.confirm_threshold, logic.delete_threshold, logic.score_drop,
                )  # fmt: skip
            if not np.trace(track.estimate()[1][3:DIM_X, 3:DIM_X]) <= settings.delete_sigma_m**2:
                track.status = DELETED  # too uncertain to be worth a track (tracking/logic.py)
        live = [track for track in live if track.status != DELETED]
        current, spread = detection_positions(z[free], observer[k], R)
        leftover = np.ones(free.size, dtype=bool)
        if k > 0 and free.size and previous.shape[0]:
            prev_positions, prev_spread = detection_positions(previous_z, observer[k - 1], R)
            pairs = np.empty((free.size, 2), dtype=np.int64)
            found = initiation_pairs(prev_positions, prev_spread, current, spread, float(t[k] - t[k - 1]),
                                     settings.max_speed_mps, pairs)  # fmt: skip
            for a, b in pairs[:found]:
                leftover[b] = False
                if len(live) >= settings.max_tracks:
                    capped += 1
                    continue
                two = np.stack((previous_z[a], z[free[b]]))[None]
                obs = np.stack((observer[k - 1], observer[k]))
                start = two_point(np.array([t[k - 1], t[k]]), two, obs, R)
                started = _started(next_id, start.x0[0], start.P0[0], logic, settings, float(t[k] - t[k - 1]),
                                   z[free[b]])  # fmt: skip
                if started.status != DELETED:  # a start the score deletes at once is no track
                    live.append(started)
                    next_id += 1
        previous = current[leftover]
        previous_z = z[free[leftover]]
        estimates = [track.estimate() for track in live]
        records.append([(track.ident, track.status, x[:DIM_X].copy(), np.sqrt(np.diag(P)[:DIM_X]))
                        for track, (x, P) in zip(live, estimates, strict=True)])  # fmt: skip
    return PictureTracks(*padded_tracks(records), capped, approximated)


def jpda_weights(cost: FloatArray, detections: int, settings: GnnTracker) -> tuple[FloatArray, int]:
    """JPDA's marginals (tracks, detections + 1) of tracking/jpda.py, a cluster past the cap
    given those of its ``k_best_events`` most probable joint events (Murty's ranking over
    scipy's assignments); and the tracks so given."""
    tracks = cost.shape[0]
    beta = np.empty((tracks, detections + 1))
    over = np.empty(tracks, dtype=bool)
    log_miss = math.log(1.0 - settings.p_detect * settings.gate_probability)
    jpda_marginals(cost, detections, log_miss, settings.max_joint_events, settings.k_best_events, beta, over)
    return beta, int(over.sum())


def _imm_jpda_costs(live: list[_Track], cost: FloatArray, z: FloatArray, settings: GnnTracker) -> FloatArray:
    """The IMM-JPDA's costs in place (tracking/jpda.mixture_costs: each gated detection's
    likelihood the mixture of the track's models') and its ``log_ratio`` (tracks, models, m)."""
    assert settings.imm is not None
    count, models = z.shape[0], settings.imm.models
    log_normal = np.zeros((len(live), models, count))
    predicted = np.zeros((len(live), models))
    for i, track in enumerate(live):
        assert track.imm is not None
        predicted[i] = track.imm.mu
        inside = np.flatnonzero(np.isfinite(cost[i, :count]))
        if inside.size:
            log_normal[i][:, inside] = track.imm.log_normals(z[inside], settings.R)
    log_ratio = np.full((len(live), models, count), -np.inf)
    mixture_costs(cost, log_normal, predicted, count, settings.p_detect, settings.false_alarm_density, log_ratio)
    return log_ratio


def _jpda_update(track: _Track, i: int, cost: FloatArray, beta: FloatArray, d2: FloatArray, z: FloatArray,
                 settings: GnnTracker, log_ratio: FloatArray | None) -> tuple[int, bool]:  # fmt: skip
    """Track i's PDA update with its gated detections weighed by their marginals (0 or a
    FAILED_* code), and whether it scores a hit: its association probability at least
    ``hit_threshold``. Its Q policy is pushed the nearest gated detection's NIS. An IMM track
    (the IMM-JPDA) updates each model with its own weights and takes the posterior mode
    probabilities of tracking/jpda.mode_conditioned."""
    count = z.shape[0]
    inside = np.flatnonzero(np.isfinite(cost[i, :count]))
    if inside.size == 0:
        return 0, False
    hit = bool(1.0 - beta[i, count] >= settings.hit_threshold)
    if track.imm is not None:
        assert log_ratio is not None
        models = track.imm.mu.size
        mu, model_beta = np.empty(models), np.empty((models, count + 1))
        mode_conditioned(cost[i], beta[i], log_ratio[i], track.imm.mu, count, mu, model_beta)
        return track.imm.weighted_update(z[inside], model_beta[:, np.append(inside, count)], mu, settings.R), hit
    ekf = track.ekf
    assert ekf is not None
    failed = weighted_update(ekf, innovations_of(ekf.x, ekf.P, z[inside], settings.R), float(beta[i, count]),
                             beta[i, inside], settings.R)  # fmt: skip
    if failed == 0 and track.detector is not None:
        track.q_scale = track.detector.q_scale_after(track.detector.push(float(d2[i, inside].min()))[1])
    return failed, hit


def _started(ident: int, x0: FloatArray, P0: FloatArray, logic: HistoryLogic | ScoreLogic, settings: GnnTracker,
             dt: float, second: FloatArray) -> _Track:  # fmt: skip
    """A track started on two detections (their estimate ``x0``, ``P0``), ``second`` (range,
    bearing, elevation) the newer: its filter (an EKF, or an IMM whose models all start there)
    and its logic's start (tracking/logic.py)."""
    detector = make_detector(settings.detector) if settings.detector is not None else None
    imm = None if settings.imm is None else TrackImm(settings.imm, x0, P0, settings.R)
    ekf = make_ekf(x0, P0, settings.R, settings.turn) if imm is None else None
    if isinstance(logic, HistoryLogic):
        status, hits, scans, misses = start_two_point(logic.confirm_hits)
        return _Track(ident, ekf, status, hits, scans, misses, detector=detector, imm=imm)
    score = two_point_score(logic.initial_score, logic.p_detect, logic.false_alarm_density, settings.max_speed_mps,
                            dt, float(second[0]), float(second[2]))  # fmt: skip
    status, score, best = start_score(score, logic.confirm_threshold, logic.delete_threshold)
    return _Track(ident, ekf, status, score=score, best=best, detector=detector, imm=imm)
