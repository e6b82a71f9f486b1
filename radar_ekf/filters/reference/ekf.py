"""The reference engine: filterpy's ``ExtendedKalmanFilter`` driven with our model.

filterpy keeps ``x`` as an ``(n, 1)`` column and ``z`` as ``(m, 1)``; the wrappers (here, and
update.py's measurement update, shared with the IMM and the association) convert explicitly at
the boundary, so ``(n,)`` and ``(n, 1)`` never meet (they broadcast silently into ``(n, n)``).

Per step (MODEL.md, "EKF"): ``Q`` is set to ``q_scale * Q_base(dt)``, ``predict(u)`` with
``u = o(k) - o(k-1)`` through ``B``, then ``update`` with our ``HJacobian``/``Hx`` and the
bearing-wrapping residual. filterpy's update is already the Joseph form
``P = (I - K H) P (I - K H)^T + K R K^T``, which keeps P symmetric and positive definite
when K is not exactly optimal (Bar-Shalom et al. 2001, sec. 5.2.3). ``predict_update`` is not
used: it has no ``residual`` argument.

With a :class:`~radar_ekf.filters.base.TurnModel` the state is the CT model's seven
(models.ct_transition): filterpy's documented way to a nonlinear prediction is to override
``predict_x`` (:class:`TurningEKF`), with ``F`` set to the Jacobian at the posterior before
each ``predict``; ``Q`` is ``q_scale`` times models.ct_process_noise, so a Q policy raises the
turn-rate noise with the acceleration's. The track holds the six MODEL.md states.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.linalg import LinAlgWarning

from radar_ekf.filters.base import (
    FAILED_NON_FINITE,
    FilterSetup,
    FilterTrack,
    TurnModel,
    empty_track,
)
from radar_ekf.filters.detector import make_detector
from radar_ekf.filters.models import (
    DIM_X,
    DIM_Z,
    constrain_estimate,
    control_matrix,
    ct_jacobian,
    ct_process_noise,
    ct_transition,
    measurement_jacobian,
    process_noise,
    restart_estimate,
    transition_matrix,
    turn_rate_decay,
)
from radar_ekf.filters.reference.association import associated_update, scan_at
from radar_ekf.filters.reference.update import update_with
from radar_ekf.geometry import FloatArray


class TurningEKF(ExtendedKalmanFilter):  # type: ignore[misc]
    """filterpy's EKF predicting with the CT model: ``x = f(x) + B u`` over ``dt``."""

    dt = 1.0
    decay = 1.0  # models.turn_rate_decay over dt
    x: FloatArray
    B: FloatArray

    def predict_x(self, u: FloatArray | float = 0.0) -> None:
        self.x = ct_transition(self.x[:, 0], self.dt, self.decay).reshape(-1, 1) + self.B @ u


class FixedTurnEKF(ExtendedKalmanFilter):  # type: ignore[misc]
    """filterpy's EKF on the CV model's six states turned at the known rate ``rate``
    (TurnModel.fixed_rate): ``x = f([x, rate])[:6] + B u`` over ``dt`` (models.ct_transition)."""

    dt = 1.0
    rate = 0.0
    x: FloatArray
    B: FloatArray

    def predict_x(self, u: FloatArray | float = 0.0) -> None:
        self.x = ct_transition(np.append(self.x[:, 0], self.rate), self.dt)[:DIM_X].reshape(-1, 1) + self.B @ u


def make_ekf(x0: FloatArray, P0: FloatArray, R: FloatArray, turn: TurnModel | None) -> ExtendedKalmanFilter:
    """A filterpy EKF holding ``x0``, ``P0`` (6 states; 7 with a ``turn`` that estimates its
    rate, augmented here; 6 turned at a fixed rate)."""
    if turn is not None and turn.estimates_rate:
        x0, P0 = turn.augmented_start(x0, P0)
    kind = ExtendedKalmanFilter if turn is None else (TurningEKF if turn.estimates_rate else FixedTurnEKF)
    ekf = kind(dim_x=x0.size, dim_z=DIM_Z, dim_u=3)
    if turn is not None and not turn.estimates_rate:
        ekf.rate = turn.fixed_rate
    ekf.x = x0.reshape(-1, 1).copy()
    ekf.P = P0.copy()
    ekf.R = R.copy()
    ekf.B = control_matrix(x0.size)
    return ekf


def base_process_noise(dt: float, sigma_w: float, turn: TurnModel | None) -> FloatArray:
    """Q of the CV model (models.process_noise; a fixed-rate turn's too) or of the CT model
    (models.ct_process_noise)."""
    if turn is None or not turn.estimates_rate:
        return process_noise(dt, sigma_w)
    return ct_process_noise(dt, sigma_w, turn.turn_rate_noise)


def set_transition(ekf: ExtendedKalmanFilter, dt: float, turn: TurnModel | None) -> None:
    """F (and the CT prediction's dt and turn-rate decay) for the next ``predict``: Phi(dt), or
    the CT Jacobian at the current estimate."""
    if turn is None:
        ekf.F = transition_matrix(dt)
    elif not turn.estimates_rate:
        ekf.dt = dt
        ekf.F = ct_jacobian(np.append(ekf.x[:, 0], ekf.rate), dt)[:DIM_X, :DIM_X]
    else:
        ekf.dt = dt
        ekf.decay = turn_rate_decay(dt, turn.time_constant)
        ekf.F = ct_jacobian(ekf.x[:, 0], dt, ekf.decay)


def constrain(ekf: ExtendedKalmanFilter, setup: FilterSetup, turn: TurnModel | None) -> None:
    """The updated estimate projected onto the speed, turn-rate and climb-rate bounds
    (models.constrain_estimate; ``ekf.x[:, 0]`` is a view, changed in place)."""
    max_turn_rate = math.inf if turn is None else turn.max_turn_rate
    constrain_estimate(ekf.x[:, 0], ekf.P, setup.max_speed, max_turn_rate, setup.max_climb_rate)


def restarts(setup: FilterSetup, detected: bool, since_update: float) -> bool:
    """Whether this scan's detection restarts the track (``setup.restart_after`` since the last
    update; never with an association, which picks among several detections)."""
    return setup.association is None and detected and since_update >= setup.restart_after


def restart(ekf: ExtendedKalmanFilter, z_k: FloatArray, setup: FilterSetup, sigma_row: FloatArray | None,
            turn: TurnModel | None) -> None:  # fmt: skip
    """The track restarted at the detection ``z_k`` (models.restart_estimate; ``ekf.x[:, 0]`` is
    a view, changed in place): a CT model's turn rate with its prior's variance."""
    omega_variance = 0.0 if turn is None or not turn.estimates_rate else turn.initial_turn_rate_sigma**2
    row = np.full(DIM_Z, np.nan) if sigma_row is None else np.asarray(sigma_row, dtype=float)
    restart_estimate(ekf.x[:, 0], ekf.P, z_k, setup.R, row, setup.observer_sigma, setup.max_speed,
                     setup.max_climb_rate, omega_variance)  # fmt: skip


def update_noise(setup: FilterSetup, sigma_row: FloatArray | None, x_prior: FloatArray) -> FloatArray:
    """This update's R: the row's own sigmas (m, rad, rad; NaN = the configured ones) or
    ``setup.R``, plus ``sigma_o^2 H_r H_r^T`` for white error of standard deviation sigma_o in
    the observer position the filter is given (H_r: the position columns of H at the prior)."""
    R = setup.R
    if sigma_row is not None and np.isfinite(sigma_row).any():
        R = np.where(
            np.eye(DIM_Z, dtype=bool), np.diag(np.where(np.isfinite(sigma_row), sigma_row**2, np.diag(R))), 0.0
        )
    if setup.observer_sigma > 0.0:
        H_r = measurement_jacobian(x_prior)[:, 3:6]
        R = R + setup.observer_sigma**2 * (H_r @ H_r.T)
    return R


def run_filterpy_ekf(
    t: FloatArray, z: FloatArray, observer: FloatArray, setup: FilterSetup, sigma_rows: FloatArray | None = None,
    clutter: FloatArray | None = None, clutter_count: np.ndarray | None = None,
) -> FilterTrack:  # fmt: skip
    """Filter the measurements ``z`` (T, 3) taken from ``observer`` (T, 3) at times ``t``.

    A row of ``z`` with a NaN is a missed detection: the filter predicts only, and the row
    enters neither the NIS statistics nor the detector's window (which holds the last L
    *received* measurements); the manoeuvre decision and Q scale carry over. ``sigma_rows``
    (T, 3), optional, overrides R row by row. Rows up to ``setup.start_index`` (the
    initialisation) are left NaN in the track. A detection ``setup.restart_after`` after the
    last update restarts the track instead (:func:`restart`): no NIS, the detector's window and
    decision carry over, as at a missed scan. With ``setup.association`` the scan at k is
    ``z[k]`` (when detected) and ``clutter[k, :clutter_count[k]]``, (T, M, 3) and (T,), and the
    filter picks from it (reference/association.py); a scan with none in the gate is a missed one.
    """
    track = empty_track(t.size, setup.detector.threshold)
    turn = setup.turn
    ekf = make_ekf(setup.x0, setup.P0, setup.R, turn)
    detector = make_detector(setup.detector)
    q_scale = 1.0
    manoeuvring = False
    cached_dt = np.nan
    q_base = np.zeros((ekf.dim_x, ekf.dim_x))
    last_update = float(t[setup.start_index])
    # Overflow and an ill-conditioned (but positive-definite) S are handled by the checks below,
    # as in the fast engine; numpy and scipy would warn at every such step. Set once: entering
    # these contexts at every step would cost more than the filter step itself.
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", LinAlgWarning)
        for k in range(setup.start_index + 1, t.size):
            dt = float(t[k] - t[k - 1])
            if dt != cached_dt:  # constant sampling: build Phi and Q once
                cached_dt = dt
                q_base = base_process_noise(dt, setup.sigma_w, turn)
                if turn is None:
                    ekf.F = transition_matrix(dt)
            if turn is not None:
                set_transition(ekf, dt, turn)
            ekf.Q = q_scale * q_base
            ekf.predict(u=(observer[k] - observer[k - 1]).reshape(3, 1))
            track.q_scale[k] = q_scale
            nis = math.nan  # a missed scan (or none in the gate): no NIS, no new decision
            row = None if sigma_rows is None else sigma_rows[k]
            if restarts(setup, bool(np.isfinite(z[k]).all()), float(t[k]) - last_update):
                restart(ekf, z[k], setup, row, turn)
                last_update = float(t[k])
            elif setup.association is not None or np.isfinite(z[k]).all():
                R = update_noise(setup, row, ekf.x[:, 0])
                if setup.association is None:
                    failed, nis = update_with(ekf, z[k], R)
                else:
                    failed, nis = associated_update(ekf, scan_at(z, clutter, clutter_count, k), R, setup.association)
                if failed:
                    track.failed_at, track.failed_reason = k, failed  # later rows stay NaN
                    break
            if np.isfinite(nis):  # updated: the estimate held to the bounds
                last_update = float(t[k])
                constrain(ekf, setup, turn)
                window_sum, manoeuvring = detector.push(nis)
                track.nis[k] = nis
                track.window_sum[k] = window_sum
                q_scale = detector.q_scale_after(manoeuvring)
            if not np.isfinite(ekf.x).all():
                track.failed_at, track.failed_reason = k, FAILED_NON_FINITE
                break
            track.x[k] = ekf.x[:DIM_X, 0]
            track.P[k] = ekf.P[:DIM_X, :DIM_X]
            track.maneuver[k] = manoeuvring
    return track
