"""The fast engine's UKF: :mod:`radar_ekf.filters.reference.ukf`'s algorithm compiled with numba,
over many runs at once.

The same scaled unscented transform (Wan and van der Merwe 2000, eq. 15, as filterpy's
``MerweScaledSigmaPoints``: ``chi_0 = m``, ``chi_i = m + U_i``, ``chi_{n+i} = m - U_i`` with
``U^T U = (n + lambda) P``) and the same filter as filterpy's ``UnscentedKalmanFilter``, step
for step:

- predict: sigma points of the posterior, moved by ``f(x) = Phi x + B u``, their weighted mean
  and covariance plus ``q_scale Q``, and sigma points drawn again from that prior (filterpy's
  ``predict`` redraws them; ``update`` uses those);
- update: ``Z_i = h(chi_i)``, the circular mean of their bearings, ``S = sum Wc r r^T + R_k``,
  ``P_xz = sum Wc (chi_i - x^-) r_i^T``, ``K = P_xz S^-1``, ``x = x^- + K y``,
  ``P = P^- - K S K^T``, symmetrised;
- the same failure codes: a Cholesky of a non-finite P is FAILED_NON_FINITE, of a P that is not
  positive definite FAILED_NOT_PD (both inside predict, as scipy raises them in filterpy), S
  non-finite or ``det S <= 0`` FAILED_SINGULAR_S, an implausible NIS FAILED_NIS;
- the same detector and Q policy as the EKF kernel (steps.detector_push).

Only the order of floating-point operations differs (loops where filterpy calls BLAS and
LAPACK, a cofactor 3x3 inverse): tests/unit/filters/test_ukf.py checks states to 1e-6 m and
identical decisions on 20 seeds.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from radar_ekf.filters.base import (
    FAILED_NIS,
    FAILED_NON_FINITE,
    FAILED_NOT_PD,
    FAILED_SINGULAR_S,
    NIS_IMPLAUSIBLE,
    BatchTrack,
    FilterSetup,
)
from radar_ekf.filters.detector import FADING
from radar_ekf.filters.fast.linalg import copy_block, inverse3, mahalanobis, quadratic3, wrap_pi
from radar_ekf.filters.fast.marshal import kernel_inputs, motion_inputs, run_in_threads
from radar_ekf.filters.fast.steps import (
    constrain_estimate,
    detector_push,
    measurement_jacobian_into,
    process_noise_into,
    restart_estimate,
    update_noise_into,
)
from radar_ekf.filters.models import DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray

POINTS = 2 * DIM_X + 1


def sigma_weights(alpha: float, beta: float, kappa: float) -> tuple[FloatArray, FloatArray, float]:
    """``Wm``, ``Wc`` and ``n + lambda`` of the scaled sigma points for n = 6, computed as
    filterpy's ``MerweScaledSigmaPoints._compute_weights`` does (so the floats are the same):
    ``lambda = alpha^2 (n + kappa) - n``, ``Wm_i = Wc_i = 1 / (2 (n + lambda))``,
    ``Wm_0 = lambda / (n + lambda)``, ``Wc_0 = Wm_0 + 1 - alpha^2 + beta``."""
    n = DIM_X
    lambda_ = alpha**2 * (n + kappa) - n
    c = 0.5 / (n + lambda_)
    wc = np.full(POINTS, c)
    wm = np.full(POINTS, c)
    wc[0] = lambda_ / (n + lambda_) + (1 - alpha**2 + beta)
    wm[0] = lambda_ / (n + lambda_)
    return wm, wc, float(lambda_ + n)


@njit(cache=True, error_model="numpy")
def sigma_points(x: FloatArray, P: FloatArray, scale: float, A: FloatArray, L: FloatArray, chi: FloatArray) -> int:
    """``chi`` (2n+1, n): ``x``, ``x + U_k``, ``x - U_k`` with ``U`` the upper Cholesky factor of
    ``scale P`` (row ``U_k`` = column k of the lower factor L). Returns 0, FAILED_NON_FINITE
    (scipy refuses a non-finite matrix) or FAILED_NOT_PD (LAPACK's potrf: a pivot <= 0)."""
    n = DIM_X
    for i in range(n):
        for j in range(n):
            A[i, j] = scale * P[i, j]
            if not np.isfinite(A[i, j]):
                return FAILED_NON_FINITE
    for j in range(n):  # Cholesky-Banachiewicz on the lower triangle (A is symmetric)
        acc = A[j, j]
        for m in range(j):
            acc -= L[j, m] * L[j, m]
        if not acc > 0.0:
            return FAILED_NOT_PD
        L[j, j] = np.sqrt(acc)
        for i in range(j + 1, n):
            acc = A[i, j]
            for m in range(j):
                acc -= L[i, m] * L[j, m]
            L[i, j] = acc / L[j, j]
    for i in range(n):
        chi[0, i] = x[i]
    for k in range(n):
        for i in range(n):
            offset = L[i, k] if i >= k else 0.0
            chi[k + 1, i] = x[i] + offset
            chi[n + k + 1, i] = x[i] - offset
    return 0


@njit(cache=True, error_model="numpy")
def _filter_one_run(
    t: FloatArray, z: FloatArray, observer: FloatArray, truth: FloatArray, start: int, x0: FloatArray,
    P0: FloatArray, R: FloatArray, sigma_rows: FloatArray, observer_sigma: float, sigma_w: float, motion: FloatArray,
    window: int,
    threshold: float, q_factor: float, adapt: bool, fading: bool, rho: float, wm: FloatArray, wc: FloatArray,
    scale: float, x_out: FloatArray, P_out: FloatArray, store_covariance: bool, nis_out: FloatArray,
    window_out: FloatArray, flag_out: np.ndarray, q_out: FloatArray, nees_out: FloatArray,
) -> tuple[int, int]:  # fmt: skip
    """Filter one run in place into the ``*_out`` rows (as fast.ekf's kernel); return the first
    sample where the filter failed and why, or (-1, 0). ``motion`` is marshal.motion_inputs' row
    of a CV model: the speed and climb-rate bounds (``motion[3]``, ``motion[7]``) and the gap
    after which a detection restarts the track (``motion[5]``; steps.restart_estimate), as in
    fast.ekf's kernel."""
    n_x, n_z = DIM_X, DIM_Z
    max_speed, restart_after, max_climb = motion[3], motion[5], motion[7]
    last_update = t[start]  # the time of the last update (or start, or restart)
    x = x0.copy()
    P = P0.copy()
    Q = np.zeros((n_x, n_x))
    A = np.zeros((n_x, n_x))
    L = np.zeros((n_x, n_x))
    chi = np.zeros((POINTS, n_x))
    moved = np.zeros((POINTS, n_x))
    zs = np.zeros((POINTS, n_z))
    res = np.zeros((POINTS, n_z))
    zp = np.zeros(n_z)
    S = np.zeros((n_z, n_z))
    SI = np.zeros((n_z, n_z))
    R_k = np.zeros((n_z, n_z))
    H = np.zeros((n_z, n_x))
    Pxz = np.zeros((n_x, n_z))
    K = np.zeros((n_x, n_z))
    KS = np.zeros((n_x, n_z))
    y = np.zeros(n_z)
    error = np.zeros(n_x)
    chol = np.zeros((n_x, n_x))
    scratch = np.zeros(n_x)
    zero = np.zeros(n_x)
    ring = np.zeros(window)
    state = np.zeros(2)  # detector: [count of decided NIS values, fading-memory sum]
    q_scale = 1.0
    manoeuvring = False
    cached_dt = np.nan
    for k in range(start + 1, t.size):
        dt = t[k] - t[k - 1]
        if dt != cached_dt:
            cached_dt = dt
            process_noise_into(Q, dt, sigma_w)
        status = sigma_points(x, P, scale, A, L, chi)
        if status != 0:
            return k, status
        # f(chi) = Phi chi + B u: velocity kept, r + dt v - (o(k) - o(k-1))
        for p in range(POINTS):
            for i in range(3):
                moved[p, i] = chi[p, i]
                moved[p, 3 + i] = dt * chi[p, i] + chi[p, 3 + i] - (observer[k, i] - observer[k - 1, i])
        for i in range(n_x):
            acc = 0.0
            for p in range(POINTS):
                acc += wm[p] * moved[p, i]
            x[i] = acc
        for i in range(n_x):
            for j in range(n_x):
                acc = 0.0
                for p in range(POINTS):
                    acc += wc[p] * (moved[p, i] - x[i]) * (moved[p, j] - x[j])
                P[i, j] = acc + q_scale * Q[i, j]
        status = sigma_points(x, P, scale, A, L, chi)  # filterpy redraws them from the prior
        if status != 0:
            return k, status
        q_out[k] = q_scale
        detected = np.isfinite(z[k, 0]) and np.isfinite(z[k, 1]) and np.isfinite(z[k, 2])
        if detected and t[k] - last_update >= restart_after:  # after a gap: the track restarts here
            restart_estimate(x, P, z[k], R, sigma_rows[k if sigma_rows.shape[0] > 1 else 0], observer_sigma,
                             max_speed, max_climb, 0.0)  # fmt: skip
            last_update = t[k]
        elif detected:
            sin_sum, cos_sum = 0.0, 0.0
            for i in range(n_z):
                zp[i] = 0.0
            for p in range(POINTS):  # h(chi): range, bearing, elevation (models.measurement_function)
                rx, ry, rz = chi[p, 3], chi[p, 4], chi[p, 5]
                hxy = np.hypot(rx, ry)
                zs[p, 0] = np.sqrt(hxy * hxy + rz * rz)
                zs[p, 1] = np.arctan2(rx, ry)
                zs[p, 2] = np.arctan2(rz, hxy)
                for i in range(n_z):
                    zp[i] += wm[p] * zs[p, i]
                sin_sum += wm[p] * np.sin(zs[p, 1])
                cos_sum += wm[p] * np.cos(zs[p, 1])
            zp[1] = np.arctan2(sin_sum, cos_sum)  # the circular mean of the bearings
            for p in range(POINTS):
                res[p, 0] = zs[p, 0] - zp[0]
                res[p, 1] = wrap_pi(zs[p, 1] - zp[1])
                res[p, 2] = zs[p, 2] - zp[2]
            row = k if sigma_rows.shape[0] > 1 else 0
            measurement_jacobian_into(x, H)  # at the prior, for the observer's noise in R_k
            update_noise_into(R, sigma_rows[row], observer_sigma, H, R_k)
            for i in range(n_z):
                for j in range(n_z):
                    acc = 0.0
                    for p in range(POINTS):
                        acc += wc[p] * res[p, i] * res[p, j]
                    S[i, j] = acc + R_k[i, j]
            det = inverse3(S, SI)
            if not (det > 0.0 and np.isfinite(det)):
                return k, FAILED_SINGULAR_S
            for i in range(n_x):
                for j in range(n_z):
                    acc = 0.0
                    for p in range(POINTS):
                        acc += wc[p] * (chi[p, i] - x[i]) * res[p, j]
                    Pxz[i, j] = acc
            for i in range(n_x):
                for j in range(n_z):
                    acc = 0.0
                    for m in range(n_z):
                        acc += Pxz[i, m] * SI[m, j]
                    K[i, j] = acc
            y[0] = z[k, 0] - zp[0]
            y[1] = wrap_pi(z[k, 1] - zp[1])
            y[2] = z[k, 2] - zp[2]
            for i in range(n_x):
                acc = 0.0
                for m in range(n_z):
                    acc += K[i, m] * y[m]
                x[i] += acc
            for i in range(n_x):  # P - K (S K^T)
                for j in range(n_z):
                    acc = 0.0
                    for m in range(n_z):
                        acc += K[i, m] * S[m, j]
                    KS[i, j] = acc
            for i in range(n_x):
                for j in range(n_x):
                    acc = 0.0
                    for m in range(n_z):
                        acc += KS[i, m] * K[j, m]
                    P[i, j] -= acc
            for i in range(n_x):
                if not np.isfinite(x[i]):
                    return k, FAILED_NON_FINITE
            for i in range(n_x):  # keep P exactly symmetric
                for j in range(i + 1, n_x):
                    mean = 0.5 * (P[i, j] + P[j, i])
                    P[i, j] = mean
                    P[j, i] = mean
            if np.isnan(mahalanobis(P, zero, chol, scratch)):
                return k, FAILED_NOT_PD
            nis = quadratic3(SI, y)
            if not nis <= NIS_IMPLAUSIBLE:
                return k, FAILED_NIS
            last_update = t[k]
            constrain_estimate(x, P, max_speed, np.inf, max_climb)  # updated: held to the bounds
            window_sum, manoeuvring = detector_push(nis, ring, state, window, threshold, fading, rho, manoeuvring)
            nis_out[k] = nis
            window_out[k] = window_sum
            q_scale = q_factor if (manoeuvring and adapt) else 1.0
        for i in range(n_x):
            if not np.isfinite(x[i]):
                return k, FAILED_NON_FINITE
            error[i] = x[i] - truth[k, i]
            x_out[k, i] = x[i]
        nees_out[k] = mahalanobis(P, error, chol, scratch)
        if store_covariance:
            copy_block(P, P_out[k])
        flag_out[k] = manoeuvring
    return -1, 0


@njit(cache=True, nogil=True, error_model="numpy")
def _filter_runs(
    t: FloatArray, z: FloatArray, observer: FloatArray, truth: FloatArray, start: np.ndarray, x0: FloatArray,
    P0: FloatArray, R: FloatArray, sigma_rows: FloatArray, observer_sigma: float, sigma_w: float, motion: FloatArray,
    window: int,
    threshold: float, q_factor: float, adapt: bool, fading: bool, rho: float, wm: FloatArray, wc: FloatArray,
    scale: float, x_out: FloatArray, P_out: FloatArray, nis_out: FloatArray, window_out: FloatArray,
    flag_out: np.ndarray, q_out: FloatArray, nees_out: FloatArray, failed_at: np.ndarray, failed_reason: np.ndarray,
    first: int, last: int,
) -> None:  # fmt: skip
    """Runs ``first`` to ``last - 1``, one after the other (run_in_threads shares them out)."""
    stored = P_out.shape[0]
    for n in range(first, last):
        keep = n < stored
        slot = np.int64(n) if keep else np.int64(0)
        own = np.int64(n) if observer.shape[0] > 1 else np.int64(0)
        rows = np.int64(n) if sigma_rows.shape[0] > 1 else np.int64(0)
        failed_at[n], failed_reason[n] = _filter_one_run(
            t, z[n], observer[own], truth[n], start[n], x0[n], P0[n], R, sigma_rows[rows], observer_sigma, sigma_w,
            motion, window, threshold, q_factor, adapt, fading, rho, wm, wc, scale,
            x_out[n], P_out[slot], keep, nis_out[n], window_out[n], flag_out[n], q_out[n], nees_out[n],
        )  # fmt: skip


BATCH_KERNEL = _filter_runs  # the kernel a batch runs (kernel_cached reads its cache)


def run_fast_ukf(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    truth: FloatArray,
    setups: list[FilterSetup],
    sigma_points: tuple[float, float, float] = (0.5, 2.0, 0.0),
    store_covariance_runs: int = 1,
    sigma_rows: FloatArray | None = None,
) -> BatchTrack:
    """:func:`radar_ekf.filters.fast.ekf.run_fast_ekf`'s batch interface for the UKF with the
    sigma-point parameters ``(alpha, beta, kappa)``."""
    count, steps = z.shape[0], t.size
    first = setups[0]
    det = first.detector
    wm, wc, scale = sigma_weights(*sigma_points)
    track = BatchTrack.empty(count, steps, det.threshold, min(max(store_covariance_runs, 1), count))
    run_in_threads(
        _filter_runs,
        count,
        *kernel_inputs(t, z, observer, truth, setups, sigma_rows),
        float(first.sigma_w), motion_inputs(None, first), int(det.window), float(det.threshold), float(det.q_factor),
        bool(det.adapt), det.kind == FADING, float(det.rho), wm, wc, scale,
        track.x, track.P, track.nis, track.window_sum, track.maneuver, track.q_scale, track.nees,
        track.failed_at, track.reasons,
    )  # fmt: skip
    return track
