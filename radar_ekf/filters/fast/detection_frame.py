"""A detection in the tracker's frame, compiled (filters/initialise.detection_positions and
two_point in the fast engine's tracker of a picture, gnn_tracker.py): its position relative to
the radar and the covariance ``J R J^T`` of that position, J the Jacobian of the polar to
Cartesian conversion (geometry.polar_to_cartesian_jacobian).

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radar_ekf.geometry import FloatArray


@njit(cache=True, error_model="numpy")
def cartesian(z: FloatArray, R: FloatArray, out: FloatArray, jac: FloatArray) -> float:
    """A detection's position relative to the radar (geometry.polar_to_cartesian) into ``out``
    and ``trace(J R J^T)`` (J: geometry.polar_to_cartesian_jacobian) returned; ``jac`` holds J."""
    r, b, e = z[0], z[1], z[2]
    ce, se, cb, sb = math.cos(e), math.sin(e), math.cos(b), math.sin(b)
    out[0], out[1], out[2] = r * ce * sb, r * ce * cb, r * se
    jac[0, 0], jac[0, 1], jac[0, 2] = ce * sb, r * ce * cb, -r * se * sb
    jac[1, 0], jac[1, 1], jac[1, 2] = ce * cb, -r * ce * sb, -r * se * cb
    jac[2, 0], jac[2, 1], jac[2, 2] = se, 0.0, r * ce
    trace = 0.0
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += jac[i, m] * R[m, j]
            trace += acc * jac[i, j]
    return trace


@njit(cache=True, error_model="numpy")
def detection_covariance(z: FloatArray, R: FloatArray, jac: FloatArray, out: FloatArray) -> None:
    """``J R J^T`` (3, 3) of a detection (filters/initialise.py's position covariance)."""
    tmp = np.empty(3)
    cartesian(z, R, tmp, jac)
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                inner = 0.0
                for n in range(3):
                    inner += jac[i, n] * R[n, m]
                acc += inner * jac[j, m]
            out[i, j] = acc
