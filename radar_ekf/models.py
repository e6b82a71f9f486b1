"""The equations of MODEL.md: motion model, process noise, measurement model and residual.

State ``X = [vx, vy, vz, Rx, Ry, Rz]`` (MODEL.md, "State and motion"): absolute target
velocity, then target position relative to the observer. Every function here takes and
returns flat ``(n,)`` vectors and ``(n, n)`` matrices; the filterpy adapter is the only place
that converts to the ``(n, 1)`` columns filterpy keeps, so the two shapes never meet.
"""

from __future__ import annotations

import numpy as np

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
    q: FloatArray = sigma_w**2 * (gamma @ gamma.T)
    return q


def control_matrix() -> FloatArray:
    """``B = [[0], [-I]]``: the observer's displacement ``u = o(k+1) - o(k)`` moves the
    relative position the other way (eq. 4 with its sign typo corrected, MODEL.md)."""
    return np.vstack((np.zeros((3, 3)), -np.eye(3)))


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

    Undefined on the z axis (Rxy = 0), where the bearing itself is undefined.
    """
    rx, ry, rz = float(x[3]), float(x[4]), float(x[5])
    rxy2 = rx * rx + ry * ry
    rxy = np.sqrt(rxy2)
    r2 = rxy2 + rz * rz
    r = np.sqrt(r2)
    jac = np.zeros((DIM_Z, DIM_X))
    jac[0, 3:] = (rx / r, ry / r, rz / r)
    jac[1, 3:] = (ry / rxy2, -rx / rxy2, 0.0)
    jac[2, 3:] = (-rx * rz / (r2 * rxy), -ry * rz / (r2 * rxy), rxy / r2)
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
