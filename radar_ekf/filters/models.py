"""The equations of MODEL.md: motion model, process noise, measurement model and residual.

State ``X = [vx, vy, vz, Rx, Ry, Rz]`` (MODEL.md, "State and motion"): absolute target
velocity, then target position relative to the observer. Every function here takes and
returns flat ``(n,)`` vectors and ``(n, n)`` matrices; the filterpy adapter is the only place
that converts to the ``(n, 1)`` columns filterpy keeps, so the two shapes never meet.
"""

from __future__ import annotations

import math

import numpy as np

from radar_ekf import portable
from radar_ekf.geometry import FloatArray, cartesian_to_polar, wrap_pi

STATE_NAMES: tuple[str, ...] = ("vx", "vy", "vz", "rx", "ry", "rz")
DIM_X = 6
DIM_Z = 3


def transition_matrix(dt: float) -> FloatArray:
    """``Phi = [[I, 0], [dt I, I]]`` (paper eq. 3): position integrates velocity."""
    phi = np.eye(DIM_X)
    phi[3:, :3] = dt * np.eye(3)
    return phi


def noise_gain(dt: float) -> FloatArray:
    """``Gamma = [[dt I], [dt^2/2 I]]`` (paper eq. 9): an acceleration held over the step."""
    return np.vstack((dt * np.eye(3), 0.5 * dt**2 * np.eye(3)))


def process_noise(dt: float, sigma_w: float) -> FloatArray:
    """``Q = sigma_w^2 Gamma Gamma^T = sigma_w^2 [[dt^2 I, dt^3/2 I], [dt^3/2 I, dt^4/4 I]]``.

    MODEL.md, "State and motion": the discrete white-noise-acceleration form implied by
    eqs. 6 and 9 (the printed eq. 8 is not symmetric). Bar-Shalom et al. (2001), sec. 6.3.3.
    """
    gamma = noise_gain(dt)
    q: FloatArray = sigma_w**2 * portable.matmul(gamma, gamma.T)
    return q


def control_matrix(dim_x: int = DIM_X) -> FloatArray:
    """``B = [[0], [-I]]``: the observer's displacement ``u = o(k+1) - o(k)`` moves the
    relative position the other way (eq. 4 with its sign typo corrected, MODEL.md); for the
    7-state CT model a zero row for omega is added."""
    B = np.zeros((dim_x, 3))
    B[3:6] = -np.eye(3)
    return B


def measurement_function(x: FloatArray) -> FloatArray:
    """``h(X) = [R, B, E]``: range (eq. 14), bearing (eq. 15) and elevation above the
    horizontal plane (MODEL.md), bearing in (-pi, pi]."""
    polar: FloatArray = cartesian_to_polar(x[3:6])
    return polar


def measurement_jacobian(x: FloatArray) -> FloatArray:
    """``H = dh/dX`` for elevation above the horizontal plane (MODEL.md, "Measurements").

    Velocity columns are zero. With ``R = |r|`` and ``Rxy = hypot(Rx, Ry)``::

        dR/dr = [Rx/R, Ry/R, Rz/R]
        dB/dr = [Ry/Rxy^2, -Rx/Rxy^2, 0]
        dE/dr = [-Rx Rz/(R^2 Rxy), -Ry Rz/(R^2 Rxy), Rxy/R^2]

    Undefined on the z axis (Rxy = 0), where the bearing itself is undefined. A 7-state
    (CT) ``x`` gets a 3 x 7 H whose omega column is zero too.
    """
    rx, ry, rz = float(x[3]), float(x[4]), float(x[5])
    rxy2 = rx * rx + ry * ry
    rxy = np.sqrt(rxy2)
    r2 = rxy2 + rz * rz
    r = np.sqrt(r2)
    jac = np.zeros((DIM_Z, x.size))
    jac[0, 3:6] = (rx / r, ry / r, rz / r)
    jac[1, 3:6] = (ry / rxy2, -rx / rxy2, 0.0)
    jac[2, 3:6] = (-rx * rz / (r2 * rxy), -ry * rz / (r2 * rxy), rxy / r2)
    return jac


def measurement_residual(z: FloatArray, z_predicted: FloatArray) -> FloatArray:
    """Innovation ``z - h(X)`` with the bearing component wrapped to (-pi, pi].

    Without the wrap a bearing that crosses due south (+-180 deg) gives an innovation of
    almost 2 pi and a spurious manoeuvre detection (MODEL.md, "Frames and angles").
    """
    y: FloatArray = np.asarray(z, dtype=float) - np.asarray(z_predicted, dtype=float)
    y[1] = wrap_pi(y[1])
    return y


def measurement_noise(sigma_range_m: float, sigma_bearing_rad: float, sigma_elevation_rad: float) -> FloatArray:
    """``R = diag(sigma_R^2, sigma_B^2, sigma_E^2)`` (paper eqs. 11-13), angles in radians."""
    return np.diag([sigma_range_m**2, sigma_bearing_rad**2, sigma_elevation_rad**2])


# --- The nearly-coordinated-turn (CT) model --------------------------------------------------
# State ``X = [vx, vy, vz, Rx, Ry, Rz, omega]``: MODEL.md's six states and the horizontal turn
# rate omega (rad/s, positive clockwise: the course c = atan2(vx, vy) grows at omega, as the
# simulator's turns do); the vertical channel is constant velocity. Bar-Shalom, Li and
# Kirubarajan (2001), sec. 11.7 (there with counter-clockwise omega and [x, vx, y, vy]
# order); Li and Jilkov (2003), IEEE TAES 39(4), "Survey of manoeuvring target tracking, part I".

DIM_CT = 7
TURN_SERIES_BELOW = 0.1  # |omega dt| under which the turn coefficients come from their series


def turn_coefficients(omega: float, dt: float) -> tuple[float, float, float, float]:
    """``A = sin(theta)/omega``, ``B = (1 - cos theta)/omega`` (theta = omega dt) and their
    derivatives ``dA/domega``, ``dB/domega``, finite at omega = 0 (A = dt, B = 0).

    For ``|theta| >= 0.1`` the closed forms, with ``1 - cos theta = 2 sin^2(theta/2)`` (no
    cancellation); below, the Taylor series in theta to the theta^9 term, whose first neglected
    term is under 1e-16 of the value there, where the closed forms of the derivatives would
    lose ``eps / theta^2`` to cancellation::

        A/dt  = 1 - th^2/6 + th^4/120 - th^6/5040 + th^8/362880
        B/dt  = th/2 - th^3/24 + th^5/720 - th^7/40320 + th^9/3628800
        dA/domega / dt^2 = (th cos th - sin th)/th^2 = -th/3 + th^3/30 - th^5/840 + th^7/45360 - th^9/3991680
        dB/domega / dt^2 = (th sin th - (1 - cos th))/th^2 = 1/2 - th^2/8 + th^4/144 - 7 th^6/40320 + 9 th^8/3628800
    """
    theta = omega * dt
    if abs(theta) < TURN_SERIES_BELOW:
        t2 = theta * theta
        a = dt * (1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))))
        b = dt * theta * (0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))))
        da = dt * dt * theta * (-1.0 / 3.0 + t2 / 30.0 - t2 * t2 / 840.0 + t2**3 / 45360.0 - t2**4 / 3991680.0)
        db = dt * dt * (0.5 - t2 / 8.0 + t2 * t2 / 144.0 - 7.0 * t2**3 / 40320.0 + 9.0 * t2**4 / 3628800.0)
        return a, b, da, db
    s, c = math.sin(theta), math.cos(theta)
    one_minus_c = 2.0 * math.sin(0.5 * theta) ** 2
    a = s / omega
    b = one_minus_c / omega
    da = (dt * c - a) / omega  # (theta cos theta - sin theta) / omega^2
    db = (dt * s - b) / omega  # (theta sin theta - (1 - cos theta)) / omega^2
    return float(a), float(b), float(da), float(db)


def turn_rate_decay(dt: float, time_constant: float) -> float:
    """``a = exp(-dt / tau)``: the factor by which the mean-reverting turn rate relaxes towards
    0 over ``dt`` (a first-order Gauss-Markov turn rate, as Singer's acceleration: Singer, IEEE
    TAES 6(4), 1970; Li and Jilkov 2003, sec. IV); 1 for ``tau = inf`` (the random walk)."""
    if math.isinf(time_constant):
        return 1.0
    return math.exp(-dt / time_constant)


def ct_transition(x: FloatArray, dt: float, decay: float = 1.0) -> FloatArray:
    """``f(X)`` over ``dt`` for a target turning at the rate omega (the observer's
    displacement is added as in the CV model, ``- u`` on R):

        v' = [c vx + s vy, -s vx + c vy, vz]           (s, c = sin, cos of omega dt)
        R' = R + [A vx + B vy, -B vx + A vy, dt vz]     (turn_coefficients)
        omega' = a omega                                (a = turn_rate_decay(dt, tau))

    exact for a constant-rate turn at constant speed over the step; at omega = 0 it is ``Phi X``
    of the CV model (A = dt, B = 0)."""
    vx, vy, vz, omega = float(x[0]), float(x[1]), float(x[2]), float(x[6])
    a, b, _, _ = turn_coefficients(omega, dt)
    s, c = math.sin(omega * dt), math.cos(omega * dt)
    out = np.array(x, dtype=float)
    out[0] = c * vx + s * vy
    out[1] = -s * vx + c * vy
    out[3] = x[3] + (a * vx + b * vy)
    out[4] = x[4] + (-b * vx + a * vy)
    out[5] = x[5] + dt * vz
    out[6] = decay * omega
    return out


def ct_jacobian(x: FloatArray, dt: float, decay: float = 1.0) -> FloatArray:
    """``F = df/dX`` of :func:`ct_transition` (7 x 7), analytic: the CV blocks with the turn's
    rotation and ``A``, ``B`` in place of ``I`` and ``dt I``, and the omega column
    ``[dt (-s vx + c vy), dt (-c vx - s vy), 0, A' vx + B' vy, -B' vx + A' vy, 0, a]``."""
    vx, vy, omega = float(x[0]), float(x[1]), float(x[6])
    a, b, da, db = turn_coefficients(omega, dt)
    s, c = math.sin(omega * dt), math.cos(omega * dt)
    jac = np.eye(DIM_CT)
    jac[0, 0], jac[0, 1], jac[0, 6] = c, s, dt * (-s * vx + c * vy)
    jac[1, 0], jac[1, 1], jac[1, 6] = -s, c, dt * (-c * vx - s * vy)
    jac[3, 0], jac[3, 1], jac[3, 6] = a, b, da * vx + db * vy
    jac[4, 0], jac[4, 1], jac[4, 6] = -b, a, -db * vx + da * vy
    jac[5, 2] = dt
    jac[6, 6] = decay
    return jac


def ct_process_noise(dt: float, sigma_w: float, sigma_omega: float) -> FloatArray:
    """``Q = blockdiag(sigma_w^2 Gamma Gamma^T, sigma_omega^2 dt^2)``: white acceleration on
    each axis held over the step (as the CV model's :func:`process_noise`) and the turn rate's
    noise, ``omega(k+1) = a omega(k) + dt w_omega`` with ``w_omega ~ N(0, sigma_omega^2)``
    (rad/s^2; a = 1: the random walk of Bar-Shalom et al. (2001), sec. 11.7, in our state order;
    a < 1: its stationary spread is ``sigma_omega dt / sqrt(1 - a^2)``)."""
    q = np.zeros((DIM_CT, DIM_CT))
    q[:DIM_X, :DIM_X] = process_noise(dt, sigma_w)
    q[6, 6] = (sigma_omega * dt) ** 2
    return q


PROJECTION_PASSES = 10  # at most this many Newton steps of the speed bound's linearisation
PROJECTION_TOLERANCE = 1e-12  # relative: a speed this close to its bound is on it


def constrain_estimate(
    x: FloatArray, P: FloatArray, max_speed: float, max_turn_rate: float, max_climb_rate: float = math.inf
) -> int:
    """Project the estimate ``x`` (in place; 6 or 7 states) onto ``|v| <= max_speed``,
    ``|omega| <= max_turn_rate`` and ``|vz| <= max_climb_rate`` where it lies outside; returns
    how many bounds were active.

    Estimate projection (Simon, "Kalman filtering with state constraints: a survey of linear
    and nonlinear algorithms", IET Control Theory Appl. 4(8), 2010, sec. 2.3, with W = P^-1):
    for the active constraints ``D x = b`` the most probable state on them is

        x_c = x - P D^T (D P D^T)^-1 (D x - b),

    so the states correlated with a bounded one (the position, after a turn) move with it. The
    turn rate's and the climb rate's rows are linear (e_omega, e_vz, b = +-max); the speed's is
    linearised at the estimate (v / |v|, b = max_speed; Simon sec. 4), so the projection is
    repeated from where it left (until the speed is within :data:`PROJECTION_TOLERANCE` of its
    bound, relative, or :data:`PROJECTION_PASSES` are made), a bound once violated held as an
    equality from then on. The linear bounds violated are projected first, and the speed's row
    joins them only if the speed is still past its bound then: a climb rate clamped from hundreds
    of m/s brings most of such a speed inside, where holding it at the bound would push the
    horizontal velocity out to it. The result lies on the bounds held; it is the most probable
    state on them, not always the most probable one that satisfies all: a bound that another's
    projection alone would have brought inside is still held at its value (no multiplier's sign
    is checked once held), and the repeated linearisation steps from each iterate, not from the
    update's estimate. The active bounds are projected together (a 2 x 2 system for speed and turn rate,
    3 x 3 with the climb rate) because one alone moves the others' states through P.
    P is left as it is: the projected estimate's error covariance is no larger than the
    unconstrained one (Simon sec. 2.3), so keeping P is the conservative choice, and it keeps P
    positive definite, which ``P - P D^T (D P D^T)^-1 D P`` would not be (singular along D).

    Plain loops over floats: the fast engine compiles this same function (steps.py)."""
    n = x.shape[0]
    turns = n > DIM_X
    omega_on = turns and abs(x[DIM_X]) > max_turn_rate
    climb_on = abs(x[2]) > max_climb_rate
    # The linear rows first: the speed's joins them (next pass) only if it is still past its bound.
    speed_on = not (omega_on or climb_on) and x[0] * x[0] + x[1] * x[1] + x[2] * x[2] > max_speed * max_speed
    if not (speed_on or omega_on or climb_on):
        return 0
    bound = 0.0
    if omega_on:
        bound = max_turn_rate if x[DIM_X] > 0.0 else -max_turn_rate
    climb = 0.0
    if climb_on:
        climb = max_climb_rate if x[2] > 0.0 else -max_climb_rate
    linear_first = omega_on or climb_on  # this pass projects the linear rows alone
    for _ in range(PROJECTION_PASSES):
        speed = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
        if not speed_on and not linear_first and speed > max_speed:
            speed_on = True
        if turns and not omega_on and abs(x[DIM_X]) > max_turn_rate:
            omega_on = True
            bound = max_turn_rate if x[DIM_X] > 0.0 else -max_turn_rate
        if not climb_on and abs(x[2]) > max_climb_rate:
            climb_on = True
            climb = max_climb_rate if x[2] > 0.0 else -max_climb_rate
        r_s = speed - max_speed if speed_on else 0.0
        r_o = x[DIM_X] - bound if omega_on else 0.0
        r_c = x[2] - climb if climb_on else 0.0
        if abs(r_s) <= PROJECTION_TOLERANCE * max_speed and r_o == 0.0 and r_c == 0.0:
            break  # on the active bounds
        # rows: s = the speed's (d = v / |v|), o = omega's (e_omega), c = the climb rate's (e_vz)
        d0, d1, d2 = (x[0] / speed, x[1] / speed, x[2] / speed) if speed > 0.0 else (0.0, 0.0, 0.0)
        a_ss = 0.0
        for i in range(3):
            di = d0 if i == 0 else (d1 if i == 1 else d2)
            a_ss += di * (P[i, 0] * d0 + P[i, 1] * d1 + P[i, 2] * d2)
        a_so = (P[DIM_X, 0] * d0 + P[DIM_X, 1] * d1 + P[DIM_X, 2] * d2) if turns else 0.0
        a_oo = P[DIM_X, DIM_X] if turns else 0.0
        lam_s, lam_o, lam_c = 0.0, 0.0, 0.0
        if climb_on:
            # The 3 x 3 system of the speed's, omega's and the climb rate's rows, an inactive row
            # the identity's (its multiplier 0), solved by cofactors (inline: numba compiles this).
            a_cc = P[2, 2]
            a_sc = P[2, 0] * d0 + P[2, 1] * d1 + P[2, 2] * d2
            a_oc = P[DIM_X, 2] if turns else 0.0
            if not speed_on:
                a_ss, a_so, a_sc, r_s = 1.0, 0.0, 0.0, 0.0
            if not omega_on:
                a_oo, a_so, a_oc, r_o = 1.0, 0.0, 0.0, 0.0
            c_ss = a_oo * a_cc - a_oc * a_oc
            c_so = a_oc * a_sc - a_so * a_cc
            c_sc = a_so * a_oc - a_oo * a_sc
            det = a_ss * c_ss + a_so * c_so + a_sc * c_sc
            if det > 0.0:
                c_oo = a_ss * a_cc - a_sc * a_sc
                c_oc = a_so * a_sc - a_ss * a_oc
                c_cc = a_ss * a_oo - a_so * a_so
                lam_s = (c_ss * r_s + c_so * r_o + c_sc * r_c) / det
                lam_o = (c_so * r_s + c_oo * r_o + c_oc * r_c) / det
                lam_c = (c_sc * r_s + c_oc * r_o + c_cc * r_c) / det
        elif speed_on and omega_on:
            det = a_ss * a_oo - a_so * a_so
            if det > 0.0:
                lam_s = (a_oo * r_s - a_so * r_o) / det
                lam_o = (a_ss * r_o - a_so * r_s) / det
        elif speed_on and a_ss > 0.0:
            lam_s = r_s / a_ss
        elif omega_on and a_oo > 0.0:
            lam_o = r_o / a_oo
        for i in range(n):
            x[i] -= (P[i, 0] * d0 + P[i, 1] * d1 + P[i, 2] * d2) * lam_s + (P[i, DIM_X] * lam_o if turns else 0.0)
            if climb_on:
                x[i] -= P[i, 2] * lam_c
        if omega_on:
            x[DIM_X] = bound  # on its bound exactly (the step above leaves rounding)
        if climb_on:
            x[2] = climb
        linear_first = False
    return int(speed_on) + int(omega_on) + int(climb_on)


def restart_estimate(
    x: FloatArray,
    P: FloatArray,
    z: FloatArray,
    R: FloatArray,
    sigma_row: FloatArray,
    observer_sigma: float,
    max_speed: float,
    max_climb_rate: float,
    turn_rate_variance: float,
) -> None:
    """Restart the track at the detection ``z`` (range, bearing, elevation), in place: the
    one-point initiation of a track whose prediction is no longer trusted (after a coverage gap
    of ``restart_after_s``; docs/model.md, "Restart after a gap").

    The position is the detection's, ``r = p(z)``, with the covariance ``J R J^T +
    sigma_o^2 I`` of the linearised polar-to-Cartesian map (Bar-Shalom et al. 2001, sec.
    10.4.3; R of the row's own sigmas where ``sigma_row`` gives them, NaN = ``R``'s). The
    velocity keeps its coasted mean (not projected here: within the bounds when the estimate
    before the gap was, as every updated one and the start are), with the variance ``max_speed^2 / 3``
    on each axis (``min(max_speed, max_climb_rate)^2 / 3`` on the vertical one), the variance of
    a component uniform over ``[-max_speed, max_speed]`` (the one-point initiation of Mallick
    and La Scala, "Comparison of single-point and two-point difference track initiation
    algorithms using position measurements", Acta Automatica Sinica 34(3), 2008, with the bound
    as v_max; they take a zero mean, so a coasted velocity far off is believed more here than
    theirs would be): the next detection's update then differences the two positions, as a
    two-point start does. The
    states are uncorrelated; a CT model's turn rate keeps its mean, its variance
    ``turn_rate_variance`` (its prior's; 0 for a rate held fixed).

    Plain loops over floats: the fast engine compiles this same function (steps.py)."""
    r, bearing, elevation = z[0], z[1], z[2]
    sb, cb = math.sin(bearing), math.cos(bearing)
    se, ce = math.sin(elevation), math.cos(elevation)
    v_r = sigma_row[0] * sigma_row[0] if np.isfinite(sigma_row[0]) else R[0, 0]
    v_b = sigma_row[1] * sigma_row[1] if np.isfinite(sigma_row[1]) else R[1, 1]
    v_e = sigma_row[2] * sigma_row[2] if np.isfinite(sigma_row[2]) else R[2, 2]
    n = x.shape[0]
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.0
    horizontal = r * ce
    x[3], x[4], x[5] = horizontal * sb, horizontal * cb, r * se
    # J's rows d[Rx, Ry, Rz] / d[R, B, E] (geometry.polar_to_cartesian_jacobian); C = J R J^T.
    j0 = (ce * sb, horizontal * cb, -r * se * sb)
    j1 = (ce * cb, -horizontal * sb, -r * se * cb)
    j2 = (se, 0.0, horizontal)
    for i in range(3):
        a = j0 if i == 0 else (j1 if i == 1 else j2)
        for j in range(i, 3):  # the upper triangle, mirrored: P exactly symmetric
            b = j0 if j == 0 else (j1 if j == 1 else j2)
            P[3 + i, 3 + j] = a[0] * v_r * b[0] + a[1] * v_b * b[1] + a[2] * v_e * b[2]
            P[3 + j, 3 + i] = P[3 + i, 3 + j]
        P[3 + i, 3 + i] += observer_sigma * observer_sigma
    for i in range(3):
        P[i, i] = max_speed * max_speed / 3.0
    vertical = min(max_speed, max_climb_rate)
    P[2, 2] = vertical * vertical / 3.0
    if n > DIM_X:
        P[DIM_X, DIM_X] = turn_rate_variance
