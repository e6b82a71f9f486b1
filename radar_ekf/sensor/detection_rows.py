"""The rows of a CSV of detections, as both its readers take them: a measurement file of one
target (sensor/measurement_files.py, whose docstring gives the format) and a plot file of many
(sensor/plot_files.py). Its columns, each row checked (times never decreasing, the three
measurement cells all or none, the observer local or geodetic, sigmas > 0), the bounds of its
scans (the rows of one time) checked, and the geodetic frame (WGS-84 through pymap3d, ENU at
the origin). Every problem is an :class:`InputError` naming the file, the row (1-based, as a
spreadsheet shows it: the header is row 1) and the column."""

from __future__ import annotations

import csv
import difflib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radar_ekf.errors import InputError, shown
from radar_ekf.files.inputs import read_input_text
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.clutter import MAX_DETECTIONS_PER_SCAN
from radar_ekf.scenario.schema import Origin

MEASURED = ("range_m", "bearing_deg", "elevation_deg")
LOCAL = ("obs_x_m", "obs_y_m", "obs_z_m")
GEODETIC = ("obs_lat_deg", "obs_lon_deg", "obs_alt_m")
SIGMAS = ("sigma_range_m", "sigma_bearing_deg", "sigma_elevation_deg")
TARGET = "target"
KNOWN = ("t", *MEASURED, *LOCAL, *GEODETIC, *SIGMAS, TARGET)
RANGES = {
    "bearing_deg": (-180.0, 360.0),
    "elevation_deg": (-90.0, 90.0),
    "obs_lat_deg": (-90.0, 90.0),
    "obs_lon_deg": (-180.0, 360.0),
}


# ----------------------------------------------------------------------------- geodetic


def enu_from_geodetic(lat_deg: FloatArray, lon_deg: FloatArray, alt_m: FloatArray, origin: Origin) -> FloatArray:
    """East, north, up (m) at ``origin`` of WGS-84 points: pymap3d.geodetic2enu."""
    import pymap3d

    e, n, u = pymap3d.geodetic2enu(lat_deg, lon_deg, alt_m, origin.lat_deg, origin.lon_deg, origin.alt_m)
    return np.stack(np.broadcast_arrays(np.asarray(e, float), np.asarray(n, float), np.asarray(u, float)), axis=-1)


def geodetic_from_enu(enu: FloatArray, origin: Origin) -> FloatArray:
    """Latitude, longitude (deg) and height (m) of ENU points ``(..., 3)``: pymap3d.enu2geodetic."""
    import pymap3d

    lat, lon, alt = pymap3d.enu2geodetic(enu[..., 0], enu[..., 1], enu[..., 2], origin.lat_deg, origin.lon_deg,
                                         origin.alt_m)  # fmt: skip
    return np.stack(
        np.broadcast_arrays(np.asarray(lat, float), np.asarray(lon, float), np.asarray(alt, float)), axis=-1
    )


# ----------------------------------------------------------------------------- reading

MAX_TIME_S = 1e10  # s: 317 years, as the scenario's duration_s bound (1e8) with room


def number_cell(text: str, source: str, row: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(source, f"row {row}, column {column}", f"expected a number, got {shown(text)}") from None
    if not math.isfinite(value):
        raise InputError(source, f"row {row}, column {column}", f"expected a finite number, got {shown(text)}")
    return value


def _check_header(header: list[str], source: str, known: tuple[str, ...] = KNOWN) -> None:
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise InputError(source, f"row 1, column {name[:40]}", "duplicate column")
        seen.add(name)
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else f"; expected columns from: {', '.join(known)}"
            raise InputError(source, f"row 1, column {name[:40] or '(empty)'}", f"unknown column{hint}")
    for name in ("t", *MEASURED):
        if name not in seen:
            raise InputError(source, f"row 1, column {name}", "required column is missing")
    local, geodetic = [c in seen for c in LOCAL], [c in seen for c in GEODETIC]
    if any(local) and any(geodetic):
        raise InputError(source, "row 1", "expected the observer as obs_x_m, obs_y_m, obs_z_m or as obs_lat_deg, "
                         "obs_lon_deg, obs_alt_m, not both")  # fmt: skip
    chosen = LOCAL if any(local) else GEODETIC
    missing = [c for c in chosen if c not in seen]
    if not any(local) and not any(geodetic):
        missing = list(LOCAL)
    if missing:
        raise InputError(source, f"row 1, column {missing[0]}", "required column is missing (the observer position)")


@dataclass(frozen=True)
class DetectionRows:
    """A measurement or plot file's rows, one per detection, checked: times (never
    decreasing), ``z`` in m, rad, rad (NaN rows: scans without a detection), the observer as
    written (local, or geodetic), the sigmas (NaN: the config's), the ``target`` marks (-1:
    none) and each row's number in the file."""

    source: str
    header: list[str]
    geodetic: bool
    t: FloatArray
    z: FloatArray
    observer: FloatArray
    sigmas: FloatArray
    marks: list[int]
    rows: list[int]


def read_detection_rows(path: Path, origin: Origin | None, config_source: str = "the config",
                        known: tuple[str, ...] = KNOWN) -> DetectionRows:  # fmt: skip
    """Read and check the rows of a CSV of detections in the format of the module docstring,
    with the columns ``known``; every problem names the row and column."""
    source = str(path)
    text = read_input_text(path, "a CSV file")  # a BOM, as spreadsheets write, is dropped
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader)
    except StopIteration:
        raise InputError(source, "row 1", "expected a header row, the file is empty") from None
    except csv.Error as exc:
        raise InputError(source, "row 1", f"not a CSV row ({exc})") from None
    header = [name.strip() for name in header]
    _check_header(header, source, known)
    geodetic = "obs_lat_deg" in header
    if geodetic and origin is None:
        raise InputError(config_source, "origin", "required for geodetic observer columns (obs_lat_deg, ...) in "
                         f"{source}: give origin: {{lat_deg, lon_deg, alt_m}}")  # fmt: skip
    where = {name: i for i, name in enumerate(header)}
    observer_columns = GEODETIC if geodetic else LOCAL
    has_sigmas = [c in where for c in SIGMAS]
    times: list[float] = []
    rows: list[int] = []
    marks: list[int] = []
    values: list[list[float]] = []
    observers: list[list[float]] = []
    sigmas: list[list[float]] = []
    try:
        for fields in reader:
            row = reader.line_num
            if not fields or all(not f.strip() for f in fields):
                continue  # a blank line
            if len(fields) != len(header):
                raise InputError(
                    source, f"row {row}", f"expected {len(header)} fields as in the header, got {len(fields)}"
                )
            cells = {name: fields[i].strip() for name, i in where.items()}
            if not cells["t"]:
                raise InputError(source, f"row {row}, column t", "expected a time, got an empty cell")
            t = number_cell(cells["t"], source, row, "t")
            if not -MAX_TIME_S <= t <= MAX_TIME_S:  # past this, dt**2 and dt**4 of the model overflow
                raise InputError(
                    source, f"row {row}, column t", f"expected a time within +-{MAX_TIME_S:g} s, got {t:g}"
                )
            if times and not t >= times[-1]:
                raise InputError(source, f"row {row}, column t", f"expected a time at or after the previous row's "
                                 f"({times[-1]:g} s): times must not decrease, got {t:g}")  # fmt: skip
            present = [bool(cells[c]) for c in MEASURED]
            if any(present) and not all(present):
                missing = MEASURED[present.index(False)]
                raise InputError(source, f"row {row}, column {missing}", "expected all three of range_m, bearing_deg, "
                                 "elevation_deg, or none of them (a missed detection)")  # fmt: skip
            z = [math.nan] * 3
            if all(present):
                z = [number_cell(cells[c], source, row, c) for c in MEASURED]
                if z[0] <= 0.0:
                    raise InputError(source, f"row {row}, column range_m", f"expected a range > 0, got {z[0]:g}")
                for c, value in zip(MEASURED[1:], z[1:], strict=True):
                    low, high = RANGES[c]
                    if not low <= value <= high:
                        raise InputError(
                            source, f"row {row}, column {c}", f"expected {low:g} to {high:g}, got {value:g}"
                        )
            obs = []
            for c in observer_columns:
                if not cells[c]:
                    raise InputError(
                        source, f"row {row}, column {c}", "expected the observer position, got an empty cell"
                    )
                value = number_cell(cells[c], source, row, c)
                if c in RANGES and not RANGES[c][0] <= value <= RANGES[c][1]:
                    raise InputError(source, f"row {row}, column {c}",
                                     f"expected {RANGES[c][0]:g} to {RANGES[c][1]:g}, got {value:g}")  # fmt: skip
                obs.append(value)
            row_sigmas = [math.nan] * 3
            for i, c in enumerate(SIGMAS):
                if has_sigmas[i] and cells[c]:
                    row_sigmas[i] = number_cell(cells[c], source, row, c)
                    if row_sigmas[i] <= 0.0:
                        raise InputError(
                            source, f"row {row}, column {c}", f"expected a sigma > 0, got {row_sigmas[i]:g}"
                        )
            marks.append(_target_mark(cells.get(TARGET, ""), source, row, all(present)))
            rows.append(row)
            times.append(t)
            values.append(z)
            observers.append(obs)
            sigmas.append(row_sigmas)
    except csv.Error as exc:
        raise InputError(source, f"row {reader.line_num}", f"not a CSV row ({exc})") from None
    if not times:
        raise InputError(source, "row 2", "expected rows of scans after the header, the file has none")
    z_array = np.array(values, dtype=float).reshape(-1, 3)
    z_array[:, 1:] = np.radians(z_array[:, 1:])
    z_array[:, 1] = np.where(z_array[:, 1] > np.pi, z_array[:, 1] - 2 * np.pi, z_array[:, 1])
    sigma_array = np.array(sigmas, dtype=float).reshape(-1, 3)
    sigma_array[:, 1:] = np.radians(sigma_array[:, 1:])
    return DetectionRows(source, header, geodetic, np.array(times, dtype=float), z_array,
                         np.array(observers, dtype=float).reshape(-1, 3), sigma_array, marks, rows)  # fmt: skip


def _target_mark(text: str, source: str, row: int, detected: bool) -> int:
    """The ``target`` cell: 1, 0, or -1 when empty (the column absent, or a scan without a detection)."""
    if not text:
        return -1
    if text not in ("0", "1"):
        raise InputError(
            source, f"row {row}, column {TARGET}", f"expected 1 (the target's detection) or 0, got {shown(text)}"
        )
    if not detected:
        raise InputError(source, f"row {row}, column {TARGET}", "expected an empty cell in a row without a detection")
    return int(text)


MAX_PADDED_DETECTIONS = 20_000_000  # scans x their widest: 480 MB of float64 (range, bearing, elevation)


def scan_bounds(source: str, t: FloatArray, z: FloatArray, observer: FloatArray, sigmas: FloatArray,
                rows: list[int]) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Each scan's first and past-last row (the rows of one time), checked: at most
    ``MAX_DETECTIONS_PER_SCAN`` detections, a row without a detection alone at its time, one
    observer position (and sigmas) a scan, and the scans padded to the widest within
    ``MAX_PADDED_DETECTIONS`` (checked before anything that size is allocated)."""
    starts = np.flatnonzero(np.r_[True, t[1:] != t[:-1]])
    ends = np.r_[starts[1:], t.size]
    detected = np.isfinite(z[:, 0])
    widths = ends - starts
    for k in np.flatnonzero(widths > 1):
        a, b = int(starts[k]), int(ends[k])
        if b - a > MAX_DETECTIONS_PER_SCAN:
            raise InputError(source, f"row {rows[a]}", f"expected at most {MAX_DETECTIONS_PER_SCAN} detections in a "
                             f"scan, got {b - a} at t = {t[a]:g} s")  # fmt: skip
        for i in range(a + 1, b):
            if not detected[i] or not detected[a]:
                raise InputError(source, f"row {rows[i]}", f"expected a row without a detection alone at its time "
                                 f"(t = {t[a]:g} s holds {b - a} rows)")  # fmt: skip
            if not (np.array_equal(observer[i], observer[a]) and np.array_equal(sigmas[i], sigmas[a], equal_nan=True)):
                raise InputError(source, f"row {rows[i]}", f"expected the observer position (and sigmas) of the "
                                 f"scan's first row (row {rows[a]}, t = {t[a]:g} s)")  # fmt: skip
    widest = int(widths.max())
    if starts.size * widest > MAX_PADDED_DETECTIONS:
        a = int(starts[int(np.argmax(widths))])
        raise InputError(source, f"row {rows[a]}", f"expected scans that padded to the widest (here {widest} "
                         f"detections at t = {t[a]:g} s) hold at most {MAX_PADDED_DETECTIONS:,} detections in all, "
                         f"got {starts.size:,} scans x {widest}")  # fmt: skip
    return starts, ends
