"""The air picture's rule for reports no aircraft could have flown (truth/air_picture.py):
a transmission error is left out and its neighbours kept, a steep real descent kept, a jump of
the horizontal position left out; and a collection read into one flight per airborne aircraft."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np

from radar_ekf.truth.air_picture import plausible, read_collection

FEET = 0.3048


def descent(n: int = 60) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A descent at 15 m/s (3 000 ft/min) and 120 m/s ground speed, a report each 2 s."""
    t = np.arange(n) * 2.0
    lat = 49.0 + t * 120.0 / 111_200.0
    lon = np.full(n, 2.5)
    alt = 3000.0 - 15.0 * t
    return t, lat, lon, alt


def test_a_real_descent_is_kept_whole() -> None:
    assert plausible(*descent()).all()


def test_a_standard_rate_turn_sampled_sparsely_is_kept_whole() -> None:
    """250 m/s turning at 3 deg/s, a report every 10 s (OpenSky's state vectors): every report
    within reach of its neighbours, none cut."""
    t = np.arange(40) * 10.0
    heading = np.radians(3.0) * t
    radius = 250.0 / np.radians(3.0)
    north, east = radius * np.sin(heading), radius * (1.0 - np.cos(heading))
    lat = 49.0 + np.degrees(north / 6_371_000.0)
    lon = 2.5 + np.degrees(east / (6_371_000.0 * np.cos(np.radians(49.0))))
    assert plausible(t, lat, lon, np.full(t.size, 9000.0)).all()


def test_a_transmission_error_is_left_out_and_its_neighbours_kept() -> None:
    t, lat, lon, alt = descent()
    alt[30] = 100_000 * FEET  # ADS-B's 100 000 ft error
    alt[31] = 99_000 * FEET  # and the next report too: a window median is not moved by two
    keep = plausible(t, lat, lon, alt)
    assert not keep[30] and not keep[31] and keep.sum() == t.size - 2


def test_a_position_jump_is_left_out() -> None:
    t, lat, lon, alt = descent()
    lat[10] += 20_000.0 / 111_200.0  # 20 km off in one report
    keep = plausible(t, lat, lon, alt)
    assert not keep[10] and keep.sum() == t.size - 1


def write_collection(path: Path) -> None:
    """Three aircraft interleaved: one airborne, one taxiing (every report on the ground), one
    airborne with a 100 000 ft error; times as ISO text, as the Paris sample's."""
    rows = []
    for k in range(40):
        stamp = f"2021-10-07 13:{k // 30:02d}:{(2 * k) % 60:02d}"
        rows.append({"timestamp": stamp, "icao24": "aaaaaa", "latitude": 49.0 + 0.001 * k, "longitude": 2.6,
                     "altitude": 5000.0, "onground": False})
        rows.append({"timestamp": stamp, "icao24": "bbbbbb", "latitude": 49.01, "longitude": 2.55 + 1e-5 * k,
                     "altitude": None, "onground": True})
        rows.append({"timestamp": stamp, "icao24": "cccccc", "latitude": 48.9, "longitude": 2.4 + 0.001 * k,
                     "altitude": 100_000.0 if k == 20 else 8000.0, "onground": False})
    path.write_bytes(gzip.compress(json.dumps(rows).encode()))


def test_a_collection_is_read_into_its_airborne_aircraft(tmp_path: Path) -> None:
    path = tmp_path / "few.json.gz"
    write_collection(path)
    collection = read_collection(path)
    assert sorted(collection.flights) == ["aaaaaa", "cccccc"]
    assert collection.left_out == {"no identity": 0, "on the ground": 40, "partial": 0, "implausible": 1,
                                   "too few reports": 0}
    flight = collection.flights["cccccc"]
    assert flight.t.size == 39 and flight.alt_m.max() == 8000.0 * FEET
    assert flight.t[0] == 0.0  # the file's clock: its first report at 0
