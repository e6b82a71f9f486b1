"""The reference engine's measurement update: filterpy's ``ExtendedKalmanFilter.update`` with
our ``HJacobian``/``Hx`` (models.measurement_jacobian, measurement_function) and the
bearing-wrapping residual, and the checks that end a run (MODEL.md, "EKF"). filterpy keeps
``x`` as an ``(n, 1)`` column and ``z`` as ``(m, 1)``: the wrappers convert at the boundary.
Shared by the EKF, the IMM, the UKF's P check and the association (reference/association.py),
so none of them imports another for it."""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from radar_ekf.filters.base import FAILED_NIS, FAILED_NON_FINITE, FAILED_NOT_PD, FAILED_SINGULAR_S, NIS_IMPLAUSIBLE
from radar_ekf.filters.models import DIM_Z, measurement_function, measurement_jacobian, measurement_residual
from radar_ekf.geometry import FloatArray


def hjacobian(x_column: FloatArray) -> FloatArray:
    return measurement_jacobian(x_column[:, 0])


def hx(x_column: FloatArray) -> FloatArray:
    return measurement_function(x_column[:, 0]).reshape(DIM_Z, 1)


def residual_column(z_column: FloatArray, hx_column: FloatArray) -> FloatArray:
    return measurement_residual(z_column[:, 0], hx_column[:, 0]).reshape(DIM_Z, 1)


def update_with(ekf: ExtendedKalmanFilter, z_k: FloatArray, R: FloatArray) -> tuple[int, float]:
    """filterpy's update with the measurement ``z_k`` (3,): 0 or the FAILED_* code that stops the
    run (S singular, a non-finite state, P not positive definite, an implausible NIS), and the NIS."""
    if not innovation_covariance_ok(ekf, R):
        return FAILED_SINGULAR_S, math.nan
    ekf.update(z_k.reshape(DIM_Z, 1), HJacobian=hjacobian, Hx=hx, R=R, residual=residual_column)
    if not np.isfinite(ekf.x).all():
        return FAILED_NON_FINITE, math.nan
    ekf.P = 0.5 * (ekf.P + ekf.P.T)  # keep P exactly symmetric (round-off drifts the halves)
    if not positive_definite(ekf.P):
        return FAILED_NOT_PD, math.nan
    nis = float((ekf.y.T @ ekf.SI @ ekf.y)[0, 0])
    return (0 if nis <= NIS_IMPLAUSIBLE else FAILED_NIS), nis


def positive_definite(P: FloatArray) -> bool:
    """P has a Cholesky factor (the test the fast engine makes too)."""
    try:
        np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        return False
    return True


def innovation_covariance_ok(ekf: ExtendedKalmanFilter, R: FloatArray) -> bool:
    """``S = H P H^T + R`` at the prior is finite with a positive determinant (filterpy's update
    would otherwise raise inside scipy's inverse, or carry NaN on)."""
    H = hjacobian(ekf.x)
    S = H @ ekf.P @ H.T + R
    det = float(np.linalg.det(S)) if np.isfinite(S).all() else float("nan")
    return bool(np.isfinite(det) and det > 0.0)
