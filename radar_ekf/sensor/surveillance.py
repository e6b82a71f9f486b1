"""A surveillance radar's scans of many targets: each target's detections (sensor/measure.py,
from streams of its own), false alarms uniform over the surveillance region, and every scan's
detections together in order of range, with no name on them. The label of each detection (which
target made it, or none) travels beside the scans for scoring only: a tracker is never handed it.

False alarms (Bar-Shalom, Willett and Tian, "Tracking and Data Fusion", 2011, sec. 2.1): a
Poisson number with mean ``per_scan`` each scan, each uniform in range over ``[0, R_max]``, in
bearing over ``[-pi, pi)`` and in elevation over ``[e_min, e_max]``: a constant density per unit
of (range, bearing, elevation), the measurement space the filters gate in."""

from __future__ import annotations

import typing

import numpy as np

from radar_ekf.geometry import FloatArray, wrap_pi

FALSE_ALARM = -1  # the label of a detection no target made
PADDING = -2  # the label of a slot past a scan's count


def surveillance_false_alarms(rng: np.random.Generator, steps: int, per_scan: float, max_range_m: float,
                              elevations_rad: tuple[float, float]) -> tuple[FloatArray, np.ndarray]:  # fmt: skip
    """One run's false alarms (P, 3), scan after scan, and each scan's count (T,): the counts
    drawn first, for every scan, then the points in scan order, from ``rng`` alone."""
    counts = rng.poisson(per_scan, size=steps)
    total = int(counts.sum())
    low = np.array([0.0, -np.pi, elevations_rad[0]])
    high = np.array([max_range_m, np.pi, elevations_rad[1]])
    points = low + rng.random((total, 3)) * (high - low)
    points[:, 1] = wrap_pi(points[:, 1])
    return points, counts


def merged_scans(
    target_detections: typing.Sequence[FloatArray], false_alarms: FloatArray, false_counts: np.ndarray
) -> tuple[FloatArray, np.ndarray, np.ndarray]:
    """One run's scans: the detections of every target (each (T, 3), NaN where it was not
    detected) and the false alarms (P, 3, with their counts (T,)) merged scan by scan in order
    of range. Returns the scans (T, M, 3) padded with NaN, their labels (T, M: the target's
    index, :data:`FALSE_ALARM` or :data:`PADDING`) and counts (T,)."""
    steps = false_counts.size
    first = np.cumsum(false_counts) - false_counts
    scans: list[tuple[FloatArray, np.ndarray]] = []
    for k in range(steps):
        points = [false_alarms[first[k] : first[k] + false_counts[k]]]
        labels = [np.full(int(false_counts[k]), FALSE_ALARM, dtype=np.int64)]
        for n, detections in enumerate(target_detections):
            if np.isfinite(detections[k]).all():
                points.append(detections[k][None, :])
                labels.append(np.array([n], dtype=np.int64))
        here, label = np.concatenate(points), np.concatenate(labels)
        order = np.argsort(here[:, 0], kind="stable")  # in order of range, as a radar reports them
        scans.append((here[order], label[order]))
    counts = np.array([label.size for _, label in scans], dtype=np.int64)
    width = int(counts.max(initial=0))
    out = np.full((steps, width, 3), np.nan)
    labels_out = np.full((steps, width), PADDING, dtype=np.int64)
    for k, (here, label) in enumerate(scans):
        out[k, : label.size] = here
        labels_out[k, : label.size] = label
    return out, labels_out, counts
