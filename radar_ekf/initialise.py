"""``X(0|0)`` and ``P(0|0)`` from the first measurements (MODEL.md, "Initialisation").

The paper gives neither; these are the two documented choices. Both use the linearised
polar-to-Cartesian map ``r = p(z)`` with Jacobian ``J = dp/dz`` to carry the measurement
covariance ``R`` into position covariance ``C = J R J^T`` (Bar-Shalom et al. 2001, sec. 10.4.3).

Every function works on a batch of runs at once: ``z`` is ``(N, T, 3)``, and the estimate
holds ``x0`` as ``(N, 6)`` and ``P0`` as ``(N, 6, 6)``; a single run is a batch of one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf.geometry import FloatArray, polar_to_cartesian, polar_to_cartesian_jacobian
from radar_ekf.scenario import Initialisation, P0Sigmas


@dataclass(frozen=True)
class InitialEstimate:
    """The filters start at sample ``index`` (time ``t0``) with ``x0[n]`` and ``P0[n]``."""

    index: int
    t0: float
    x0: FloatArray  # (N, 6)
    P0: FloatArray  # (N, 6, 6)


def _position_and_covariance(z: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Positions ``(N, 3)`` and their covariances ``J R J^T``, ``(N, 3, 3)``, of measurements ``(N, 3)``."""
    jac = polar_to_cartesian_jacobian(z[:, 0], z[:, 1], z[:, 2])
    cov: FloatArray = jac @ R @ np.swapaxes(jac, -1, -2)
    return polar_to_cartesian(z[:, 0], z[:, 1], z[:, 2]), cov


def two_point(t: FloatArray, z: FloatArray, observer: FloatArray, R: FloatArray) -> InitialEstimate:
    """Two-point differencing from measurements 0 and 1.

    ``r0 = p(z1)``, ``v0 = ((o1 + p(z1)) - (o0 + p(z0))) / dt``; with independent
    measurement errors ``C0, C1``: ``P0 = [[(C0 + C1)/dt^2, C1/dt], [C1/dt, C1]]`` in the state
    order ``[v, r]``. The filter starts at the second measurement's time.
    """
    dt = float(t[1] - t[0])
    r_first, c_first = _position_and_covariance(z[:, 0], R)
    r_second, c_second = _position_and_covariance(z[:, 1], R)
    velocity = ((observer[1] + r_second) - (observer[0] + r_first)) / dt
    P0 = np.empty((z.shape[0], 6, 6))
    P0[:, :3, :3] = (c_first + c_second) / dt**2
    P0[:, :3, 3:] = c_second / dt
    P0[:, 3:, :3] = c_second / dt
    P0[:, 3:, 3:] = c_second
    return InitialEstimate(1, float(t[1]), np.concatenate((velocity, r_second), axis=-1), P0)


def assumed_velocity(t: FloatArray, z: FloatArray, R: FloatArray, init: Initialisation) -> InitialEstimate:
    """Position from measurement 0, velocity from an assumed speed, course and climb rate.

    ``v0 = [s sin c, s cos c, h]``; its covariance is the linearised map of
    ``diag(sigma_s^2, sigma_c^2)`` through ``d(vx, vy)/d(s, c) = [[sin c, s cos c],
    [cos c, -s sin c]]`` plus ``sigma_h^2`` for the climb rate; position and velocity are
    uncorrelated. The filter starts at the first measurement's time.
    """
    assert init.assumed_speed_mps is not None and init.assumed_course_deg is not None
    assert init.sigma_speed_mps is not None and init.sigma_course_deg is not None
    speed, course = init.assumed_speed_mps, np.radians(init.assumed_course_deg)
    velocity = np.array([speed * np.sin(course), speed * np.cos(course), init.assumed_climb_rate_mps])
    jac = np.array([[np.sin(course), speed * np.cos(course)], [np.cos(course), -speed * np.sin(course)]])
    horizontal = jac @ np.diag([init.sigma_speed_mps**2, np.radians(init.sigma_course_deg) ** 2]) @ jac.T
    position, position_cov = _position_and_covariance(z[:, 0], R)
    count = z.shape[0]
    P0 = np.zeros((count, 6, 6))
    P0[:, :2, :2] = horizontal
    P0[:, 2, 2] = init.sigma_climb_rate_mps**2
    P0[:, 3:, 3:] = position_cov
    return InitialEstimate(0, float(t[0]), np.concatenate((np.tile(velocity, (count, 1)), position), axis=-1), P0)


def initial_estimates(
    t: FloatArray, z: FloatArray, observer: FloatArray, R: FloatArray, init: Initialisation, p0: P0Sigmas | None
) -> InitialEstimate:
    """The configured initialisation for every run of ``z`` (N, T, 3); an explicit
    ``p0_sigma`` replaces the derived ``P0``."""
    estimate = two_point(t, z, observer, R) if init.method == "two_point" else assumed_velocity(t, z, R, init)
    if p0 is None:
        return estimate
    P0 = np.tile(np.diag(np.square(np.concatenate((p0.velocity_mps, p0.position_m)))), (z.shape[0], 1, 1))
    return InitialEstimate(estimate.index, estimate.t0, estimate.x0, P0)
