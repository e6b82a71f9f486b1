"""A recorded collection of many aircraft (an air picture: the ``traffic`` library's JSON or
OpenSky's state-vector CSV, every aircraft's reports interleaved) read once into one
:class:`~radar_ekf.truth.flight_readers.Flight` per aircraft, on the file's clock: every
aircraft's ``t`` is seconds from the file's first report, so one window of the picture is the
same interval of every flight. truth/recorded.py smooths each as it smooths one recorded flight.

Real collections hold reports that are no aircraft's position, and each aircraft's are kept by
a stated rule rather than smoothed through:

- **on the ground**: a report whose ``onground`` flag is set is left out (a surveillance radar's
  lowest beam and clutter map hide taxiing aircraft; the radar's coverage then drops whatever
  is left below its lowest elevation);
- **partial**: a report without a position or without the chosen altitude (ADS-B sends them in
  messages of their own), and a repeated time (the first report kept);
- **implausible** (:func:`plausible`): a report that most of its neighbours (the 5 reports
  either side) could not have been reached from in the time between them: for neighbour i, more
  than ``300 m + 100 m/s |t - t_i|`` away in altitude (100 m/s is 20 000 ft/min, beyond any
  aircraft's climb or dive) or ``1 km + 350 m/s |t - t_i|`` in horizontal position (past any
  airliner's ground speed at these heights). A report is kept when at least half of its
  neighbours are within reach: a vote of the window, as Hampel's median filter (Pearson 2002,
  "Outliers in process modeling and identification", IEEE Trans. Control Syst. Technol. 10(1)),
  that a few wild values do not carry, so a transmission error of 100 000 ft (even two in a
  row) is left out and its neighbours kept, and a turn, a climb or a sparse sampling is not
  cut. An altitude outside -500 m to 20 km is left out whatever its neighbours.

An aircraft with fewer than 4 reports left has no flight. Every report left out is counted
(``Collection.left_out``), those without an identity too."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.geometry import FloatArray
from radar_ekf.truth.flight_readers import COLUMNS, Flight, cell_number, file_stamp, read_table

HALF_WINDOW = 5  # reports either side of a report whose median it is checked against
ALTITUDE_SLACK_M, CLIMB_MPS = 300.0, 100.0
POSITION_SLACK_M, SPEED_MPS = 1_000.0, 350.0
ALTITUDE_BOUNDS_M = (-500.0, 20_000.0)
EARTH_RADIUS_M = 6_371_000.0  # for the rule's local metres only (the truth uses WGS-84)
MIN_REPORTS = 4


@dataclass(frozen=True)
class Collection:
    """The aircraft of a collection file: their flights by icao24 (file clock), the file's
    first report's time since 1970, and the reports left out by each rule."""

    flights: dict[str, Flight]
    epoch_s: float
    left_out: dict[str, int]  # rule -> reports


def plausible(t: FloatArray, lat_deg: FloatArray, lon_deg: FloatArray, alt_m: FloatArray) -> np.ndarray:
    """Which reports the implausibility rule keeps (module docstring), for one aircraft's
    reports in time order: each is kept when at least half of its neighbours (the
    :data:`HALF_WINDOW` reports either side) are within what an aircraft could fly from it in
    the time between them, and its altitude is inside :data:`ALTITUDE_BOUNDS_M`."""
    n = t.size
    keep = (alt_m >= ALTITUDE_BOUNDS_M[0]) & (alt_m <= ALTITUDE_BOUNDS_M[1])
    if n < 2:
        return np.asarray(keep)
    north = np.radians(lat_deg) * EARTH_RADIUS_M
    east = np.radians(lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(float(np.median(lat_deg))))
    agree = np.zeros(n, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    for shift in range(1, HALF_WINDOW + 1):  # report k against k + shift (and so k + shift against k)
        if shift >= n:
            break
        a, b = slice(0, n - shift), slice(shift, n)
        elapsed = np.abs(t[b] - t[a])
        fits = (np.abs(alt_m[b] - alt_m[a]) <= ALTITUDE_SLACK_M + CLIMB_MPS * elapsed) & (
            np.hypot(north[b] - north[a], east[b] - east[a]) <= POSITION_SLACK_M + SPEED_MPS * elapsed)  # fmt: skip
        agree[a] += fits
        agree[b] += fits
        count[a] += 1
        count[b] += 1
    return np.asarray(keep & (2 * agree >= count))


def _flag(value: object) -> bool:
    return value is True or (isinstance(value, str) and value.strip().lower() in ("true", "1"))


@functools.lru_cache(maxsize=2)
def _collection(path: str, stamp: tuple[float, int], fmt: str, altitude: str) -> Collection:
    """The file read and every aircraft's flight made (``stamp``: the file's mtime and size)."""
    fmt, columns, rows, read_past = read_table(Path(path), fmt)
    spec = COLUMNS[fmt]
    time_name, time_factor = spec["t"]  # type: ignore[misc]
    alt_entry = spec[altitude]
    assert alt_entry is not None
    if alt_entry[0] not in columns:
        raise InputError(path, f"column {alt_entry[0]!r}", f"required for altitude: {altitude} (a {fmt} file)")
    if "icao24" not in columns:
        raise InputError(path, "column 'icao24'", "required in a collection of many aircraft: each one's identity")
    times = np.array([cell_number(r.get(time_name), path, n, time_name, True, time_factor) for n, r in rows])
    times = times * time_factor
    epoch = float(times.min()) if times.size else 0.0
    groups: dict[str, list[int]] = {}
    for k, (_, row) in enumerate(rows):
        groups.setdefault(str(row.get("icao24") or "").strip().lower(), []).append(k)
    left_out = {"no identity": len(groups.pop("", [])), "on the ground": 0, "partial": 0, "implausible": 0,
                "too few reports": 0}
    flights: dict[str, Flight] = {}
    for icao24, members in groups.items():
        order = sorted(members, key=lambda k: times[k])
        ground = np.array([_flag(rows[k][1].get("onground")) for k in order], dtype=bool)
        left_out["on the ground"] += int(ground.sum())
        order = [k for k, g in zip(order, ground, strict=True) if not g]
        values = {}
        for key in ("lat", "lon", altitude, "speed", "track", "vertical_rate"):
            entry = spec[key]
            assert entry is not None
            name, factor = entry
            values[key] = np.array([cell_number(rows[k][1].get(name), path, rows[k][0], name, False)
                                    for k in order]) * factor  # fmt: skip
        t = times[order] - epoch
        whole = np.isfinite(values["lat"]) & np.isfinite(values["lon"]) & np.isfinite(values[altitude])
        t, values = t[whole], {key: column[whole] for key, column in values.items()}
        once = np.ones(t.size, dtype=bool)
        once[1:] = np.diff(t) > 0.0  # a repeated time among the whole reports: the first kept
        left_out["partial"] += int((~whole).sum() + (~once).sum())
        t, values = t[once], {key: column[once] for key, column in values.items()}
        sane = plausible(t, values["lat"], values["lon"], values[altitude])
        left_out["implausible"] += int((~sane).sum())
        t, values = t[sane], {key: column[sane] for key, column in values.items()}
        if t.size < MIN_REPORTS:
            left_out["too few reports"] += int(t.size)
            continue
        flights[icao24] = Flight(path, epoch, t, values["lat"], values["lon"], values[altitude], values["speed"],
                                 values["track"], values["vertical_rate"], read_past, fmt)  # fmt: skip
    return Collection(flights, epoch, left_out)


def read_collection(path: Path, fmt: str = "auto", altitude: str = "barometric") -> Collection:
    """The aircraft of a collection file (module docstring), read once per process and file."""
    return _collection(str(path), file_stamp(str(path)), fmt, altitude)
