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
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.files.atomic import write_text_atomic
from radar_ekf.geometry import FloatArray, wrap_360
from radar_ekf.scenario.schema import Origin
from radar_ekf.sensor.detection_rows import (
    GEODETIC,
    LOCAL,
    MEASURED,
    SIGMAS,
    TARGET,
    enu_from_geodetic,
    geodetic_from_enu,
    read_detection_rows,
    scan_bounds,
)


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


# ----------------------------------------------------------------------------- reading


def read_measurements(path: Path, origin: Origin | None, config_source: str = "the config") -> Measurements:
    """Read and check a measurement CSV; every problem names the row and column."""
    read = read_detection_rows(path, origin, config_source)
    source, geodetic, z_array, observer, sigma_array = read.source, read.geodetic, read.z, read.observer, read.sigmas
    has_sigmas = [c in read.header for c in SIGMAS]
    scans = scans_of(source, read.t, z_array, observer, sigma_array, read.marks, read.rows, TARGET in read.header)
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


def scans_of(
    source: str, t: FloatArray, z: FloatArray, observer: FloatArray, sigmas: FloatArray, marks: list[int],
    rows: list[int], marked: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None, np.ndarray | None, int]:  # fmt: skip
    """The file's rows (one per detection) as scans (one per time): each scan's target detection
    (the marked one; a scan's only one in a file without marks; else NaN), the other detections
    padded (T, M, 3) with their counts (None if no scan has any), its observer and sigmas (its
    first row's: the others must agree), and the file row of the first scan of several (0: none)."""
    starts, ends = scan_bounds(source, t, z, observer, sigmas, rows)
    detected = np.isfinite(z[:, 0])
    target = np.full((starts.size, 3), np.nan)
    others: list[FloatArray] = []
    crowded = 0
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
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
