"""Measurement and truth files: the CSV format ``radar-ekf simulate`` writes and ``radar-ekf
track`` reads, and the geodetic frame (WGS-84 through pymap3d, ENU at the origin).

Measurement CSV, header required, one row per detection, in time order:

- ``t`` (s), ``range_m``, ``bearing_deg`` (from north, clockwise, -180 to 360),
  ``elevation_deg`` (above the horizontal plane, -90 to 90). All three measurement fields
  empty: a scan without a detection (the filter predicts only), alone at its time.
- A scan is the rows of one time: times never decrease, and a scan may hold several
  detections (a radar in clutter, docs/clutter.md), at most ``MAX_DETECTIONS_PER_SCAN``. Its
  rows share the observer position (and sigmas, if given). Only a tracker with an
  ``association`` reads a scan of several; the others need one detection a scan.
- Optional ``target`` (1 or 0): which detection is the target's, as ``simulate`` writes it
  for scoring. ``track`` never tells a tracker which it is; it starts the track on the first
  two scans whose target detection is known: the marked one, or a scan's only detection in a
  file without the column (track initiation in clutter is not modelled).
- The observer position the filter is to use, either local (``obs_x_m, obs_y_m, obs_z_m``:
  east, north, up) or geodetic (``obs_lat_deg, obs_lon_deg, obs_alt_m``, WGS-84, which needs an
  ``origin`` in the config), not both.
- Optional ``sigma_range_m, sigma_bearing_deg, sigma_elevation_deg``: that row's measurement
  noise, overriding the config's (an empty cell keeps the config's).

Every problem is an :class:`InputError` naming the file, the row (1-based, as a spreadsheet
shows it: the header is row 1) and the column.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radar_ekf.errors import InputError, shown
from radar_ekf.files.atomic import write_text_atomic
from radar_ekf.files.inputs import read_input_text
from radar_ekf.geometry import FloatArray, wrap_360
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


@dataclass(frozen=True)
class Measurements:
    """A measurement file in the filter's terms: ``z`` (T, 3) in m, rad, rad (NaN rows:
    missed detections), the observer in the local frame, optional per-row sigmas (m, rad, rad;
    NaN = the config's)."""

    source: str
    t: FloatArray
    z: FloatArray
    observer: FloatArray
    sigma_rows: FloatArray | None
    geodetic: bool
    clutter: FloatArray | None = None  # (T, M, 3) a scan's other detections (m, rad, rad), NaN past clutter_count
    clutter_count: np.ndarray | None = None  # (T,)
    first_crowded_row: int = 0  # the file row of the first scan of several detections (0: none)

    @property
    def detected(self) -> np.ndarray:
        return np.asarray(np.isfinite(self.z).all(axis=1))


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


def _number(text: str, source: str, row: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(source, f"row {row}, column {column}", f"expected a number, got {shown(text)}") from None
    if not math.isfinite(value):
        raise InputError(source, f"row {row}, column {column}", f"expected a finite number, got {shown(text)}")
    return value


def _check_header(header: list[str], source: str) -> None:
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise InputError(source, f"row 1, column {name[:40]}", "duplicate column")
        seen.add(name)
        if name not in KNOWN:
            close = difflib.get_close_matches(name, KNOWN, n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else f"; expected columns from: {', '.join(KNOWN)}"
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


def read_measurements(path: Path, origin: Origin | None, config_source: str = "the config") -> Measurements:
    """Read and check a measurement CSV; every problem names the row and column."""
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
    _check_header(header, source)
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
            t = _number(cells["t"], source, row, "t")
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
                z = [_number(cells[c], source, row, c) for c in MEASURED]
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
                value = _number(cells[c], source, row, c)
                if c in RANGES and not RANGES[c][0] <= value <= RANGES[c][1]:
                    raise InputError(source, f"row {row}, column {c}",
                                     f"expected {RANGES[c][0]:g} to {RANGES[c][1]:g}, got {value:g}")  # fmt: skip
                obs.append(value)
            row_sigmas = [math.nan] * 3
            for i, c in enumerate(SIGMAS):
                if has_sigmas[i] and cells[c]:
                    row_sigmas[i] = _number(cells[c], source, row, c)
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
    observer = np.array(observers, dtype=float).reshape(-1, 3)
    sigma_array = np.array(sigmas, dtype=float).reshape(-1, 3)
    sigma_array[:, 1:] = np.radians(sigma_array[:, 1:])
    scans = scans_of(source, np.array(times, dtype=float), z_array, observer, sigma_array, marks, rows,
                     TARGET in where)  # fmt: skip
    scan_times, z_array, observer, sigma_array, clutter, counts, crowded = scans
    detections = int(np.isfinite(z_array).all(axis=1).sum())
    if detections < 2:
        raise InputError(source, "", f"expected at least two scans whose target detection is known (a scan's only "
                         "detection, or one marked in the target column) to start the filter, got "
                         f"{detections}")  # fmt: skip
    if geodetic:
        assert origin is not None
        observer = enu_from_geodetic(observer[:, 0], observer[:, 1], observer[:, 2], origin)
    sigma_rows = sigma_array if any(has_sigmas) else None
    return Measurements(source, scan_times, z_array, observer, sigma_rows, geodetic, clutter, counts, crowded)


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


def scans_of(
    source: str, t: FloatArray, z: FloatArray, observer: FloatArray, sigmas: FloatArray, marks: list[int],
    rows: list[int], marked: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None, np.ndarray | None, int]:  # fmt: skip
    """The file's rows (one per detection) as scans (one per time): each scan's target detection
    (the marked one; a scan's only one in a file without marks; else NaN), the other detections
    padded (T, M, 3) with their counts (None if no scan has any), its observer and sigmas (its
    first row's: the others must agree), and the file row of the first scan of several (0: none)."""
    starts = np.flatnonzero(np.r_[True, t[1:] != t[:-1]])
    ends = np.r_[starts[1:], t.size]
    detected = np.isfinite(z[:, 0])
    target = np.full((starts.size, 3), np.nan)
    others: list[FloatArray] = []
    crowded = 0
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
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
        scan_marks = marks[a:b]
        if marked and scan_marks.count(1) > 1:
            raise InputError(source, f"row {rows[a]}, column {TARGET}", f"expected at most one target detection "
                             f"a scan, got {scan_marks.count(1)} at t = {t[a]:g} s")  # fmt: skip
        own = [i for i in range(a, b) if (scan_marks[i - a] == 1 if marked else b - a == 1)]
        if own and detected[own[0]]:
            target[k] = z[own[0]]
        rest = z[[i for i in range(a, b) if detected[i] and i not in own]]
        others.append(rest[np.argsort(rest[:, 0], kind="stable")])  # in order of range, as simulated ones are
        if b - a > 1 and not crowded:
            crowded = rows[a]
    clutter, clutter_count = None, None
    if any(part.shape[0] for part in others):
        clutter_count = np.array([part.shape[0] for part in others], dtype=np.int64)
        clutter = np.full((starts.size, int(clutter_count.max()), 3), np.nan)
        for k, part in enumerate(others):
            clutter[k, : part.shape[0]] = part
    return t[starts], target, observer[starts], sigmas[starts], clutter, clutter_count, crowded


# ----------------------------------------------------------------------------- writing


def csv_cell(value: float) -> str:
    """Full precision (the shortest repr that round-trips); empty for NaN."""
    return "" if math.isnan(value) else repr(float(value))


def measurements_csv(
    t: FloatArray, z: FloatArray, observer: FloatArray, origin: Origin | None = None, geodetic: bool = False,
    clutter: FloatArray | None = None, clutter_count: np.ndarray | None = None,
) -> str:  # fmt: skip
    """The measurement CSV text of ``z`` (T, 3; m, rad, rad; NaN rows: missed) taken from
    ``observer`` (T, 3, local); with ``geodetic`` the observer columns are WGS-84. With
    ``clutter`` (T, M, 3) and ``clutter_count`` (T,), each scan's rows are its detections in
    order of range, the ``target`` column marking the target's."""
    if clutter is not None and clutter_count is not None:
        return _scans_csv(t, z, observer, origin, geodetic, clutter, clutter_count)
    columns = ["t", *MEASURED, *(GEODETIC if geodetic else LOCAL)]
    if geodetic:
        assert origin is not None
        observer = geodetic_from_enu(observer, origin)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    bearing = wrap_360(np.degrees(z[:, 1]))
    elevation = np.degrees(z[:, 2])
    for k in range(t.size):
        writer.writerow([csv_cell(t[k]), csv_cell(z[k, 0]), csv_cell(bearing[k]), csv_cell(elevation[k]),
                         *(csv_cell(v) for v in observer[k])])  # fmt: skip
    return out.getvalue()


def _scans_csv(
    t: FloatArray, z: FloatArray, observer: FloatArray, origin: Origin | None, geodetic: bool, clutter: FloatArray,
    clutter_count: np.ndarray,
) -> str:  # fmt: skip
    """:func:`measurements_csv` with several detections a scan and the ``target`` column."""
    if geodetic:
        assert origin is not None
        observer = geodetic_from_enu(observer, origin)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["t", *MEASURED, *(GEODETIC if geodetic else LOCAL), TARGET])
    for k in range(t.size):
        scan = [(z[k], "1")] if np.isfinite(z[k]).all() else []
        scan += [(point, "0") for point in clutter[k, : int(clutter_count[k])]]
        scan.sort(key=lambda item: float(item[0][0]))
        where = [csv_cell(v) for v in observer[k]]
        if not scan:
            writer.writerow([csv_cell(t[k]), "", "", "", *where, ""])
        for point, mark in scan:
            writer.writerow([csv_cell(t[k]), csv_cell(point[0]), csv_cell(float(wrap_360(np.degrees(point[1])))),
                             csv_cell(float(np.degrees(point[2]))), *where, mark])  # fmt: skip
    return out.getvalue()


def truth_csv(
    t: FloatArray,
    target_position: FloatArray,
    target_velocity: FloatArray,
    observer: FloatArray,
    origin: Origin | None = None,
) -> str:
    """The truth beside a measurement file: target position and velocity and the true
    observer position (local, and geodetic with an origin)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    columns = ["t", "tgt_x_m", "tgt_y_m", "tgt_z_m", "tgt_vx_mps", "tgt_vy_mps", "tgt_vz_mps", *LOCAL]
    geo_target = geo_observer = None
    if origin is not None:
        columns += ["tgt_lat_deg", "tgt_lon_deg", "tgt_alt_m", *GEODETIC]
        geo_target, geo_observer = geodetic_from_enu(target_position, origin), geodetic_from_enu(observer, origin)
    writer.writerow(columns)
    for k in range(t.size):
        row = [t[k], *target_position[k], *target_velocity[k], *observer[k]]
        if geo_target is not None and geo_observer is not None:
            row += [*geo_target[k], *geo_observer[k]]
        writer.writerow([csv_cell(v) for v in row])
    return out.getvalue()


def write_simulation(meas_path: Path, truth_path: Path, texts: tuple[str, str]) -> None:
    """Write the measurement and truth files, each atomically."""
    write_text_atomic(meas_path, texts[0])
    write_text_atomic(truth_path, texts[1])
