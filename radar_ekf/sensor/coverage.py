"""Where a radar sees: within its instrumented range, and above its horizon in the k-Earth
model of refraction (k = 4/3 for the standard atmosphere: Doerry, "Earth Curvature and
Atmospheric Refraction Effects on Radar Signal Propagation", Sandia SAND2012-10690, 2013),
at least the lowest beam's elevation above it.

With the Earth a sphere of radius ``R = k a`` (a = 6 371 km, the mean radius), the radar at
height ``h_r`` and the target at ``h_t`` above it and a ground distance ``d`` apart (central
angle ``theta = d / R``), the target's apparent elevation is

    eps = atan2((R + h_t) cos theta - (R + h_r), (R + h_t) sin theta)

and it is seen when ``eps >= min_elevation`` and the slant range is at most ``max_range``.
The measurements themselves stay geometric (range, bearing, elevation in the local frame):
refraction bends the beam, not the model the filters use."""

from __future__ import annotations

import numpy as np

from radar_ekf import portable
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.recording import Coverage

MEAN_EARTH_RADIUS = 6_371_000.0  # m


def apparent_elevation(ground_m: FloatArray, radar_height_m: float | FloatArray, target_height_m: FloatArray,
                       factor: float) -> FloatArray:  # fmt: skip
    """``eps`` of the module docstring (rad), elementwise."""
    radius = factor * MEAN_EARTH_RADIUS
    theta = np.asarray(ground_m, dtype=float) / radius
    far = radius + np.asarray(target_height_m, dtype=float)
    return portable.arctan2(far * portable.cos(theta) - (radius + radar_height_m), far * portable.sin(theta))


def heights_from_enu(relative: FloatArray, radar_height_m: float | FloatArray) -> tuple[FloatArray, FloatArray]:
    """Ground distance and target height (m) of target positions relative to the radar in its
    east-north-up frame: ``d = |(e, n)|`` and ``h_t = h_r + u + d^2 / (2 a)`` (the tangent
    plane's drop below the curved surface, to O(d^4 / a^3): under 0.1 m at 400 km)."""
    ground = np.hypot(relative[..., 0], relative[..., 1])
    return ground, radar_height_m + relative[..., 2] + ground * ground / (2.0 * MEAN_EARTH_RADIUS)


def visible(relative: FloatArray, radar_height_m: float | FloatArray, coverage: Coverage) -> np.ndarray:
    """Whether each target position relative to the radar (..., 3), east-north-up, is seen."""
    ground, height = heights_from_enu(relative, radar_height_m)
    seen = apparent_elevation(ground, radar_height_m, height, coverage.earth_radius_factor) >= np.radians(
        coverage.min_elevation_deg
    )
    if coverage.max_range_m is not None:
        seen &= np.sqrt(np.sum(relative * relative, axis=-1)) <= coverage.max_range_m
    return np.asarray(seen)


def seen_by(
    coverage: Coverage | None, site_alt_m: float, relative: FloatArray, observer_position: FloatArray
) -> np.ndarray:
    """Where the radar sees the target at ``relative`` to it (:func:`visible`, the radar at
    ``site_alt_m`` plus its own height in the local frame): everywhere the target is (not at a
    recorded flight's holes, NaN) without a ``coverage``."""
    if coverage is None:
        return np.asarray(np.isfinite(relative[..., 0]))
    return visible(relative, site_alt_m + observer_position[..., 2], coverage)
