"""The fast engine's EKF: the reference EKF's algorithm compiled with numba, over many runs at once.

Identical algorithm to :mod:`radar_ekf.filters.reference.ekf` (same initial estimate, same
predict ``x = F x + B u``, ``P = F P F^T + q_scale Q``, same update ``K = P H^T S^-1``, Joseph
form, same NIS window summed oldest to newest, same Q policy); only the order of
floating-point operations differs (hand-written small-matrix loops, a cofactor 3x3 inverse
where filterpy uses LU), so states agree to ~1e-10 m and the detector's decisions
are the same (tests/unit/filters/test_engines.py checks both). Runs are independent: threads
(marshal.run_in_threads) spread them over the cores, and a run's numbers do not depend on the
others in the batch.

numba is a dependency for this reason alone: filterpy costs ~40 us per run-step in Python;
this kernel costs well under 1 us, which is what makes thousands of Monte Carlo runs and
sweeps interactive (benchmarks/engine_speed.py prints the figures).

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from radar_ekf.filters.base import (
    FAILED_NIS,
    FAILED_NON_FINITE,
    FAILED_SINGULAR_S,
    NEAREST_NEIGHBOUR,
    NIS_IMPLAUSIBLE,
    BatchTrack,
    FilterSetup,
)
from radar_ekf.filters.detector import FADING
from radar_ekf.filters.fast.association import gate_scan, nearest, pda_covariance, pda_innovation, scan_buffers
from radar_ekf.filters.fast.linalg import copy_block, mahalanobis, quadratic3
from radar_ekf.filters.fast.marshal import association_inputs, kernel_inputs, motion_inputs, run_in_threads, size_marker
from radar_ekf.filters.fast.steps import (
    constrain_estimate,
    ct_predict,
    ct_process_noise_into,
    detector_push,
    innovation,
    predict,
    process_noise_into,
    restart_estimate,
    turn_rate_decay,
    update,
)
from radar_ekf.filters.models import DIM_CT, DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray


@njit(cache=True, error_model="numpy")
def _filter_one_run(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    truth: FloatArray,
    start: int,
    x0: FloatArray,
    P0: FloatArray,
    R: FloatArray,
    sigma_rows: FloatArray,
    observer_sigma: float,
    sigma_w: float,
    motion: FloatArray,
    window: int,
    threshold: float,
    q_factor: float,
    adapt: bool,
    fading: bool,
    rho: float,
    x_out: FloatArray,
    P_out: FloatArray,
    store_covariance: bool,
    nis_out: FloatArray,
    window_out: FloatArray,
    flag_out: np.ndarray,
    q_out: FloatArray,
    nees_out: FloatArray,
    state_marker: tuple[int, ...],
    clutter: FloatArray,
    clutter_count: np.ndarray,
    association: FloatArray,
) -> tuple[int, int]:
    """Filter one run in place into the ``*_out`` rows; return the first sample where the
    filter failed and why (a ``FAILED_*`` code of filters.base), or (-1, 0).

    ``sigma_rows`` is (T, 3) or (1, 3): the update's sigmas (m, rad, rad), NaN = ``R``'s. A row
    of ``z`` with a NaN is a missed detection: predict only; the window, the decision and the Q
    scale carry over (as in the reference engine). ``fading``: the detector is the
    fading-memory sum ``D = rho D + eps`` (detector.FadingMemoryChi2Detector), decided once
    ``window`` values are in; otherwise the sliding window of the last ``window`` values.
    ``n_x`` = 7: the CT model (x0 and P0 hold its seven states); the track holds the first six.
    ``motion`` = [sigma_omega, tau, max |omega|, max |v|, fixed omega, restart after, omega's prior
    variance, max |vz|] (marshal.motion_inputs; TurnModel, FilterSetup): the turn rate's noise and
    relaxation, the bounds every updated estimate is projected onto (steps.constrain_estimate),
    and the gap after which a detection restarts the track instead of updating it
    (steps.restart_estimate; without an association only): no NIS there, the detector's window
    and decision carry over, as at a missed scan.
    ``association`` = [method, gamma, P_G, P_D, lambda] (filters.base.AssociationSettings; method
    0: none, the scan's measurement is ``z[k]``); with one, scan k is ``z[k]`` (when detected) and
    ``clutter[k, :clutter_count[k]]``, and a scan with none in the gate is a missed one."""
    n_x, n_z = len(state_marker), DIM_Z  # n_x: a compile-time constant (marshal.size_marker)
    turn = n_x == DIM_CT
    x = x0.copy()
    P = P0.copy()
    Q = np.zeros((n_x, n_x))
    tmp = np.zeros((n_x, n_x))
    H = np.zeros((n_z, n_x))
    PHT = np.zeros((n_x, n_z))
    S = np.zeros((n_z, n_z))
    SI = np.zeros((n_z, n_z))
    K = np.zeros((n_x, n_z))
    KR = np.zeros((n_x, n_z))
    IKH = np.zeros((n_x, n_x))
    y = np.zeros(n_z)
    x_prior = np.zeros(n_x)
    F = np.zeros((n_x, n_x))
    error = np.zeros(DIM_X)  # NEES over the six MODEL.md states (mahalanobis reads P's leading block)
    chol = np.zeros((n_x, n_x))
    scratch = np.zeros(n_x)
    zero = np.zeros(n_x)  # e^T P^-1 e with e = 0 only tests the factorisation
    shift = np.zeros(3)
    ring = np.zeros(window)
    R_k = np.zeros((n_z, n_z))
    state = np.zeros(2)  # detector: [count of decided NIS values, fading-memory sum]
    q_scale = 1.0
    manoeuvring = False
    cached_dt = np.nan
    decay = 1.0
    turn_rate_noise, time_constant, max_turn_rate, max_speed = motion[0], motion[1], motion[2], motion[3]
    restart_after, omega_variance, max_climb = motion[5], motion[6], motion[7]
    last_update = t[start]  # the time of the last update (or start, or restart)
    settings, buffers = scan_buffers(association, clutter.shape[1] + 1, n_x)
    method, gate, gate_probability, p_detect, density = settings
    ys, d2s, index, _, h, half_width, spread, KS, P_prior = buffers
    for k in range(start + 1, t.size):
        dt = t[k] - t[k - 1]
        if dt != cached_dt:
            cached_dt = dt
            if turn:
                ct_process_noise_into(Q, dt, sigma_w, turn_rate_noise)
                decay = turn_rate_decay(dt, time_constant)
            else:
                process_noise_into(Q, dt, sigma_w)
        for i in range(3):
            shift[i] = observer[k, i] - observer[k - 1, i]
        if turn:
            ct_predict(x, P, Q, q_scale, dt, shift, x_prior, F, tmp, decay)
        else:
            predict(x, P, Q, q_scale, dt, shift, x_prior, tmp)
        q_out[k] = q_scale
        detected = np.isfinite(z[k, 0]) and np.isfinite(z[k, 1]) and np.isfinite(z[k, 2])
        kept = 0
        row = k if sigma_rows.shape[0] > 1 else 0
        if method != 0 and (detected or clutter_count[k] > 0):
            det = innovation(x_prior, P, z[k], R, sigma_rows[row], observer_sigma, H, PHT, S, SI, R_k, y, n_x)
            if not (det > 0.0 and np.isfinite(det)):
                return k, FAILED_SINGULAR_S
            kept = gate_scan(x_prior, z[k], clutter[k], clutter_count[k], S, SI, gate, h, half_width, ys, d2s, index)
        restart = method == 0 and detected and t[k] - last_update >= restart_after
        if (method == 0 and not detected) or (method != 0 and kept == 0) or restart:
            # Missed detection (or none in the gate): the prior is the estimate; no NIS, no new
            # decision. After a gap of restart_after: the track restarts at the detection.
            for i in range(n_x):
                x[i] = x_prior[i]
            if restart:
                restart_estimate(x, P, z[k], R, sigma_rows[row], observer_sigma, max_speed, max_climb, omega_variance)
                last_update = t[k]
            for i in range(n_x):
                if not np.isfinite(x[i]):
                    return k, FAILED_NON_FINITE
            for i in range(DIM_X):
                error[i] = x[i] - truth[k, i]
                x_out[k, i] = x[i]
            nees_out[k] = mahalanobis(P, error, chol, scratch)
            if store_covariance:
                copy_block(P, P_out[k])
            flag_out[k] = manoeuvring
            continue
        if method == 0:
            det = innovation(x_prior, P, z[k], R, sigma_rows[row], observer_sigma, H, PHT, S, SI, R_k, y, n_x)
            if not (det > 0.0 and np.isfinite(det)):
                return k, FAILED_SINGULAR_S
            status = update(x_prior, P, x, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, zero, n_x)
            if status != 0:
                return k, status
            nis = quadratic3(SI, y)
        else:
            best = nearest(d2s, kept)
            nis = d2s[best]
            if method == NEAREST_NEIGHBOUR:
                for i in range(n_z):
                    y[i] = ys[best, i]
                status = update(x_prior, P, x, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, zero, n_x)
                if status != 0:
                    return k, status
            else:
                beta_0, _ = pda_innovation(ys, d2s, kept, det, gate, gate_probability, p_detect, density, y, spread)
                for i in range(n_x):
                    for j in range(n_x):
                        P_prior[i, j] = P[i, j]
                status = update(x_prior, P, x, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, zero, n_x)
                if status != 0:
                    return k, status
                pda_covariance(P, P_prior, K, spread, beta_0, KS, n_x)
        if not nis <= NIS_IMPLAUSIBLE:
            return k, FAILED_NIS
        last_update = t[k]
        constrain_estimate(x, P, max_speed, max_turn_rate, max_climb)  # updated: held to the bounds
        window_sum, manoeuvring = detector_push(nis, ring, state, window, threshold, fading, rho, manoeuvring)
        for i in range(DIM_X):
            error[i] = x[i] - truth[k, i]
            x_out[k, i] = x[i]
        nees_out[k] = mahalanobis(P, error, chol, scratch)
        if store_covariance:
            copy_block(P, P_out[k])
        nis_out[k] = nis
        window_out[k] = window_sum
        flag_out[k] = manoeuvring
        q_scale = q_factor if (manoeuvring and adapt) else 1.0
    return -1, 0


@njit(cache=True, nogil=True, error_model="numpy")
def _filter_runs(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    truth: FloatArray,
    start: np.ndarray,
    x0: FloatArray,
    P0: FloatArray,
    R: FloatArray,
    sigma_rows: FloatArray,
    observer_sigma: float,
    sigma_w: float,
    motion: FloatArray,
    window: int,
    threshold: float,
    q_factor: float,
    adapt: bool,
    fading: bool,
    rho: float,
    x_out: FloatArray,
    P_out: FloatArray,
    nis_out: FloatArray,
    window_out: FloatArray,
    flag_out: np.ndarray,
    q_out: FloatArray,
    nees_out: FloatArray,
    failed_at: np.ndarray,
    failed_reason: np.ndarray,
    state_marker: tuple[int, ...],
    clutter: FloatArray,
    clutter_count: np.ndarray,
    association: FloatArray,
    first: int,
    last: int,
) -> None:
    """Runs ``first`` to ``last - 1``, one after the other (run_in_threads shares them out), of
    a filter of ``n_x`` states (6: CV, 7: CT), one compiled kernel for each (marshal.size_marker)."""
    stored = P_out.shape[0]
    for n in range(first, last):
        keep = n < stored
        slot = np.int64(n) if keep else np.int64(0)  # runs past `stored` write no covariance
        # observer and sigma_rows are (N, ...) or (1, ...): shared by all runs.
        own = np.int64(n) if observer.shape[0] > 1 else np.int64(0)
        rows = np.int64(n) if sigma_rows.shape[0] > 1 else np.int64(0)
        scans = np.int64(n) if clutter.shape[0] > 1 else np.int64(0)  # (1, 1, 0, 3): no clutter
        failed_at[n], failed_reason[n] = _filter_one_run(
            t, z[n], observer[own], truth[n], start[n], x0[n], P0[n], R, sigma_rows[rows], observer_sigma, sigma_w,
            motion, window, threshold, q_factor, adapt, fading, rho,
            x_out[n], P_out[slot], keep, nis_out[n], window_out[n], flag_out[n], q_out[n], nees_out[n], state_marker,
            clutter[scans], clutter_count[scans], association,
        )  # fmt: skip


BATCH_KERNEL = _filter_runs  # the kernel a batch runs (kernel_cached reads its cache)


def run_fast_ekf(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    truth: FloatArray,
    setups: list[FilterSetup],
    store_covariance_runs: int = 1,
    sigma_rows: FloatArray | None = None,
    clutter: FloatArray | None = None,
    clutter_count: np.ndarray | None = None,
) -> BatchTrack:
    """Filter ``N`` runs: ``z`` and ``truth`` are ``(N, T, 3)`` and ``(N, T, 6)``, ``observer``
    ``(N, T, 3)`` or ``(T, 3)`` (shared), ``sigma_rows`` (optional) ``(N or 1, T, 3)`` per-row
    sigmas, one :class:`FilterSetup` per run (they share R, sigma_w, the observer sigma, the
    motion model, the detector and the association). Full covariances are kept for the first
    ``store_covariance_runs`` runs only. ``clutter`` (N, T, M, 3) and ``clutter_count`` (N, T):
    each scan's false alarms, read by a filter with an association only."""
    count, steps = z.shape[0], t.size
    first = setups[0]
    det = first.detector
    track = BatchTrack.empty(count, steps, det.threshold, min(max(store_covariance_runs, 1), count))
    turn = first.turn
    run_in_threads(
        _filter_runs,
        count,
        *kernel_inputs(t, z, observer, truth, setups, sigma_rows, None if turn is None else turn.augmented_start),
        float(first.sigma_w),
        motion_inputs(turn, first),
        int(det.window),
        float(det.threshold),
        float(det.q_factor),
        bool(det.adapt),
        det.kind == FADING,
        float(det.rho),
        track.x,
        track.P,
        track.nis,
        track.window_sum,
        track.maneuver,
        track.q_scale,
        track.nees,
        track.failed_at,
        track.reasons,
        size_marker(DIM_X if turn is None else DIM_CT),
        *association_inputs(first.association, steps, clutter, clutter_count),
    )
    return track
