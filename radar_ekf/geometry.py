"""Frames, angle conventions and wrapping (MODEL.md, "Frames and angles"), and the relative
geometry the measurement model cannot serve (`separation_problem`).

Local frame: x east, y north, z up (metres). Bearing and course are measured from +y
(north) clockwise, so ``vx = v sin(course)``, ``vy = v cos(course)`` and the bearing of a
relative position is ``B = atan2(Rx, Ry)`` (paper eq. 15). Elevation is the angle above the
observer's horizontal plane, ``E = atan2(Rz, hypot(Rx, Ry))`` (MODEL.md replaces the paper's
zenith angle of eq. 16; the two differ by the affine map ``E = pi/2 - Theta``).

All functions work elementwise on NumPy arrays (last axis = x, y, z where relevant) so the
simulator and the metrics share one implementation for one run or many.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from radar_ekf import portable

FloatArray = NDArray[np.float64]


def wrap_pi(angle_rad: ArrayLike) -> FloatArray:
    """Wrap angles to the half-open interval (-pi, pi].

    ``-pi`` maps to ``+pi`` so that a wrapped difference is unique; this is the interval the
    bearing innovation must lie in (MODEL.md, "Frames and angles").
    """
    a = np.asarray(angle_rad, dtype=float)
    wrapped = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return np.asarray(wrapped, dtype=float)


def wrap_180(angle_deg: ArrayLike) -> FloatArray:
    """Wrap angles in degrees to (-180, 180]."""
    return np.degrees(wrap_pi(np.radians(angle_deg)))


def wrap_360(angle_deg: ArrayLike) -> FloatArray:
    """Wrap angles in degrees to [0, 360), the compass convention used in tables."""
    a = np.mod(np.asarray(angle_deg, dtype=float), 360.0)
    # np.mod can return exactly 360.0 for tiny negative inputs; fold it back to 0.
    return np.where(a >= 360.0, 0.0, a)


def velocity_from_course(speed: ArrayLike, course_rad: ArrayLike, climb: ArrayLike) -> FloatArray:
    """Velocity ``[v sin c, v cos c, climb]`` from horizontal speed, course and climb rate."""
    v = np.asarray(speed, dtype=float)
    c = np.asarray(course_rad, dtype=float)
    h = np.asarray(climb, dtype=float)
    return np.stack(np.broadcast_arrays(v * portable.sin(c), v * portable.cos(c), h), axis=-1)


def polar_to_cartesian(range_m: ArrayLike, bearing_rad: ArrayLike, elevation_rad: ArrayLike) -> FloatArray:
    """Relative position ``[Rx, Ry, Rz]`` from range, bearing (from north, clockwise) and
    elevation (above the horizontal plane); the inverse of :func:`cartesian_to_polar`."""
    r = np.asarray(range_m, dtype=float)
    b = np.asarray(bearing_rad, dtype=float)
    e = np.asarray(elevation_rad, dtype=float)
    horizontal = r * portable.cos(e)
    return np.stack(
        np.broadcast_arrays(horizontal * portable.sin(b), horizontal * portable.cos(b), r * portable.sin(e)), axis=-1
    )


def cartesian_to_polar(relative: ArrayLike) -> FloatArray:
    """Range, bearing in (-pi, pi] and elevation of relative positions ``[..., 3]``.

    ``R = |r|`` (eq. 14), ``B = atan2(Rx, Ry)`` (eq. 15), ``E = atan2(Rz, Rxy)`` (MODEL.md).
    """
    p = np.asarray(relative, dtype=float)
    rx, ry, rz = p[..., 0], p[..., 1], p[..., 2]
    rxy = np.hypot(rx, ry)
    return np.stack((np.sqrt(rxy**2 + rz**2), portable.arctan2(rx, ry), portable.arctan2(rz, rxy)), axis=-1)


def polar_to_cartesian_jacobian(range_m: ArrayLike, bearing_rad: ArrayLike, elevation_rad: ArrayLike) -> FloatArray:
    """Jacobian d[Rx, Ry, Rz] / d[R, B, E] of :func:`polar_to_cartesian`, shape ``(..., 3, 3)``,
    used to carry the measurement covariance into Cartesian position covariance."""
    r, b, e = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (range_m, bearing_rad, elevation_rad)))
    cb, sb = portable.cos(b), portable.sin(b)
    ce, se = portable.cos(e), portable.sin(e)
    jac = np.empty((*r.shape, 3, 3))
    jac[..., 0, :] = np.stack((ce * sb, r * ce * cb, -r * se * sb), axis=-1)
    jac[..., 1, :] = np.stack((ce * cb, -r * ce * sb, -r * se * cb), axis=-1)
    jac[..., 2, :] = np.stack((se, np.zeros_like(r), r * ce), axis=-1)
    return jac


def turn_sweep_deg(current_course_deg: float, final_course_deg: float, direction: str) -> float:
    """Signed course change in degrees (positive = clockwise, course increasing) that takes a
    mover from ``current_course_deg`` to ``final_course_deg`` turning ``direction``:
    ``"clockwise"``, ``"counterclockwise"`` or ``"shortest"`` (ties, 180 deg, turn clockwise).
    Returns 0.0 when the two courses agree (modulo 360)."""
    clockwise = float(np.mod(final_course_deg - current_course_deg, 360.0))
    if np.isclose(clockwise, 0.0, atol=1e-12) or np.isclose(clockwise, 360.0, atol=1e-12):
        return 0.0
    if direction == "clockwise":
        return clockwise
    if direction == "counterclockwise":
        return clockwise - 360.0
    if direction == "shortest":
        return clockwise if clockwise <= 180.0 else clockwise - 360.0
    raise ValueError(f"unknown turn direction {direction!r}")


MIN_SEPARATION_M = 1.0  # closer than this, range or bearing is undefined at a sample


def separation_problem(t: FloatArray, relative: FloatArray) -> str | None:
    """Why a relative track (T, 3) cannot be measured (through or right over the observer), or
    None; rows of NaN (a recorded flight's holes) are left out."""
    horizontal = np.hypot(relative[:, 0], relative[:, 1])
    if not np.isfinite(horizontal).any():
        return None
    k = int(np.nanargmin(horizontal))
    if horizontal[k] >= MIN_SEPARATION_M:
        return None
    what = "through" if abs(relative[k, 2]) < MIN_SEPARATION_M else "directly over or under"
    return (f"expected a track that does not pass {what} the observer: at t = {t[k]:g} s it is "
            f"{horizontal[k]:.3g} m from it horizontally, where the bearing is undefined")  # fmt: skip
