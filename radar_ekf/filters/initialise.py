"""``X(0|0)`` and ``P(0|0)`` from the first measurements (MODEL.md, "Initialisation").

The paper gives neither; these are the two documented choices. Both use the linearised
polar-to-Cartesian map ``r = p(z)`` with Jacobian ``J = dp/dz`` to carry the measurement
covariance ``R`` into position covariance ``C = J R J^T`` (Bar-Shalom et al. 2001, sec. 10.4.3).

Every function works on a batch of runs at once: ``z`` is ``(N, T, 3)``, and the estimate
holds ``x0`` as ``(N, 6)`` and ``P0`` as ``(N, 6, 6)``; a single run is a batch of one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radar_ekf import portable
from radar_ekf.geometry import FloatArray, polar_to_cartesian, polar_to_cartesian_jacobian
from radar_ekf.scenario.schema import Initialisation, P0Sigmas


@dataclass(frozen=True)
class InitialEstimate:
    """Run n's filter starts at sample ``index[n]`` (time ``t0[n]``) with ``x0[n]``, ``P0[n]``.
    A run with too few detections to start has ``index[n] = T`` (it is never filtered)."""

    index: np.ndarray  # (N,) int
    t0: FloatArray  # (N,)
    x0: FloatArray  # (N, 6)
    P0: FloatArray  # (N, 6, 6)


def received(z: FloatArray, count: int) -> np.ndarray:
    """Indices ``(N, count)`` of the first ``count`` detected samples of each run (rows of
    ``z`` without NaN); ``T`` where a run has fewer."""
    detected = np.isfinite(z).all(axis=-1)
    steps = z.shape[1]
    order = np.where(detected, np.arange(steps), steps)
    return np.sort(order, axis=1)[:, :count]


def _take(values: FloatArray, index: np.ndarray) -> FloatArray:
    """``values[n, index[n]]`` for each run, index T clipped (those runs are never filtered)."""
    clipped = np.minimum(index, values.shape[1] - 1)
    return np.asarray(values[np.arange(values.shape[0]), clipped])


def _row_noise(R: FloatArray, sigma_rows: FloatArray | None, index: np.ndarray) -> FloatArray:
    """R of the rows ``index`` of each run, ``(N, 3, 3)``: the row's own sigmas where given."""
    count = index.size
    if sigma_rows is None:
        return np.broadcast_to(R, (count, 3, 3))
    rows = _take(np.broadcast_to(sigma_rows, (count, *sigma_rows.shape[-2:])), index)
    variances = np.where(np.isfinite(rows), rows**2, np.diag(R))
    out = np.zeros((count, 3, 3))
    out[:, [0, 1, 2], [0, 1, 2]] = variances
    return out


def positions_and_covariances(z: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Positions ``(N, 3)`` and their covariances ``J R J^T``, ``(N, 3, 3)``, of measurements
    ``(N, 3)`` with noise ``R`` ``(3, 3)`` or ``(N, 3, 3)``."""
    jac = polar_to_cartesian_jacobian(z[:, 0], z[:, 1], z[:, 2])
    cov = portable.matmul(portable.matmul(jac, R), np.swapaxes(jac, -1, -2))
    return polar_to_cartesian(z[:, 0], z[:, 1], z[:, 2]), cov


def two_point(
    t: FloatArray, z: FloatArray, observer: FloatArray, R: FloatArray, sigma_rows: FloatArray | None = None
) -> InitialEstimate:
    """Two-point differencing from the first two detections, samples i and j of each run.

    ``r0 = p(z_j)``, ``v0 = ((o_j + p(z_j)) - (o_i + p(z_i))) / (t_j - t_i)``; with independent
    measurement errors ``C_i, C_j``: ``P0 = [[(C_i + C_j)/dt^2, C_j/dt], [C_j/dt, C_j]]`` in the
    state order ``[v, r]``. The filter starts at the second detection. ``observer`` is
    ``(N, T, 3)`` (or ``(T, 3)``, shared).
    """
    count, steps = z.shape[0], z.shape[1]
    first, second = received(z, 2).T
    obs = np.broadcast_to(observer, (count, steps, 3))
    dt = (t[np.minimum(second, steps - 1)] - t[np.minimum(first, steps - 1)])[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        r_first, c_first = positions_and_covariances(_take(z, first), _row_noise(R, sigma_rows, first))
        r_second, c_second = positions_and_covariances(_take(z, second), _row_noise(R, sigma_rows, second))
        velocity = ((_take(obs, second) + r_second) - (_take(obs, first) + r_first)) / dt
        P0 = np.empty((count, 6, 6))
        P0[:, :3, :3] = (c_first + c_second) / dt[..., None] ** 2
        P0[:, :3, 3:] = c_second / dt[..., None]
        P0[:, 3:, :3] = c_second / dt[..., None]
        P0[:, 3:, 3:] = c_second
    x0 = np.concatenate((velocity, r_second), axis=-1)
    t0 = np.where(second < steps, t[np.minimum(second, steps - 1)], np.inf)
    return InitialEstimate(second, t0, x0, P0)


def assumed_velocity(
    t: FloatArray, z: FloatArray, R: FloatArray, init: Initialisation, sigma_rows: FloatArray | None = None
) -> InitialEstimate:
    """Position from the first detection, velocity from an assumed speed, course and climb rate.

    ``v0 = [s sin c, s cos c, h]``; its covariance is the linearised map of
    ``diag(sigma_s^2, sigma_c^2)`` through ``d(vx, vy)/d(s, c) = [[sin c, s cos c],
    [cos c, -s sin c]]`` plus ``sigma_h^2`` for the climb rate; position and velocity are
    uncorrelated. The filter starts at the first detection.
    """
    assert init.assumed_speed_mps is not None and init.assumed_course_deg is not None
    assert init.sigma_speed_mps is not None and init.sigma_course_deg is not None
    speed, course = init.assumed_speed_mps, np.radians(init.assumed_course_deg)
    sin, cos = math.sin(course), math.cos(course)
    velocity = np.array([speed * sin, speed * cos, init.assumed_climb_rate_mps])
    jac = np.array([[sin, speed * cos], [cos, -speed * sin]])
    spread = np.diag([init.sigma_speed_mps**2, np.radians(init.sigma_course_deg) ** 2])
    horizontal = portable.matmul(portable.matmul(jac, spread), jac.T)
    count, steps = z.shape[0], z.shape[1]
    (first,) = received(z, 1).T
    with np.errstate(invalid="ignore"):
        position, position_cov = positions_and_covariances(_take(z, first), _row_noise(R, sigma_rows, first))
    P0 = np.zeros((count, 6, 6))
    P0[:, :2, :2] = horizontal
    P0[:, 2, 2] = init.sigma_climb_rate_mps**2
    P0[:, 3:, 3:] = position_cov
    x0 = np.concatenate((np.tile(velocity, (count, 1)), position), axis=-1)
    t0 = np.where(first < steps, t[np.minimum(first, steps - 1)], np.inf)
    return InitialEstimate(first, t0, x0, P0)


def initial_estimates(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    R: FloatArray,
    init: Initialisation,
    p0: P0Sigmas | None,
    sigma_rows: FloatArray | None = None,
) -> InitialEstimate:
    """The configured initialisation for every run of ``z`` (N, T, 3); an explicit
    ``p0_sigma`` replaces the derived ``P0``; ``sigma_rows`` (T, 3), optional, gives rows
    their own measurement noise."""
    if init.method == "two_point":
        estimate = two_point(t, z, observer, R, sigma_rows)
    else:
        estimate = assumed_velocity(t, z, R, init, sigma_rows)
    if p0 is None:
        return estimate
    P0 = np.tile(np.diag(np.square(np.concatenate((p0.velocity_mps, p0.position_m)))), (z.shape[0], 1, 1))
    return InitialEstimate(estimate.index, estimate.t0, estimate.x0, P0)


def earliest_start(t: FloatArray, init: Initialisation) -> float:
    """The time the filter starts when the first samples are all detected: the second sample
    for two-point differencing, the first for an assumed velocity. No run starts earlier, so
    Monte Carlo phases that start here hold every run's estimates and do not depend on which
    runs a batch (or a chunk of one) happens to contain."""
    first = 1 if init.method == "two_point" else 0
    return float(t[min(first, t.size - 1)])


def detection_positions(z: FloatArray, observer: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Detections (n, 3; m, rad, rad) as absolute positions (n, 3) and their ``trace(J R J^T)``
    (the two-point start's position covariances): where the trackers of a picture pair
    detections under a speed bound (tracking/initiation.py)."""
    positions, covariances = positions_and_covariances(z, R)
    return positions + observer, np.trace(covariances, axis1=-2, axis2=-1)
