"""The files of a picture of many targets that ``radar-ekf simulate`` writes: its plots and its
truth.

Plot CSV: the measurement format of sensor/measurement_files.py (``t``, ``range_m``,
``bearing_deg``, ``elevation_deg``, the observer's ``obs_*`` columns; a scan is the rows of one
time, in order of range; a scan without a detection is one row with the three measurement
cells empty), with a ``truth`` column beside it: the name of the target that made the
detection, empty for a false alarm. The column is there for scoring; a tracker never reads it.

Truth CSV: one row per target and scan of its life: ``t``, ``target`` (its name), its position
``tgt_x_m, tgt_y_m, tgt_z_m`` and velocity ``tgt_vx_mps, tgt_vy_mps, tgt_vz_mps`` in the local
frame, ``seen`` (1 where it is in the radar's coverage) and the true observer position."""

from __future__ import annotations

import csv
import io
import typing

import numpy as np

from radar_ekf.geometry import FloatArray, wrap_360
from radar_ekf.sensor.measurement_files import LOCAL, MEASURED, csv_cell
from radar_ekf.sensor.surveillance import FALSE_ALARM

TRUTH_COLUMN = "truth"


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
