"""The fast engine's tracker of a picture of many targets: the algorithm of
filters/reference/gnn_tracker.py (global nearest neighbour, JPDA or the IMM-JPDA, two-point initiation, M-of-N
or score logic, deletion by the position's uncertainty, a CV or CT EKF or an IMM per track,
imm_cycle.py and jpda.py), compiled per run
over padded arrays, with tracking/'s decisions compiled from the very functions the reference
engine runs (the GNN costs, the initiation pairs, the history and score logics) and the EKF
steps of steps.py. A track is a row of fixed-size arrays, never a
Python object; the live tracks keep the order they were started in.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``; tracking/'s
functions compiled into it, and tracking/ among the sources whose change drops the cache)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radar_ekf.filters.base import NIS_IMPLAUSIBLE
from radar_ekf.filters.detector import FADING
from radar_ekf.filters.fast.detection_frame import cartesian, detection_covariance
from radar_ekf.filters.fast.gnn import assigned_detections, gnn_costs
from radar_ekf.filters.fast.imm_cycle import mix_and_predict_into, models_update
from radar_ekf.filters.fast.jpda import (
    imm_jpda_costs,
    imm_jpda_update,
    in_no_gate,
    jpda_update,
    jpda_weights,
    scan_score,
)
from radar_ekf.filters.fast.linalg import mix_into, quadratic3
from radar_ekf.filters.fast.marshal import imm_arrays
from radar_ekf.filters.fast.steps import (
    ct_predict,
    ct_process_noise_into,
    detector_push,
    innovation,
    predict,
    process_noise_into,
    update,
)
from radar_ekf.filters.gnn_settings import EMPTY, JPDA, GnnTracker, Tracks
from radar_ekf.filters.models import DIM_CT, DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray
from radar_ekf.tracking import initiation, logic
from radar_ekf.tracking.gnn import MISSED
from radar_ekf.tracking.logic import LOGIC_CODES, SCORE, HistoryLogic

FIRST_WIDTH = 32  # output slots first allocated (T, 32, 6); a run with more live tracks is run again wider
history_step = njit(error_model="numpy")(logic.history_step)
score_step = njit(error_model="numpy")(logic.score_step)
score_increment = njit(error_model="numpy")(logic.score_increment)
two_point_score = njit(error_model="numpy")(logic.two_point_score)
start_score = njit(error_model="numpy")(logic.start_score)
SCORE_CODE = LOGIC_CODES[SCORE]
# the score logic's numbers, in the order track_run reads them from its ``score_settings``
INITIAL, CONFIRM_AT, DELETE_AT, DROP, MISS = range(5)
initiation_pairs = njit(error_model="numpy")(initiation.initiation_pairs)


@njit(cache=True, error_model="numpy")
def track_run(t: FloatArray, scans: FloatArray, counts: np.ndarray, observer: FloatArray, R: FloatArray,
              sigma_w: float, gate: float, p_detect: float, beta: float, logic_code: int, confirm_hits: int,
              confirm_scans: int, delete_misses: int, score_settings: FloatArray, delete_sigma: float,
              max_speed: float, max_tracks: int, adapt: bool, fading: bool, window: int, threshold: float,
              q_factor: float, rho: float, turn: bool, turn_rate_noise: float, initial_turn_sigma: float,
              imm_models: FloatArray, transition: FloatArray, initial_probability: FloatArray, jpda: bool,
              log_miss: float, hit_threshold: float, max_events: int, k_best_events: int, out_ids: np.ndarray,
              out_status: np.ndarray, out_state: FloatArray,
              out_sigma: FloatArray) -> tuple[int, int, int]:  # fmt: skip
    """One run tracked into ``out_ids`` / ``out_status`` (T, W), ``out_state`` and
    ``out_sigma`` (T, W, 6; the covariance's diagonal's square roots), the first W live tracks
    of each scan; returns (the most tracks live at one scan, the pairs that started no track
    because ``max_tracks`` were live). ``logic_code`` is tracking/logic.LOGIC_CODES'; the
    history logic reads ``confirm_*`` and ``delete_misses``, the score logic
    ``score_settings`` (INITIAL, CONFIRM_AT, DELETE_AT, DROP, MISS). With ``adapt``, each
    track's NIS values go into its own detector (steps.detector_push: the sliding window of
    ``window`` values, or the fading sum with ``rho``, against ``threshold``) and its Q is
    ``q_factor`` times the base while it is declared manoeuvring. With ``turn``, each track is
    the CT model's (steps.ct_predict: omega the seventh state, its random walk
    ``turn_rate_noise``, its prior ``initial_turn_sigma`` around 0 at the start). With
    ``transition`` (M, M), M > 0, each track is an IMM (reference/track_imm.py, imm_cycle.py):
    ``imm_models`` (M, 4) each model's sigma_w, CT flag (1.0), turn-rate noise and prior omega
    variance; ``xs``, ``Ps`` then hold its combined estimate, gated and scored as an EKF's.
    With ``jpda``, every gated detection is weighed by its marginal (filters/fast/jpda.py: the
    miss's log weight ``log_miss``, a hit at ``hit_threshold``, at most ``max_events`` joint
    events a cluster enumerated, a larger one's ``k_best_events`` best; with an IMM, the
    IMM-JPDA's mixture costs and each model's own weights); the third number returned is the
    track-scans past that cap."""
    steps, width = scans.shape[0], scans.shape[1]
    models = transition.shape[0]
    turn_models = imm_models[:, 1] > 0.5
    n_x = DIM_CT if turn or turn_models.any() else DIM_X
    mxs = np.zeros((max_tracks, models, n_x))  # each IMM track's models, and their probabilities
    mPs = np.zeros((max_tracks, models, n_x, n_x))
    mus = np.zeros((max_tracks, models))
    Qs, predicted, weights = np.zeros((models, n_x, n_x)), np.zeros(models), np.zeros(models)
    mixed_x, mixed_P, log_likelihood = np.zeros((models, n_x)), np.zeros((models, n_x, n_x)), np.zeros(models)
    zero_cv = np.zeros(DIM_X)
    no_decay = np.ones(models)  # the picture's CT models are random walks (TurnModel: tau inf)
    rates_free = np.full(models, np.nan)  # ... that estimate omega
    xs = np.empty((max_tracks, n_x))
    Ps = np.empty((max_tracks, n_x, n_x))
    ident = np.empty(max_tracks, dtype=np.int64)
    status = np.empty(max_tracks, dtype=np.int64)
    hits = np.empty(max_tracks, dtype=np.int64)
    lived = np.empty(max_tracks, dtype=np.int64)
    misses = np.empty(max_tracks, dtype=np.int64)
    score = np.empty(max_tracks)
    best = np.empty(max_tracks)
    ring = np.zeros((max_tracks, max(window, 1)))  # each track's detector: its window, count and fading sum
    detector_state = np.zeros((max_tracks, 2))
    manoeuvring = np.zeros(max_tracks, dtype=np.bool_)
    q_scale = np.ones(max_tracks)
    x_prior, shift, y = np.empty(n_x), np.empty(3), np.empty(DIM_Z)
    tmp, Q, IKH = np.empty((n_x, n_x)), np.zeros((n_x, n_x)), np.zeros((n_x, n_x))
    F = np.zeros((n_x, n_x))
    H, PHT = np.zeros((DIM_Z, n_x)), np.empty((n_x, DIM_Z))
    S, SI, R_k = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    K, KR = np.empty((n_x, DIM_Z)), np.empty((n_x, DIM_Z))
    chol, scratch, zero = np.zeros((n_x, n_x)), np.empty(n_x), np.zeros(n_x)
    no_sigma = np.full(3, np.nan)
    x_new = np.empty(n_x)
    jac = np.empty((3, 3))
    previous_z = np.empty((width + 1, 3))
    previous_count = 0
    live, next_id, capped, widest, approximated = 0, 0, 0, 0, 0
    for k in range(steps):
        count = counts[k]
        z = scans[k, :count]
        if k > 0:
            dt = t[k] - t[k - 1]
            if turn:
                ct_process_noise_into(Q, dt, sigma_w, turn_rate_noise)
            else:
                process_noise_into(Q, dt, sigma_w)
            for j in range(models):
                if turn_models[j]:
                    ct_process_noise_into(Qs[j], dt, imm_models[j, 0], imm_models[j, 2])
                else:
                    process_noise_into(Qs[j], dt, imm_models[j, 0])
            for c in range(3):
                shift[c] = observer[k, c] - observer[k - 1, c]
            for i in range(live):
                if models > 0:  # mixing and the models' predictions; the combined prior
                    mix_and_predict_into(mxs[i], mPs[i], mus[i], transition, Qs, turn_models, dt, shift, predicted,
                                         weights, mixed_x, mixed_P, F, tmp, no_decay, rates_free)  # fmt: skip
                    for j in range(models):
                        mus[i, j] = predicted[j]
                    mix_into(mxs[i], mPs[i], mus[i], xs[i], Ps[i])
                    continue
                if turn:
                    ct_predict(xs[i], Ps[i], Q, q_scale[i], dt, shift, x_prior, F, tmp, 1.0)  # omega: a random walk
                else:
                    predict(xs[i], Ps[i], Q, q_scale[i], dt, shift, x_prior, tmp)
                for c in range(n_x):
                    xs[i, c] = x_prior[c]
        d2 = np.empty((live, count))
        log_det_s = np.empty(live)
        for i in range(live):
            for j in range(count):
                det = innovation(xs[i], Ps[i], z[j], R, no_sigma, 0.0, H, PHT, S, SI, R_k, y, n_x)
                d2[i, j] = quadratic3(SI, y) if det > 0.0 else np.inf
                log_det_s[i] = math.log(det) if det > 0.0 else np.inf
            if count == 0:
                log_det_s[i] = 0.0
        cost = gnn_costs(d2, log_det_s, gate, p_detect, beta)
        taken = np.full(live, MISSED, dtype=np.int64)
        marginals = np.empty((live, count + 1))
        log_ratio = np.full((live, models, count), -np.inf)
        if jpda and models > 0:  # the IMM-JPDA: each gated detection's likelihood the mixture of the models'
            imm_jpda_costs(cost, mxs, mPs, mus, live, z, count, R, no_sigma, p_detect, beta, log_ratio)
        if jpda:
            approximated += jpda_weights(cost, count, log_miss, max_events, k_best_events, marginals)
        elif assigned_detections(cost, count, taken) != 0:
            raise ValueError("the GNN assignment found no solution (a NaN cost)")
        for i in range(live):
            hit = taken[i] != MISSED
            if jpda:
                if models > 0:
                    nis = np.nan
                    failed_code = imm_jpda_update(mxs[i], mPs[i], mus[i], cost[i], marginals[i], log_ratio[i], z,
                                                  count, R, no_sigma, d2[i], turn_models)  # fmt: skip
                    mix_into(mxs[i], mPs[i], mus[i], xs[i], Ps[i])
                else:
                    failed_code, nis = jpda_update(xs[i], Ps[i], cost[i], marginals[i], z, count, R, no_sigma, d2[i],
                                                   n_x)  # fmt: skip
                if failed_code != 0:
                    status[i] = logic.DELETED
                    continue
                hit = 1.0 - marginals[i, count] >= hit_threshold
                if adapt and np.isfinite(nis):
                    _, manoeuvring[i] = detector_push(nis, ring[i], detector_state[i], window, threshold, fading, rho,
                                                      manoeuvring[i])  # fmt: skip
                    q_scale[i] = q_factor if manoeuvring[i] else 1.0
            elif hit:
                det = innovation(xs[i], Ps[i], z[taken[i]], R, no_sigma, 0.0, H, PHT, S, SI, R_k, y, n_x)
                failed = not (det > 0.0 and np.isfinite(det))
                if not failed and models > 0:
                    nis = quadratic3(SI, y)
                    failed = models_update(mxs[i], mPs[i], mus[i], z[taken[i]], R, no_sigma, turn_models,
                                           log_likelihood, x_prior, x_new, H, PHT, S, SI, R_k, y, K, KR, IKH, tmp,
                                           chol, scratch, zero, zero_cv) != 0 or not nis <= NIS_IMPLAUSIBLE  # fmt: skip
                    mix_into(mxs[i], mPs[i], mus[i], xs[i], Ps[i])
                elif not failed:
                    nis = quadratic3(SI, y)
                    failed = update(xs[i], Ps[i], x_new, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, zero,
                                    n_x) != 0 or not nis <= NIS_IMPLAUSIBLE  # fmt: skip
                    for c in range(n_x):
                        xs[i, c] = x_new[c]
                if failed:
                    status[i] = logic.DELETED
                    continue
                if adapt:
                    _, manoeuvring[i] = detector_push(nis, ring[i], detector_state[i], window, threshold, fading, rho,
                                                      manoeuvring[i])  # fmt: skip
                    q_scale[i] = q_factor if manoeuvring[i] else 1.0
            if logic_code == SCORE_CODE:
                increment = score_settings[MISS]
                if hit:
                    increment = score_increment(d2[i, taken[i]], log_det_s[i], p_detect, beta)
                if jpda:
                    increment = scan_score(cost, marginals, i, count, log_miss)
                status[i], score[i], best[i] = score_step(status[i], score[i], best[i], increment,
                                                          score_settings[CONFIRM_AT], score_settings[DELETE_AT],
                                                          score_settings[DROP])  # fmt: skip
            else:
                status[i], hits[i], lived[i], misses[i] = history_step(
                    status[i], hits[i], lived[i], misses[i], hit, confirm_hits, confirm_scans, delete_misses
                )
            if not Ps[i, 3, 3] + Ps[i, 4, 4] + Ps[i, 5, 5] <= delete_sigma * delete_sigma:
                status[i] = logic.DELETED
        kept = 0
        for i in range(live):  # the deleted tracks dropped, the others in their order
            if status[i] != logic.DELETED:
                xs[kept], Ps[kept] = xs[i], Ps[i]
                mxs[kept], mPs[kept], mus[kept] = mxs[i], mPs[i], mus[i]
                ident[kept], status[kept], hits[kept] = ident[i], status[i], hits[i]
                lived[kept], misses[kept] = lived[i], misses[i]
                score[kept], best[kept] = score[i], best[i]
                ring[kept], detector_state[kept] = ring[i], detector_state[i]
                manoeuvring[kept], q_scale[kept] = manoeuvring[i], q_scale[i]
                kept += 1
        live = kept
        free = np.ones(count, dtype=np.bool_)
        if jpda:  # tracks start from the detections in no gate
            in_no_gate(cost, count, free)
        for i in range(taken.size):
            if taken[i] != MISSED:
                free[taken[i]] = False
        free_at = np.flatnonzero(free)
        current = np.empty((free_at.size, 3))
        spread = np.empty(free_at.size)
        for b in range(free_at.size):
            spread[b] = cartesian(z[free_at[b]], R, current[b], jac)
            for c in range(3):
                current[b, c] += observer[k, c]
        leftover = np.ones(free_at.size, dtype=np.bool_)
        if k > 0 and free_at.size > 0 and previous_count > 0:
            previous = np.empty((previous_count, 3))
            previous_spread = np.empty(previous_count)
            for a in range(previous_count):
                previous_spread[a] = cartesian(previous_z[a], R, previous[a], jac)
                for c in range(3):
                    previous[a, c] += observer[k - 1, c]
            pairs = np.empty((free_at.size, 2), dtype=np.int64)
            found = initiation_pairs(previous, previous_spread, current, spread, t[k] - t[k - 1], max_speed, pairs)
            c_first, c_second = np.empty((3, 3)), np.empty((3, 3))
            r_first, r_second = np.empty(3), np.empty(3)
            for p in range(found):
                a, b = pairs[p, 0], pairs[p, 1]
                leftover[b] = False
                if live >= max_tracks:
                    capped += 1
                    continue
                dt = t[k] - t[k - 1]
                for c in range(n_x):  # a CT track's omega: 0, uncorrelated, its prior's variance
                    xs[live, c] = 0.0
                    for d in range(n_x):
                        Ps[live, c, d] = 0.0
                if turn:
                    Ps[live, DIM_X, DIM_X] = initial_turn_sigma * initial_turn_sigma
                cartesian(previous_z[a], R, r_first, jac)
                cartesian(z[free_at[b]], R, r_second, jac)
                detection_covariance(previous_z[a], R, jac, c_first)
                detection_covariance(z[free_at[b]], R, jac, c_second)
                for c in range(3):  # filters/initialise.two_point: [v, r] and its covariance
                    xs[live, c] = ((observer[k, c] + r_second[c]) - (observer[k - 1, c] + r_first[c])) / dt
                    xs[live, 3 + c] = r_second[c]
                    for d in range(3):
                        Ps[live, c, d] = (c_first[c, d] + c_second[c, d]) / dt**2
                        Ps[live, c, 3 + d] = c_second[c, d] / dt
                        Ps[live, 3 + c, d] = c_second[c, d] / dt
                        Ps[live, 3 + c, 3 + d] = c_second[c, d]
                for j in range(models):  # each model starts at the two-point estimate, omega 0
                    for c in range(n_x):
                        mxs[live, j, c] = xs[live, c]
                        for d in range(n_x):
                            mPs[live, j, c, d] = Ps[live, c, d]
                    if n_x > DIM_X:
                        mPs[live, j, DIM_X, DIM_X] = imm_models[j, 3]
                    mus[live, j] = initial_probability[j]
                if models > 0:
                    mix_into(mxs[live], mPs[live], mus[live], xs[live], Ps[live])
                ident[live] = next_id
                ring[live], detector_state[live] = 0.0, 0.0
                manoeuvring[live], q_scale[live] = False, 1.0
                status[live] = logic.CONFIRMED if confirm_hits <= logic.TWO_POINT_SCANS else logic.TENTATIVE
                hits[live], lived[live], misses[live] = logic.TWO_POINT_HITS, logic.TWO_POINT_SCANS, 0
                if logic_code == SCORE_CODE:
                    second = z[free_at[b]]
                    started = two_point_score(score_settings[INITIAL], p_detect, beta, max_speed, dt, second[0],
                                              second[2])  # fmt: skip
                    status[live], score[live], best[live] = start_score(started, score_settings[CONFIRM_AT],
                                                                        score_settings[DELETE_AT])  # fmt: skip
                    if status[live] == logic.DELETED:
                        continue  # a start the score deletes at once is no track (the reference engine's rule)
                next_id += 1
                live += 1
        previous_count = 0
        for b in range(free_at.size):
            if leftover[b]:
                previous_z[previous_count] = z[free_at[b]]
                previous_count += 1
        for i in range(min(live, out_ids.shape[1])):  # wider than the outputs: run again (the caller)
            out_ids[k, i], out_status[k, i] = ident[i], status[i]
            for c in range(DIM_X):
                out_state[k, i, c] = xs[i, c]
                out_sigma[k, i, c] = math.sqrt(Ps[i, c, c])
        widest = max(widest, live)
    return widest, capped, approximated


def track_picture_fast(t: FloatArray, scans: FloatArray, counts: np.ndarray, observer: FloatArray,
                       settings: GnnTracker) -> Tracks:  # fmt: skip
    """One run tracked: (T, K) ids and statuses (``EMPTY`` slots), (T, K, 6) states and their
    sigmas, the detections capped, and JPDA's track-scans past its cap on joint events; K the
    most tracks live at one scan, as the reference engine returns."""
    steps, width = t.size, min(settings.max_tracks, FIRST_WIDTH)
    logic_ = settings.logic
    detector = settings.detector
    adapt = detector is not None and detector.adapt
    window = detector.window if detector is not None else 1
    threshold = detector.threshold if detector is not None else math.inf
    q_factor = detector.q_factor if detector is not None else 1.0
    rho = detector.rho if detector is not None else 0.0
    fading = detector is not None and detector.kind == FADING
    turn = settings.turn
    if isinstance(logic_, HistoryLogic):
        code, history, scores = LOGIC_CODES[logic.HISTORY], logic_, np.zeros(5)
    else:
        code, history = SCORE_CODE, HistoryLogic()
        scores = np.array([logic_.initial_score, logic_.confirm_threshold, logic_.delete_threshold,
                           logic_.score_drop, logic_.miss_increment])  # fmt: skip
    imm_models, transition, initial = imm_arrays(settings.imm)
    while True:  # the outputs as wide as the most tracks live at once: tried narrow, widened if need be
        ids = np.full((steps, width), EMPTY, dtype=np.int64)
        status = np.full((steps, width), EMPTY, dtype=np.int64)
        state = np.full((steps, width, DIM_X), np.nan)
        sigma = np.full((steps, width, DIM_X), np.nan)
        widest, capped, approximated = track_run(
            np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(scans, dtype=float),
            np.ascontiguousarray(counts, dtype=np.int64), np.ascontiguousarray(observer, dtype=float),
            np.ascontiguousarray(settings.R, dtype=float), settings.sigma_w_mps2, settings.gate, settings.p_detect,
            settings.false_alarm_density, code, history.confirm_hits, history.confirm_scans, history.delete_misses,
            scores, settings.delete_sigma_m, settings.max_speed_mps, settings.max_tracks, adapt, fading, window,
            threshold, q_factor, rho, turn is not None, turn.turn_rate_noise if turn is not None else 0.0,
            turn.initial_turn_rate_sigma if turn is not None else 0.0, imm_models, transition, initial,
            settings.association == JPDA, math.log(1.0 - settings.p_detect * settings.gate_probability),
            settings.hit_threshold, settings.max_joint_events, settings.k_best_events, ids, status,
            state, sigma,
        )  # fmt: skip
        if widest <= width:
            return ids[:, :widest], status[:, :widest], state[:, :widest], sigma[:, :widest], capped, approximated
        width = widest
