"""The files of a picture of many targets that ``radar-ekf simulate`` writes: its plots and its
truth.

Plot CSV: the measurement format of sensor/measurement_files.py (``t``, ``range_m``,
``bearing_deg``, ``elevation_deg``, the observer's ``obs_*`` columns; a scan is the rows of one
time, in order of range; a scan without a detection is one row with the three measurement
cells empty), with a ``truth`` column beside it: the name of the target that made the
detection, empty for a false alarm. The column is there for scoring; a tracker never reads it.

``radar-ekf track`` reads a plot file in that format, the observer local or geodetic as in a
measurement file (no per-row sigma and no ``target`` column: a picture's tracker takes its
noise from the config); a ``truth`` column, when there, is skipped unread, so a file with it
and one without it are tracked alike. A scan may hold up to ``MAX_DETECTIONS_PER_SCAN``
detections; times never decrease, and scans are at least 1 ms apart (a scan is the rows of one
time, so a file with a time of its own for every plot is refused rather than tracked a
millisecond at a time); ranges are at least 1 m.

Truth CSV: one row per target and scan of its life: ``t``, ``target`` (its name), its position
``tgt_x_m, tgt_y_m, tgt_z_m`` and velocity ``tgt_vx_mps, tgt_vy_mps, tgt_vz_mps`` in the local
frame, ``seen`` (1 where it is in the radar's coverage) and the true observer position.
``track --truth`` reads it back to score the tracks: each row's time must be one of the plot
file's scans (the bytes ``simulate`` wrote; a target's scans it is not listed at are scans it
is not in the picture)."""

from __future__ import annotations

import csv
import io
import math
import re
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radar_ekf.errors import InputError, shown
from radar_ekf.files.inputs import read_input_text
from radar_ekf.geometry import FloatArray, wrap_360
from radar_ekf.scenario.schema import Origin
from radar_ekf.sensor.detection_rows import (
    GEODETIC,
    LOCAL,
    MEASURED,
    enu_from_geodetic,
    number_cell,
    read_detection_rows,
    scan_bounds,
)
from radar_ekf.sensor.measurement_files import csv_cell
from radar_ekf.sensor.surveillance import FALSE_ALARM

TRUTH_COLUMN = "truth"
PLOT_COLUMNS = ("t", *MEASURED, *LOCAL, *GEODETIC, TRUTH_COLUMN)
TRUTH_STATE = ("tgt_x_m", "tgt_y_m", "tgt_z_m", "tgt_vx_mps", "tgt_vy_mps", "tgt_vz_mps")
TRUTH_COLUMNS = ("t", "target", *TRUTH_STATE, "seen", *LOCAL)
MAX_TRUTH_CELLS = 5_000_000  # scans x targets of a truth file's arrays: about 250 MB of float64 and flags
MIN_SCAN_INTERVAL_S = 1e-3  # a scan is the rows of one time: scans closer than this are one radar's plots apart
MIN_PLOT_RANGE_M = 1.0  # a detection nearer than this is no aircraft's (and its speed ball's volume underflows)
MAX_TRUTH_TARGETS = 200  # as a picture's targets (scenario/picture.MAX_TARGETS)
TARGET_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


@dataclass(frozen=True)
class Plots:
    """A plot file as a tracker takes it: scan times (T,), the scans (T, M, 3; m, rad, rad) in
    order of range with their counts (T,), NaN past them, and the observer (T, 3, local)."""

    source: str
    t: FloatArray
    scans: FloatArray
    counts: np.ndarray
    observer: FloatArray


def read_plots(path: Path, origin: Origin | None, config_source: str = "the config") -> Plots:
    """Read and check a plot file (module docstring); every problem names the row and column."""
    read = read_detection_rows(path, origin, config_source, PLOT_COLUMNS)
    starts, ends = scan_bounds(read.source, read.t, read.z, read.observer, read.sigmas, read.rows)
    if starts.size < 2:
        raise InputError(read.source, "", f"expected at least two scans (times) to start a track, got {starts.size}")
    scan_t = read.t[starts]
    close = np.flatnonzero(np.diff(scan_t) < MIN_SCAN_INTERVAL_S)
    if close.size:
        k = int(close[0]) + 1
        raise InputError(read.source, f"row {read.rows[int(starts[k])]}, column t", f"expected scans at least "
                         f"{MIN_SCAN_INTERVAL_S:g} s apart (a scan is the rows of one time), got t = {scan_t[k]!r} "
                         f"s after {scan_t[k - 1]!r} s")  # fmt: skip
    near = np.flatnonzero(read.z[:, 0] < MIN_PLOT_RANGE_M)
    if near.size:
        row = read.rows[int(near[0])]
        raise InputError(read.source, f"row {row}, column range_m", f"expected a range of at least "
                         f"{MIN_PLOT_RANGE_M:g} m, got {read.z[int(near[0]), 0]:g}")  # fmt: skip
    detected = np.isfinite(read.z[:, 0])
    counts = np.add.reduceat(detected.astype(np.int64), starts)
    scans = np.full((starts.size, int(counts.max()), 3), np.nan)
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
        here = read.z[a:b][detected[a:b]]
        scans[k, : here.shape[0]] = here[np.argsort(here[:, 0], kind="stable")]  # in order of range
    observer = read.observer[starts]
    if read.geodetic:
        assert origin is not None
        observer = enu_from_geodetic(observer[:, 0], observer[:, 1], observer[:, 2], origin)
    return Plots(read.source, read.t[starts], scans, counts, observer)


@dataclass(frozen=True)
class PlotTruth:
    """A picture's truth file at a plot file's scans: the targets' names, (T, n, 3) positions
    and velocities (NaN where a target is not listed) and ``seen`` (T, n)."""

    names: list[str]
    position: FloatArray
    velocity: FloatArray
    seen: np.ndarray


def read_picture_truth(path: Path, scan_times: FloatArray) -> PlotTruth:
    """Read and check a picture's truth file (module docstring) against the plot file's
    ``scan_times``; every problem names the row and column."""
    source = str(path)
    reader = csv.reader(io.StringIO(read_input_text(path, "a CSV file"), newline=""))
    try:
        header = [name.strip() for name in next(reader)]
    except StopIteration:
        raise InputError(source, "row 1", "expected a header row, the file is empty") from None
    except csv.Error as exc:
        raise InputError(source, "row 1", f"not a CSV row ({exc})") from None
    for name in header:
        if name not in TRUTH_COLUMNS:
            raise InputError(source, f"row 1, column {name[:40] or '(empty)'}", "unknown column; expected columns "
                             f"from: {', '.join(TRUTH_COLUMNS)}")  # fmt: skip
        if header.count(name) > 1:
            raise InputError(source, f"row 1, column {name}", "duplicate column")
    for name in TRUTH_COLUMNS[:-3]:
        if name not in header:
            raise InputError(source, f"row 1, column {name}", "required column is missing")
    where = {name: i for i, name in enumerate(header)}
    scan_of = {float(t): k for k, t in enumerate(scan_times)}
    names: dict[str, int] = {}
    entries: list[tuple[int, int, list[float], bool]] = []
    taken: set[tuple[int, int]] = set()
    try:
        for fields in reader:
            row = reader.line_num
            if not fields or all(not f.strip() for f in fields):
                continue
            if len(fields) != len(header):
                raise InputError(source, f"row {row}", f"expected {len(header)} fields as in the header, got "
                                 f"{len(fields)}")  # fmt: skip
            cells = {name: fields[i].strip() for name, i in where.items()}
            k = scan_of.get(number_cell(cells["t"], source, row, "t"))
            if k is None:
                raise InputError(source, f"row {row}, column t", f"expected the time of one of the plot file's "
                                 f"scans, got {shown(cells['t'])}")  # fmt: skip
            name = cells["target"]
            if not TARGET_NAME.match(name):
                raise InputError(source, f"row {row}, column target", f"expected a target's name (letters, digits, "
                                 f"'.', '_', '-'), got {shown(name)}")  # fmt: skip
            if name not in names and len(names) >= MAX_TRUTH_TARGETS:
                raise InputError(source, f"row {row}, column target", f"expected at most {MAX_TRUTH_TARGETS} "
                                 "targets")  # fmt: skip
            n = names.setdefault(name, len(names))
            if (k, n) in taken:
                raise InputError(source, f"row {row}", f"expected one row a target and scan, got {name} twice at "
                                 f"t = {cells['t']}")  # fmt: skip
            taken.add((k, n))
            if cells["seen"] not in ("0", "1"):
                raise InputError(source, f"row {row}, column seen", f"expected 1 (in coverage) or 0, got "
                                 f"{shown(cells['seen'])}")  # fmt: skip
            values = [number_cell(cells[c], source, row, c) for c in TRUTH_STATE]
            entries.append((k, n, values, cells["seen"] == "1"))
    except csv.Error as exc:
        raise InputError(source, f"row {reader.line_num}", f"not a CSV row ({exc})") from None
    if not entries:
        raise InputError(source, "row 2", "expected rows of targets after the header, the file has none")
    if scan_times.size * len(names) > MAX_TRUTH_CELLS:
        raise InputError(source, "", f"expected at most {MAX_TRUTH_CELLS:,} scans x targets, got "
                         f"{scan_times.size:,} x {len(names)}")  # fmt: skip
    states = np.full((scan_times.size, len(names), 6), math.nan)
    seen = np.zeros((scan_times.size, len(names)), dtype=bool)
    for k, n, row_state, covered in entries:
        states[k, n], seen[k, n] = row_state, covered
    return PlotTruth(list(names), states[..., :3], states[..., 3:], seen)


def plots_csv(t: FloatArray, scans: FloatArray, labels: np.ndarray, counts: np.ndarray, observer: FloatArray,
              names: typing.Sequence[str]) -> str:  # fmt: skip
    """One run's plot file (module docstring): ``scans`` (T, M, 3; m, rad, rad), their
    ``labels`` (T, M) and ``counts`` (T,), taken from ``observer`` (T, 3)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["t", *MEASURED, *LOCAL, TRUTH_COLUMN])
    for k in range(t.size):
        where = [csv_cell(v) for v in observer[k]]
        if counts[k] == 0:
            writer.writerow([csv_cell(t[k]), "", "", "", *where, ""])
        for m in range(int(counts[k])):
            point, label = scans[k, m], int(labels[k, m])
            writer.writerow([csv_cell(t[k]), csv_cell(point[0]), csv_cell(float(wrap_360(np.degrees(point[1])))),
                             csv_cell(float(np.degrees(point[2]))), *where,
                             "" if label == FALSE_ALARM else names[label]])  # fmt: skip
    return out.getvalue()


def picture_truth_csv(t: FloatArray, position: FloatArray, velocity: FloatArray, alive: np.ndarray,
                      seen: np.ndarray, observer: FloatArray, names: typing.Sequence[str]) -> str:  # fmt: skip
    """The picture's truth file (module docstring), from (T, n, 3) positions and velocities,
    (T, n) ``alive`` and ``seen``, and the true observer (T, 3)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["t", "target", "tgt_x_m", "tgt_y_m", "tgt_z_m", "tgt_vx_mps", "tgt_vy_mps", "tgt_vz_mps",
                     "seen", *LOCAL])  # fmt: skip
    for k in range(t.size):
        for n in np.flatnonzero(alive[k]):
            writer.writerow([csv_cell(t[k]), names[int(n)], *(csv_cell(v) for v in position[k, n]),
                             *(csv_cell(v) for v in velocity[k, n]), "1" if seen[k, n] else "0",
                             *(csv_cell(v) for v in observer[k])])  # fmt: skip
    return out.getvalue()
