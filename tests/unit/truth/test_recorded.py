"""A recorded flight made into the truth: the frame conversion against pymap3d, the smoothing
spline's velocity on a known motion, holes at long gaps, coverage over a curved Earth, and
manoeuvres found in the motion."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from radar_ekf.scenario.recording import Coverage, ManeuverDetection, Recording
from radar_ekf.scenario.schema import Origin
from radar_ekf.sensor.coverage import MEAN_EARTH_RADIUS, apparent_elevation, visible
from radar_ekf.truth.maneuvers import found_maneuvers
from radar_ekf.truth.recorded import enu_from_geodetic, recorded_truth

ORIGIN = Origin(lat_deg=43.63, lon_deg=1.36, alt_m=150.0)


def test_enu_agrees_with_pymap3d() -> None:
    """Floating point only: the same WGS-84 formulas, libm's sine and cosine against NumPy's
    (1e-6 m on coordinates of 1e5 m is about 1e-11 relative)."""
    rng = np.random.default_rng(7)
    lat, lon = 43.63 + rng.uniform(-1, 1, 500), 1.36 + rng.uniform(-1.5, 1.5, 500)
    alt = rng.uniform(0, 12_000, 500)
    ours = enu_from_geodetic(lat, lon, alt, ORIGIN)
    theirs = np.stack(pymap3d.geodetic2enu(lat, lon, alt, ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_m), axis=-1)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6)


def circling_flight(path: Path, gap_after: float | None = None) -> Path:
    """A rate-one turn (3 deg/s) of 200 m radius... at 100 m/s: points every 2 s, positions
    rounded to 1e-5 deg (about 1 m) as ADS-B rounds them."""
    t = np.arange(0.0, 600.0, 2.0)
    if gap_after is not None:
        t = t[(t < gap_after) | (t > gap_after + 60.0)]
    omega, speed = math.radians(3.0), 100.0
    radius = speed / omega
    east, north = radius * np.sin(omega * t), radius * (1 - np.cos(omega * t))
    lat, lon, alt = pymap3d.enu2geodetic(east, north, 3000.0 + 0 * t, ORIGIN.lat_deg, ORIGIN.lon_deg, 0.0)
    points = zip(t, lat, lon, alt, strict=True)
    records = [{"timestamp": 1.5e12 + 1000 * s, "icao24": "aaaaaa", "latitude": round(float(a), 5),
                "longitude": round(float(b), 5), "altitude": float(c) / 0.3048} for s, a, b, c in points]  # fmt: skip
    path.write_text(json.dumps(records), encoding="utf-8")
    return path


def test_the_spline_recovers_a_known_velocity(tmp_path: Path) -> None:
    """A constant-rate turn at 100 m/s: away from the ends the smoothed velocity is within 1 m/s
    of the truth's (positions rounded to ~1 m over 2 s make ~0.5 m/s of noise before smoothing;
    the spline's bias on a 3 deg/s turn with a 5 s half-width is well under that)."""
    recording = Recording(file=str(circling_flight(tmp_path / "circle.json")))
    truth = recorded_truth(recording, Origin(lat_deg=ORIGIN.lat_deg, lon_deg=ORIGIN.lon_deg, alt_m=0.0),
                           np.arange(0.0, 590.0, 5.0))  # fmt: skip
    middle = (truth.t > 30) & (truth.t < 560)
    speed = np.hypot(truth.velocity[middle, 0], truth.velocity[middle, 1])
    assert np.max(np.abs(speed - 100.0)) < 1.0
    turn = found_maneuvers(truth.t, truth.velocity, truth.acceleration, ManeuverDetection())
    assert len(turn) == 1 and turn[0][0] <= 30.0 and turn[0][1] >= 560.0


def test_a_long_gap_is_a_hole(tmp_path: Path) -> None:
    recording = Recording(file=str(circling_flight(tmp_path / "gap.json", gap_after=200.0)), max_gap_s=20.0)
    scans = np.arange(0.0, 590.0, 5.0)
    truth = recorded_truth(recording, ORIGIN, scans)
    assert np.array_equal(truth.t, scans)  # every scan is kept; a hole is a scan without truth
    held = truth.t[truth.has_truth]
    assert not ((held > 200.0) & (held < 262.0)).any()
    assert np.isnan(truth.velocity[~truth.has_truth]).all() and np.isfinite(truth.velocity[truth.has_truth]).all()
    assert ((held > 150.0) & (held <= 200.0)).any() and ((held >= 262.0) & (held < 300.0)).any()
    bridged = recorded_truth(recording.model_copy(update={"max_gap_s": 100.0}), ORIGIN, scans)
    assert bridged.has_truth.sum() > truth.has_truth.sum()


def test_the_horizon_of_a_four_thirds_earth() -> None:
    """A target at 10 km height is over the radar horizon beyond sqrt(2 k a h) (about 412 km
    for k = 4/3, an antenna at 0 m): the closed form of the k-Earth model."""
    horizon = math.sqrt(2 * 4 / 3 * MEAN_EARTH_RADIUS * 10_000.0)
    near, far = apparent_elevation(np.array([horizon * 0.99, horizon * 1.01]), 0.0, np.array([10_000.0, 10_000.0]),
                                   4 / 3)  # fmt: skip
    assert near > 0.0 > far
    relative = np.array([[50_000.0, 0.0, 1_000.0], [0.0, 160_000.0, 9_000.0], [300_000.0, 0.0, 200.0]])
    seen = visible(relative, 20.0, Coverage(max_range_m=150_000.0, min_elevation_deg=0.5))
    assert seen.tolist() == [True, False, False]  # in range; past the range; below the horizon


def test_manoeuvres_shorter_than_the_minimum_are_dropped() -> None:
    t = np.arange(0.0, 200.0, 1.0)
    velocity = np.tile([100.0, 0.0, 0.0], (t.size, 1))
    acceleration = np.zeros_like(velocity)
    acceleration[50:55, 0] = 2.0  # 5 s of speeding up: shorter than 10 s
    acceleration[100:130, 2] = 1.0  # 30 s of vertical acceleration
    acceleration[133:140, 2] = 1.0  # 3 s later: bridged into it
    found = found_maneuvers(t, velocity, acceleration, ManeuverDetection())
    assert found == [(100.0, 139.0)]
    assert found_maneuvers(t, velocity, acceleration, ManeuverDetection(min_duration_s=2.0)) == [
        (50.0, 54.0), (100.0, 129.0), (133.0, 139.0)]  # fmt: skip
    with pytest.raises(ValueError):
        ManeuverDetection(turn_rate_dps=-1.0)
