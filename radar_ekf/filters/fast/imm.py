"""The fast engine's IMM: the reference IMM (:mod:`radar_ekf.filters.reference.imm`) compiled
with numba over many runs at once; mixing, model-matched EKF steps (:mod:`.steps`) and the
mode-probability update in log space, with the same flag rule. With CT models the mixing
states are seven: a CV model predicts its six and holds omega at 0 with variance 0, which the
update keeps (H and so K have no omega part), so its numbers are those of a 6-state CV model;
its positive-definiteness test covers its six states.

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
    ImmSettings,
    augment_state,
)
from radar_ekf.filters.fast.association import (
    UNIT_BALL_3,
    gate_scan,
    nearest,
    pda_covariance,
    pda_innovation,
    predicted_measurement,
    residual,
    scan_buffers,
    scan_row,
)
from radar_ekf.filters.fast.imm_cycle import mix_and_predict_into, mode_posterior_into
from radar_ekf.filters.fast.linalg import copy_block, copy_vector, mahalanobis, mix_into, quadratic3
from radar_ekf.filters.fast.marshal import association_inputs, kernel_inputs, motion_inputs, run_in_threads, size_marker
from radar_ekf.filters.fast.steps import (
    constrain_estimate,
    ct_process_noise_into,
    innovation,
    process_noise_into,
    restart_estimate,
    turn_rate_decay,
    update,
)
from radar_ekf.filters.models import DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray


@njit(cache=True, error_model="numpy")
def _imm_one_run(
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
    sigma_ws: FloatArray,
    turn_models: np.ndarray,
    motion: FloatArray,
    initial_omega_variance: FloatArray,
    transition: FloatArray,
    initial_probability: FloatArray,
    high: int,
    flag_probability: float,
    x_out: FloatArray,
    P_out: FloatArray,
    store_covariance: bool,
    nis_out: FloatArray,
    window_out: FloatArray,
    flag_out: np.ndarray,
    q_out: FloatArray,
    nees_out: FloatArray,
    mode_out: FloatArray,
    state_marker: tuple[int, ...],
    clutter: FloatArray,
    clutter_count: np.ndarray,
    association: FloatArray,
) -> tuple[int, int]:
    """The IMM cycle of reference.imm.run_filterpy_imm (mixing, mode-matched EKFs with the
    kernels above, mode probabilities from log-likelihoods, combination) for one run.
    ``x0``/``P0`` are in the mixing states (seven with a CT model, omega's variance 0 until
    ``initial_omega_variance`` sets each model's); ``n_x`` their number. ``association``,
    ``clutter``, ``clutter_count``: as the EKF kernel's; the scan is gated against the combined
    prior, and nearest neighbour updates every model with the nearest validated detection, the
    PDAF each model with the validated set, its likelihood ``b_j`` the mode likelihood
    (reference.imm.run_filterpy_imm). ``motion`` (M, 8): each model's [sigma_omega, tau,
    max |omega|, max |v|, fixed omega, restart after, omega's prior variance, max |vz|]
    (marshal.motion_inputs); every model's updated estimate is projected onto its bounds
    (steps.constrain_estimate), and a detection ``restart after`` the last update (without an
    association) restarts every model at it instead (steps.restart_estimate; the mode
    probabilities are the predicted ones, as at a missed scan)."""
    n_x, n_z = len(state_marker), DIM_Z  # n_x: a compile-time constant (marshal.size_marker)
    models = sigma_ws.size
    log_2pi = n_z * np.log(2.0 * np.pi)
    xs = np.zeros((models, n_x))
    Ps = np.zeros((models, n_x, n_x))
    pinned = motion[:, 4].copy()  # each model's fixed omega (NaN: estimated)
    for j in range(models):
        copy_vector(x0, xs[j])
        copy_block(P0, Ps[j])
        if n_x > DIM_X:
            Ps[j, DIM_X, DIM_X] = initial_omega_variance[j]
            if not np.isnan(pinned[j]):
                xs[j, DIM_X] = pinned[j]
    mixed_x = np.zeros((models, n_x))
    mixed_P = np.zeros((models, n_x, n_x))
    Qs = np.zeros((models, n_x, n_x))
    mu = initial_probability.copy()
    predicted = np.zeros(models)
    weights = np.zeros(models)
    log_likelihood = np.zeros(models)
    x = np.zeros(n_x)
    P = np.zeros((n_x, n_x))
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
    x_post = np.zeros(n_x)
    F = np.zeros((n_x, n_x))
    error = np.zeros(DIM_X)  # NEES over the six MODEL.md states (mahalanobis reads P's leading block)
    chol = np.zeros((n_x, n_x))
    scratch = np.zeros(n_x)
    zero = np.zeros(n_x)
    zero_cv = np.zeros(DIM_X)  # a CV model's PD test: its six states (omega's row is 0)
    shift = np.zeros(3)
    R_k = np.zeros((n_z, n_z))
    cached_dt = np.nan
    decays = np.ones(models)
    last_update = t[start]  # the time of the last update (or start, or restart)
    settings, buffers = scan_buffers(association, clutter.shape[1] + 1, n_x)
    method, gate, gate_probability, p_detect, density = settings
    ys, d2s, index, zs, h, half_width, spread, KS, P_prior = buffers
    for k in range(start + 1, t.size):
        dt = t[k] - t[k - 1]
        if dt != cached_dt:
            cached_dt = dt
            for j in range(models):
                if turn_models[j]:
                    ct_process_noise_into(Qs[j], dt, sigma_ws[j], motion[j, 0])
                    decays[j] = turn_rate_decay(dt, motion[j, 1])
                else:
                    process_noise_into(Qs[j], dt, sigma_ws[j])
        for i in range(3):
            shift[i] = observer[k, i] - observer[k - 1, i]
        # 1. Mixing, then 2. each model's prediction from its mixed initial condition.
        mix_and_predict_into(xs, Ps, mu, transition, Qs, turn_models, dt, shift, predicted, weights, mixed_x, mixed_P,
                             F, tmp, decays, pinned)  # fmt: skip
        q_out[k] = np.nan
        row = k if sigma_rows.shape[0] > 1 else 0
        z_k = z[k]
        measured = np.isfinite(z_k[0]) and np.isfinite(z_k[1]) and np.isfinite(z_k[2])
        kept = 0
        nis = np.nan
        density_k = density
        if method != 0:  # the scan gated against the combined prior
            if measured or clutter_count[k] > 0:
                mix_into(xs, Ps, predicted, x, P)
                det = innovation(x, P, z_k, R, sigma_rows[row], observer_sigma, H, PHT, S, SI, R_k, y, n_x)
                if not (det > 0.0 and np.isfinite(det)):
                    return k, FAILED_SINGULAR_S
                kept = gate_scan(x, z_k, clutter[k], clutter_count[k], S, SI, gate, h, half_width, ys, d2s, index)
            measured = False
            if kept > 0:
                closest = nearest(d2s, kept)
                nis = d2s[closest]
                if method == NEAREST_NEIGHBOUR:
                    z_k = scan_row(z[k], clutter[k], index[closest])
                    measured, kept = True, 0
                else:
                    # nonparametric: m over the combined prior's gate volume
                    density_k = density if density > 0.0 else kept / (UNIT_BALL_3 * gate**1.5 * np.sqrt(det))
                    for v in range(kept):
                        copy_vector(scan_row(z[k], clutter[k], index[v]), zs[v])
        if method == 0 and measured and t[k] - last_update >= motion[0, 5]:
            for j in range(models):  # after a gap: every model restarts at the detection
                restart_estimate(xs[j], Ps[j], z_k, R, sigma_rows[row], observer_sigma, motion[j, 3], motion[j, 7],
                                 motion[j, 6])  # fmt: skip
            last_update = t[k]
            measured = False
        if kept > 0:  # the IMM-PDAF: each model's PDA update with the validated set
            for j in range(models):
                for i in range(n_x):
                    x_prior[i] = xs[j, i]
                det = innovation(x_prior, Ps[j], zs[0], R, sigma_rows[row], observer_sigma, H, PHT, S, SI, R_k, y, n_x)
                if not (det > 0.0 and np.isfinite(det)):
                    return k, FAILED_SINGULAR_S
                predicted_measurement(x_prior, h)
                for v in range(kept):
                    residual(zs[v], h, ys[v])
                    d2s[v] = quadratic3(SI, ys[v])
                beta_0, total = pda_innovation(
                    ys, d2s, kept, det, gate, gate_probability, p_detect, density_k, y, spread
                )
                copy_block(Ps[j], P_prior)
                pd_test = zero if turn_models[j] and np.isnan(pinned[j]) else zero_cv  # omega held: its six
                status = update(
                    x_prior, Ps[j], x_post, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, pd_test, n_x
                )
                if status != 0:
                    return k, status
                pda_covariance(Ps[j], P_prior, K, spread, beta_0, KS, n_x)
                constrain_estimate(x_post, Ps[j], motion[j, 3], motion[j, 2], motion[j, 7])
                copy_vector(x_post, xs[j])
                log_likelihood[j] = np.log(total) if total > 0.0 else -np.inf
        elif measured:
            if method == 0:
                # The NIS of the combined prior (reference.imm.prior_nis).
                mix_into(xs, Ps, predicted, x, P)
                det = innovation(x, P, z_k, R, sigma_rows[row], observer_sigma, H, PHT, S, SI, R_k, y, n_x)
                nis = quadratic3(SI, y) if (det > 0.0 and np.isfinite(det)) else np.nan
            for j in range(models):
                for i in range(n_x):
                    x_prior[i] = xs[j, i]
                det = innovation(x_prior, Ps[j], z_k, R, sigma_rows[row], observer_sigma, H, PHT, S, SI, R_k, y, n_x)
                if not (det > 0.0 and np.isfinite(det)):
                    return k, FAILED_SINGULAR_S
                pd_test = zero if turn_models[j] and np.isnan(pinned[j]) else zero_cv  # omega held: its six
                status = update(
                    x_prior, Ps[j], x_post, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, pd_test, n_x
                )
                if status != 0:
                    return k, status
                constrain_estimate(x_post, Ps[j], motion[j, 3], motion[j, 2], motion[j, 7])  # held to its bounds
                copy_vector(x_post, xs[j])
                log_likelihood[j] = -0.5 * (quadratic3(SI, y) + np.log(det) + log_2pi)
        if kept > 0 or measured:
            if not nis <= NIS_IMPLAUSIBLE:
                return k, FAILED_NIS
            nis_out[k] = nis
            last_update = t[k]
            # 3. Mode probabilities (imm_cycle.mode_posterior_into).
            mode_posterior_into(predicted, log_likelihood, mu)
        else:
            for j in range(models):
                mu[j] = predicted[j]
        # 4. Combination.
        mix_into(xs, Ps, mu, x, P)
        for i in range(n_x):
            if not np.isfinite(x[i]):
                return k, FAILED_NON_FINITE
        for i in range(DIM_X):
            error[i] = x[i] - truth[k, i]
            x_out[k, i] = x[i]
        nees_out[k] = mahalanobis(P, error, chol, scratch)
        if store_covariance:
            copy_block(P, P_out[k])
        for j in range(models):
            mode_out[k, j] = mu[j]
        window_out[k] = mu[high]
        flag_out[k] = mu[high] > flag_probability
    return -1, 0


@njit(cache=True, nogil=True, error_model="numpy")
def _imm_runs(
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
    sigma_ws: FloatArray,
    turn_models: np.ndarray,
    motion: FloatArray,
    initial_omega_variance: FloatArray,
    transition: FloatArray,
    initial_probability: FloatArray,
    high: int,
    flag_probability: float,
    x_out: FloatArray,
    P_out: FloatArray,
    nis_out: FloatArray,
    window_out: FloatArray,
    flag_out: np.ndarray,
    q_out: FloatArray,
    nees_out: FloatArray,
    mode_out: FloatArray,
    failed_at: np.ndarray,
    failed_reason: np.ndarray,
    state_marker: tuple[int, ...],
    clutter: FloatArray,
    clutter_count: np.ndarray,
    association: FloatArray,
    first: int,
    last: int,
) -> None:
    """Runs ``first`` to ``last - 1``, one after the other (run_in_threads shares them out), with
    ``n_x`` mixing states (6, or 7 with a CT model), one compiled kernel for each (marshal.size_marker)."""
    stored = P_out.shape[0]
    for n in range(first, last):
        keep = n < stored
        slot = np.int64(n) if keep else np.int64(0)
        own = np.int64(n) if observer.shape[0] > 1 else np.int64(0)
        rows = np.int64(n) if sigma_rows.shape[0] > 1 else np.int64(0)
        scans = np.int64(n) if clutter.shape[0] > 1 else np.int64(0)  # (1, T, 0, 3): no clutter
        failed_at[n], failed_reason[n] = _imm_one_run(
            t, z[n], observer[own], truth[n], start[n], x0[n], P0[n], R, sigma_rows[rows], observer_sigma,
            sigma_ws, turn_models, motion, initial_omega_variance, transition, initial_probability, high,
            flag_probability,
            x_out[n], P_out[slot], keep, nis_out[n], window_out[n], flag_out[n], q_out[n], nees_out[n], mode_out[n],
            state_marker, clutter[scans], clutter_count[scans], association,
        )  # fmt: skip


BATCH_KERNEL = _imm_runs  # the kernel a batch runs (kernel_cached reads its cache)


def run_fast_imm(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    truth: FloatArray,
    setups: list[FilterSetup],
    imm: ImmSettings,
    store_covariance_runs: int = 1,
    sigma_rows: FloatArray | None = None,
    clutter: FloatArray | None = None,
    clutter_count: np.ndarray | None = None,
) -> BatchTrack:
    """:func:`run_fast_ekf`'s batch interface for the IMM ``imm`` (the setups' sigma_w and
    detector are not used); the track's ``mode_probability`` is (N, T, M)."""
    count, steps = z.shape[0], t.size
    track = BatchTrack.empty(count, steps, imm.flag_probability, min(max(store_covariance_runs, 1), count))
    track.mode_probability = np.full((count, steps, imm.models), np.nan)
    turns = [imm.turn(j) for j in range(imm.models)]
    mixing_start = augment_state if imm.state_dim > DIM_X else None
    run_in_threads(
        _imm_runs,
        count,
        *kernel_inputs(t, z, observer, truth, setups, sigma_rows, mixing_start),
        np.asarray(imm.sigma_w, dtype=np.float64),
        np.array([turn is not None for turn in turns], dtype=np.bool_),
        np.stack([motion_inputs(turn, setups[0]) for turn in turns]),
        np.stack([motion_inputs(turn, setups[0])[6] for turn in turns]),  # omega's prior: 0 where it is held
        np.asarray(imm.transition, dtype=np.float64),
        np.asarray(imm.initial_probability, dtype=np.float64),
        int(imm.high_model),
        float(imm.flag_probability),
        track.x,
        track.P,
        track.nis,
        track.window_sum,
        track.maneuver,
        track.q_scale,
        track.nees,
        track.mode_probability,
        track.failed_at,
        track.reasons,
        size_marker(imm.state_dim),
        *association_inputs(setups[0].association, steps, clutter, clutter_count),
    )
    return track
