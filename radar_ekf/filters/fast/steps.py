"""One EKF step in compiled form, shared by the EKF and IMM kernels: the process noise
(MODEL.md, "Process noise"), the prediction ``x = F x + B u``, ``P = F P F^T + q_scale Q``,
the innovation with its wrapped bearing and ``S = H P H^T + R``, and the Joseph-form update.
The same equations, in the same order of decisions, as :mod:`radar_ekf.filters.reference.ekf`.

The innovation and the update serve the six CV states and the seven of the CT model alike
(``n_x``; H is nonzero in the position columns 3..5 only); the CT model's prediction
(:func:`ct_predict`) is models.ct_transition with its Jacobian. ``n_x`` reaches them as a
compile-time constant: the kernels are compiled per state size (marshal.size_marker), so
the loops over the state are unrolled as they were with a fixed size.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from radar_ekf.filters import models
from radar_ekf.filters.base import (
    FAILED_NON_FINITE,
    FAILED_NOT_PD,
)
from radar_ekf.filters.fast.linalg import fill_zero, inverse3, mahalanobis, matmul, wrap_pi
from radar_ekf.filters.models import DIM_CT, DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray

POSITION = 3  # H's nonzero columns are POSITION..POSITION+2: range, bearing, elevation see only R


@njit(cache=True, inline="always", error_model="numpy")
def process_noise_into(Q: FloatArray, dt: float, sigma_w: float) -> None:
    """Q = sigma_w^2 Gamma Gamma^T, Gamma = [[dt I], [dt^2/2 I]] (models.process_noise), in place."""
    fill_zero(Q)
    g1, g2 = dt, 0.5 * dt * dt
    for i in range(3):
        Q[i, i] = sigma_w * sigma_w * g1 * g1
        Q[i, 3 + i] = sigma_w * sigma_w * g1 * g2
        Q[3 + i, i] = sigma_w * sigma_w * g2 * g1
        Q[3 + i, 3 + i] = sigma_w * sigma_w * g2 * g2


@njit(cache=True, inline="always", error_model="numpy")
def predict(
    x: FloatArray, P: FloatArray, Q: FloatArray, q_scale: float, dt: float, shift: FloatArray,
    x_prior: FloatArray, tmp: FloatArray,
) -> None:  # fmt: skip
    """x_prior = F x + B u with B = [[0], [-I]], u = ``shift`` = o(k) - o(k-1);
    P = F P F^T + q_scale Q in place."""
    for i in range(3):
        x_prior[i] = x[i]
        x_prior[3 + i] = dt * x[i] + x[3 + i] - shift[i]
    # F P F^T by blocks (F = [[I, 0], [dt I, I]], P = [[A, B], [B^T, C]]):
    # [[A, dt A + B], [dt A + B^T, dt^2 A + dt (B + B^T) + C]]; then + q_scale Q.
    for i in range(3):
        for j in range(3):
            a = P[i, j]
            b = P[i, 3 + j]
            bt = P[3 + i, j]
            tmp[i, j] = a
            tmp[i, 3 + j] = dt * a + b
            tmp[3 + i, j] = dt * a + bt
            tmp[3 + i, 3 + j] = dt * dt * a + dt * (b + bt) + P[3 + i, 3 + j]
    for i in range(DIM_X):
        for j in range(DIM_X):
            P[i, j] = tmp[i, j] + q_scale * Q[i, j]


# models.turn_coefficients itself, compiled: the same series below |omega dt| = 0.1 and the
# same closed forms above, in one place (it is plain arithmetic on floats, which numba compiles).
turn_coefficients = njit(inline="always", error_model="numpy")(models.turn_coefficients)
# models.turn_rate_decay, models.constrain_estimate and models.restart_estimate, compiled from
# the same code as well.
turn_rate_decay = njit(inline="always", error_model="numpy")(models.turn_rate_decay)
constrain_estimate = njit(inline="always", error_model="numpy")(models.constrain_estimate)
restart_estimate = njit(inline="always", error_model="numpy")(models.restart_estimate)


@njit(cache=True, inline="always", error_model="numpy")
def ct_process_noise_into(Q: FloatArray, dt: float, sigma_w: float, sigma_omega: float) -> None:
    """models.ct_process_noise in place: the CV model's Q and (sigma_omega dt)^2 for omega."""
    process_noise_into(Q, dt, sigma_w)
    Q[DIM_X, DIM_X] = (sigma_omega * dt) ** 2


@njit(cache=True, inline="always", error_model="numpy")
def ct_predict(
    x: FloatArray, P: FloatArray, Q: FloatArray, q_scale: float, dt: float, shift: FloatArray,
    x_prior: FloatArray, F: FloatArray, tmp: FloatArray, decay: float,
) -> None:  # fmt: skip
    """The CT model's prediction (reference.ekf.TurningEKF): F = models.ct_jacobian at ``x``,
    x_prior = models.ct_transition(x) + B u, P = F P F^T + q_scale Q in place (7 states);
    ``decay``: the turn rate's factor over dt (models.turn_rate_decay)."""
    n_x = DIM_CT
    vx, vy, omega = x[0], x[1], x[DIM_X]
    a, b, da, db = turn_coefficients(omega, dt)
    s, c = np.sin(omega * dt), np.cos(omega * dt)
    fill_zero(F)
    for i in range(n_x):
        F[i, i] = 1.0
    F[0, 0], F[0, 1], F[0, 6] = c, s, dt * (-s * vx + c * vy)
    F[1, 0], F[1, 1], F[1, 6] = -s, c, dt * (-c * vx - s * vy)
    F[3, 0], F[3, 1], F[3, 6] = a, b, da * vx + db * vy
    F[4, 0], F[4, 1], F[4, 6] = -b, a, -db * vx + da * vy
    F[5, 2] = dt
    F[6, 6] = decay
    x_prior[0] = c * vx + s * vy
    x_prior[1] = -s * vx + c * vy
    x_prior[2] = x[2]
    x_prior[3] = x[3] + (a * vx + b * vy) - shift[0]
    x_prior[4] = x[4] + (-b * vx + a * vy) - shift[1]
    x_prior[5] = x[5] + dt * x[2] - shift[2]
    x_prior[6] = decay * omega
    matmul(F, P, tmp)
    for i in range(n_x):
        for j in range(n_x):
            acc = 0.0
            for m in range(n_x):
                acc += tmp[i, m] * F[j, m]
            P[i, j] = acc + q_scale * Q[i, j]


@njit(cache=True, inline="always", error_model="numpy")
def measurement_jacobian_into(x: FloatArray, H: FloatArray) -> None:
    """H's position columns (3..5) at the state ``x`` (models.measurement_jacobian); the
    velocity columns are left as they are (zero)."""
    rx, ry, rz = x[3], x[4], x[5]
    rxy2 = rx * rx + ry * ry
    rxy = np.sqrt(rxy2)
    r2 = rxy2 + rz * rz
    r = np.sqrt(r2)
    H[0, 3], H[0, 4], H[0, 5] = rx / r, ry / r, rz / r
    H[1, 3], H[1, 4], H[1, 5] = ry / rxy2, -rx / rxy2, 0.0
    H[2, 3], H[2, 4], H[2, 5] = -rx * rz / (r2 * rxy), -ry * rz / (r2 * rxy), rxy / r2


@njit(cache=True, inline="always", error_model="numpy")
def update_noise_into(
    R: FloatArray, sigma_row: FloatArray, observer_sigma: float, H: FloatArray, R_k: FloatArray
) -> None:
    """R_k: the row's sigmas (NaN: R's), plus sigma_o^2 H_r H_r^T (H's position columns) for
    white error in the observer position (reference.ekf.update_noise)."""
    n_z = DIM_Z
    for i in range(n_z):
        for j in range(n_z):
            R_k[i, j] = R[i, j]
        if np.isfinite(sigma_row[i]):
            R_k[i, i] = sigma_row[i] * sigma_row[i]
    if observer_sigma > 0.0:
        for i in range(n_z):
            for j in range(n_z):
                acc = 0.0
                for m in range(POSITION, POSITION + 3):
                    acc += H[i, m] * H[j, m]
                R_k[i, j] += observer_sigma * observer_sigma * acc


@njit(cache=True, inline="always", error_model="numpy")
def innovation(
    x_prior: FloatArray, P: FloatArray, z_k: FloatArray, R: FloatArray, sigma_row: FloatArray, observer_sigma: float,
    H: FloatArray, PHT: FloatArray, S: FloatArray, SI: FloatArray, R_k: FloatArray, y: FloatArray, n_x: int,
) -> float:  # fmt: skip
    """H at the prior (models.measurement_jacobian), S = H P H^T + R_k and its inverse SI, the
    innovation y (bearing wrapped); returns det S (SI is valid only when it is finite and > 0).

    R_k: the row's sigmas (NaN: R's), plus sigma_o^2 H_r H_r^T for white error in the observer
    position (reference.ekf.update_noise)."""
    n_z = DIM_Z
    measurement_jacobian_into(x_prior, H)
    rx, ry, rz = x_prior[3], x_prior[4], x_prior[5]
    # H is zero but in the position columns: P H^T = P[:, 3:6] H[:, 3:6]^T, S = H[:, 3:6] (P H^T)[3:6].
    for i in range(n_x):
        for j in range(n_z):
            acc = 0.0
            for m in range(POSITION, POSITION + 3):
                acc += P[i, m] * H[j, m]
            PHT[i, j] = acc
    for i in range(n_z):
        for j in range(n_z):
            acc = 0.0
            for m in range(POSITION, POSITION + 3):
                acc += H[i, m] * PHT[m, j]
            S[i, j] = acc
    update_noise_into(R, sigma_row, observer_sigma, H, R_k)
    for i in range(n_z):
        for j in range(n_z):
            S[i, j] += R_k[i, j]
    det = inverse3(S, SI)
    # Innovation with h(x) as geometry.cartesian_to_polar computes it, bearing wrapped.
    hxy = np.hypot(rx, ry)
    y[0] = z_k[0] - np.sqrt(hxy * hxy + rz * rz)
    y[1] = wrap_pi(z_k[1] - np.arctan2(rx, ry))
    y[2] = z_k[2] - np.arctan2(rz, hxy)
    return det


@njit(cache=True, inline="always", error_model="numpy")
def update(
    x_prior: FloatArray, P: FloatArray, x: FloatArray, H: FloatArray, PHT: FloatArray, SI: FloatArray,
    R_k: FloatArray, y: FloatArray, K: FloatArray, KR: FloatArray, IKH: FloatArray, tmp: FloatArray,
    chol: FloatArray, scratch: FloatArray, zero: FloatArray, n_x: int,
) -> int:  # fmt: skip
    """K = P H^T S^-1, x = x_prior + K y, Joseph-form P in place (after :func:`innovation`);
    returns 0 or a FAILED_* code (non-finite state, P not positive definite: tested on the
    leading block of P as large as ``zero``)."""
    n_z = DIM_Z
    matmul(PHT, SI, K)
    for i in range(n_x):
        acc = 0.0
        for m in range(n_z):
            acc += K[i, m] * y[m]
        x[i] = x_prior[i] + acc
    # Joseph form: P = (I - K H) P (I - K H)^T + K R K^T. K H is zero but in the position
    # columns, so (I - K H) M = M - (K H)[:, 3:6] M[3:6, :], computed as two such products.
    for i in range(n_x):
        for j in range(POSITION, POSITION + 3):
            acc = 0.0
            for m in range(n_z):
                acc += K[i, m] * H[m, j]
            IKH[i, j] = acc  # holds K H (its columns 3..5; the others are zero)
    for i in range(n_x):
        for j in range(n_x):
            acc = P[i, j]
            for m in range(POSITION, POSITION + 3):
                acc -= IKH[i, m] * P[m, j]
            tmp[i, j] = acc
    for i in range(n_x):
        for j in range(n_x):
            acc = tmp[i, j]
            for m in range(POSITION, POSITION + 3):
                acc -= tmp[i, m] * IKH[j, m]
            P[i, j] = acc
    matmul(K, R_k, KR)
    for i in range(n_x):
        for j in range(n_x):
            acc = 0.0
            for m in range(n_z):
                acc += KR[i, m] * K[j, m]
            P[i, j] += acc
    for i in range(n_x):  # keep P exactly symmetric (round-off makes the two halves drift)
        for j in range(i + 1, n_x):
            mean = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = mean
            P[j, i] = mean
    for i in range(n_x):
        if not np.isfinite(x[i]):
            return FAILED_NON_FINITE
    if np.isnan(mahalanobis(P, zero, chol, scratch)):  # Cholesky fails: P not positive definite
        return FAILED_NOT_PD
    return 0


@njit(cache=True, inline="always", error_model="numpy")
def detector_push(
    nis: float, ring: FloatArray, state: FloatArray, window: int, threshold: float, fading: bool, rho: float,
    manoeuvring: bool,
) -> tuple[float, bool]:  # fmt: skip
    """One NIS value into the detector (detector.SlidingChi2Detector, FadingMemoryChi2Detector):
    the sliding window's sum of the last ``window`` values, oldest to newest, or the fading
    sum ``D = rho D + eps``; decided once ``window`` values are in. ``state`` holds the count
    of values and the fading sum. Returns the sum (NaN until decided) and the decision (the
    previous one until decided)."""
    window_sum = np.nan
    state[0] += 1.0
    count = int(state[0])
    if fading:
        state[1] = rho * state[1] + nis
        if count >= window:
            window_sum = state[1]
            manoeuvring = window_sum >= threshold
    else:
        ring[(count - 1) % window] = nis
        if count >= window:
            window_sum = 0.0
            for j in range(window):
                window_sum += ring[(count + j) % window]
            manoeuvring = window_sum >= threshold
    return window_sum, manoeuvring
