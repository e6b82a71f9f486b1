"""The radar's measurements of a truth: range, bearing and elevation with white Gaussian noise
(docs/model.md, eq. 4-6), a missed detection with probability ``1 - p_detect``, none outside
its coverage; and the observer position the filter is given (the true one, or with GPS error).

Each takes the radar's (or the observer's) section, truth arrays and the runs' seeds, and draws
every run's noise from that run's own streams (scenario/seeds.py): run ``n``'s measurements are
the same whichever other runs are measured with it."""

from __future__ import annotations

import typing

import numpy as np

from radar_ekf.geometry import FloatArray, cartesian_to_polar, wrap_pi
from radar_ekf.scenario.schema import Radar
from radar_ekf.scenario.seeds import GPS_STREAM, MEASUREMENT_STREAM, MISSED_DETECTION_STREAM, child_stream


def radar_noise_sigmas(radar: Radar) -> FloatArray:
    """The measurement noise's standard deviations ``[m, rad, rad]`` of range, bearing and elevation."""
    return np.array([radar.sigma_range_m, np.radians(radar.sigma_bearing_deg), np.radians(radar.sigma_elevation_deg)])


def measured(
    relative: FloatArray, seen: np.ndarray, seeds: typing.Sequence[np.random.SeedSequence], radar: Radar
) -> tuple[FloatArray, FloatArray]:
    """Each run's detections ``z`` (N, T, 3) of the target at ``relative`` to the true observer,
    and the noise-free measurements ``h_true`` they scatter around.

    ``relative`` is (N, T, 3), or (1, T, 3) when every run has the same truth (its range and
    angles are then computed once, the same floats as row by row); ``seen`` (N or 1, T) is where
    the radar sees the target (coverage, and a truth at all). ``z = h(relative) + sigma * u``,
    ``u ~ N(0, I)`` from child 1 of run ``n``'s seed, the bearing wrapped to (-pi, pi]; a row is
    NaN at a missed detection (child 2: a uniform draw at or above ``p_detect``) and where the
    target is not seen."""
    count, steps = len(seeds), relative.shape[1]
    unit_noise = np.empty((count, steps, 3))
    missed = np.zeros((count, steps), dtype=bool)
    for n, seed in enumerate(seeds):
        # standard_normal into the row: the draws normal(0, 1) would make, without a copy
        child_stream(seed, MEASUREMENT_STREAM).standard_normal(out=unit_noise[n])
        if radar.p_detect < 1.0:
            missed[n] = child_stream(seed, MISSED_DETECTION_STREAM).random(steps) >= radar.p_detect
    h_true = cartesian_to_polar(relative)
    z = h_true + unit_noise * radar_noise_sigmas(radar)
    z[..., 1] = wrap_pi(z[..., 1])
    z[missed] = np.nan
    z[~np.broadcast_to(seen, (count, steps))] = np.nan  # outside coverage (or in a recorded flight's hole)
    return z, h_true


def reported_observer(
    observer_position: FloatArray, seeds: typing.Sequence[np.random.SeedSequence], gps_sigma_m: float
) -> FloatArray:
    """The observer position (N, T, 3) each run's filter is given: the true one (T, 3), with
    white GPS error of ``gps_sigma_m`` per axis from child 3 of the run's seed if that is > 0."""
    used = np.broadcast_to(observer_position, (len(seeds), *observer_position.shape)).copy()
    if gps_sigma_m > 0.0:
        for n, seed in enumerate(seeds):
            used[n] += child_stream(seed, GPS_STREAM).normal(0.0, gps_sigma_m, size=observer_position.shape)
    return used
