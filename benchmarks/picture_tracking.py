"""The tracker of a picture measured on scenarios/crossing.yaml (issue 32's targets): how soon
and how fully it holds each aircraft, how many false tracks it confirms, its GOSPA against a
yardstick, and what it costs in each engine.

    python benchmarks/picture_tracking.py [--runs 200] [--reference-runs 10]

The tracker: global nearest neighbour, two-point initiation under 400 m/s, 3-of-4 confirmation,
3 misses to delete, a CV EKF per track (sigma_w = 2 m/s^2), the gate at chi2_3(0.999). The
yardstick is the same tracker handed each aircraft's own detections alone (no false alarm,
no other aircraft): what association itself costs is the difference. GOSPA: c = 2 km, p = 2,
alpha = 2, on 3-D position, over every scan of every run. The time of a run is measured inside
one process, after the kernel is compiled (the first run is left out), as the median of the
runs; the ratio is the reference engine's median over the fast engine's.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.evaluation.gospa import gospa_over_scans  # noqa: E402
from radar_ekf.evaluation.picture import false_track_ids, false_tracks_per_hour, held_by, truth_records  # noqa: E402
from radar_ekf.experiments.picture_simulation import checked_truth, simulate_picture  # noqa: E402
from radar_ekf.filters.fast.gnn_tracker import track_picture_fast  # noqa: E402
from radar_ekf.filters.models import measurement_noise  # noqa: E402
from radar_ekf.filters.reference.gnn_tracker import track_picture  # noqa: E402
from radar_ekf.scenario.picture import load_picture  # noqa: E402
from radar_ekf.sensor.surveillance import PADDING  # noqa: E402
from radar_ekf.stats import chi2_quantile  # noqa: E402
from radar_ekf.tracking.gnn import GnnTracker  # noqa: E402
from radar_ekf.tracking.logic import CONFIRMED, HistoryLogic  # noqa: E402

CUTOFF, ORDER = 2000.0, 2.0


def confirmed(ids: np.ndarray, status: np.ndarray, state: np.ndarray, observer: np.ndarray):  # type: ignore[no-untyped-def]
    positions = state[..., 3:] + observer[:, None, :]
    positions[status != CONFIRMED] = np.nan
    return positions, np.where(status == CONFIRMED, ids, -1)


def own_detections(scans: np.ndarray, labels: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Target n's detections alone, as scans (T, 1, 3) with their counts."""
    mine = labels == n
    out = np.full((scans.shape[0], 1, 3), np.nan)
    counts = mine.sum(axis=1).astype(np.int64)
    for k in np.flatnonzero(counts):
        out[k, 0] = scans[k][mine[k]][0]
    return out, counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--reference-runs", type=int, default=10)
    args = parser.parse_args()
    picture = load_picture(ROOT / "scenarios" / "crossing.yaml")
    truth = checked_truth(picture, "crossing.yaml")
    radar = picture.radar
    assert radar.clutter is not None and radar.coverage is not None and radar.coverage.max_range_m is not None
    volume = (
        radar.coverage.max_range_m
        * 2
        * math.pi
        * math.radians(radar.clutter.max_elevation_deg - radar.coverage.min_elevation_deg)
    )
    R = measurement_noise(radar.sigma_range_m, math.radians(radar.sigma_bearing_deg),
                          math.radians(radar.sigma_elevation_deg))  # fmt: skip
    settings = GnnTracker(2.0, R, chi2_quantile(0.999, 3), radar.p_detect, radar.clutter.per_scan / volume,
                          HistoryLogic(3, 4, 3), 400.0)  # fmt: skip
    batch = simulate_picture(picture, truth, range(args.runs))
    truths = np.where(truth.seen[..., None], truth.target_position, np.nan)
    names = picture.target_names()
    soon = np.zeros(len(names))
    completeness = np.zeros(len(names))
    false_total, swaps, gospa, yard = 0, np.zeros(len(names)), [], []
    fast_seconds, reference_seconds = [], []
    for r in range(args.runs):
        observer = batch.observer_used[r]
        started = time.perf_counter()
        ids, status, state, _ = track_picture_fast(truth.t, batch.scans[r], batch.counts[r], observer, settings)
        fast_seconds.append(time.perf_counter() - started)
        positions, held_ids = confirmed(ids, status, state, observer)
        held = held_by(truths, positions, held_ids, CUTOFF, ORDER)
        for n, record in enumerate(truth_records(truth.t, held, truth.seen)):
            soon[n] += record.time_to_first_track_s <= 5 * radar.dt_s
            completeness[n] += record.completeness
            swaps[n] += record.swaps
        false_total += false_track_ids(held, held_ids).size
        gospa.append(gospa_over_scans(truths, positions, CUTOFF, ORDER)[:, 0])
        alone = []
        for n in range(len(names)):  # the yardstick: each aircraft's own detections, tracked alone
            scans, counts = own_detections(batch.scans[r], batch.labels[r], n)
            i, s, x, _ = track_picture_fast(truth.t, scans, counts, observer, settings)
            alone.append(confirmed(i, s, x, observer)[0])
        width = max(a.shape[1] for a in alone)
        merged = np.concatenate([np.pad(a, ((0, 0), (0, width - a.shape[1]), (0, 0)), constant_values=np.nan)
                                 for a in alone], axis=1)  # fmt: skip
        yard.append(gospa_over_scans(truths, merged, CUTOFF, ORDER)[:, 0])
    for r in range(min(args.reference_runs, args.runs)):
        started = time.perf_counter()
        track_picture(truth.t, batch.scans[r], batch.counts[r], batch.observer_used[r], settings)
        reference_seconds.append(time.perf_counter() - started)
    hours = args.runs * picture.duration_s / 3600.0
    detections = int((batch.labels != PADDING).sum())
    print(f"crossing.yaml: {args.runs} runs of {picture.duration_s:g} s, {len(names)} aircraft, P_D {radar.p_detect}, "
          f"{radar.clutter.per_scan:g} false alarms a scan; {detections} detections in all\n")  # fmt: skip
    print(f"{'aircraft':10s} {'held within 5 scans':>20s} {'completeness':>13s} {'swaps a run':>12s}")
    for n, name in enumerate(names):
        print(
            f"{name:10s} {soon[n] / args.runs:20.1%} {completeness[n] / args.runs:13.3f} {swaps[n] / args.runs:12.2f}"
        )
    mean_gospa, mean_yard = float(np.mean(np.concatenate(gospa))), float(np.mean(np.concatenate(yard)))
    print(f"\nfalse confirmed tracks: {false_total} in {hours:.1f} h of radar time "
          f"({false_tracks_per_hour(false_total, hours * 3600.0):.2f} an hour)")  # fmt: skip
    print(f"mean GOSPA: GNN {mean_gospa:.0f} m, yardstick (true association) {mean_yard:.0f} m: "
          f"ratio {mean_gospa / mean_yard:.2f}")  # fmt: skip
    fast, reference = float(np.median(fast_seconds[1:])), float(np.median(reference_seconds))
    print(f"time a run (median, in one process): fast {fast * 1e3:.1f} ms, reference {reference * 1e3:.0f} ms "
          f"({len(reference_seconds)} runs): {reference / fast:.0f} times")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
