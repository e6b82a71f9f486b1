"""The tracker of a picture measured on scenarios/crossing.yaml (issue 32's targets): how soon
and how fully it holds each aircraft, how many false tracks it confirms, its GOSPA against the
yardstick, and what it costs in each engine.

    python benchmarks/picture_tracking.py [--runs 200] [--reference-runs 10]

The figures are those ``radar-ekf compare scenarios/crossing.yaml --runs N`` writes (the
file's trackers: ``gnn`` with M of N, ``gnn-score`` with the track score, ``gnn-ct`` and
``gnn-imm`` with a CT EKF and a CV-CT IMM per track, ``jpda``, ``mht``, and the ``true-association`` yardstick,
the M-of-N tracker handed each aircraft's own detections), printed as the issue's targets read
them. Each tracker's time of a run is measured inside one process, after its kernel is
compiled (the first run left out), as the median over the runs; the ratio is the reference
engine's median over the fast engine's.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.experiments.picture_compare import engine_tracker, run_picture_compare, tracker_settings  # noqa: E402
from radar_ekf.experiments.picture_simulation import checked_truth, simulate_picture  # noqa: E402
from radar_ekf.reports.picture import picture_table  # noqa: E402
from radar_ekf.scenario.picture import load_picture  # noqa: E402


def value(table, tracker: str, quantity: str, target: str, statistic: str) -> float:  # type: ignore[no-untyped-def]
    hit = table[(table.tracker == tracker) & (table.quantity == quantity) & (table.target == target)
                & (table.statistic == statistic)]  # fmt: skip
    return float(hit["value"].iloc[0])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--reference-runs", type=int, default=10)
    args = parser.parse_args()
    picture = load_picture(ROOT / "scenarios" / "crossing.yaml")
    truth = checked_truth(picture, "crossing.yaml")
    table = picture_table(run_picture_compare(picture, truth, args.runs))
    radar = picture.radar
    clutter = radar.clutter.per_scan if radar.clutter is not None else 0.0
    print(f"crossing.yaml: {args.runs} runs of {picture.duration_s:g} s, {len(picture.targets)} aircraft, "
          f"P_D {radar.p_detect:g}, {clutter:g} false alarms a scan\n")  # fmt: skip
    yardstick = value(table, "true-association", "gospa", "all", "mean")
    for tracker in (e.name for e in picture.trackers if e.association != "truth"):
        print(f"{tracker}:")
        print(f"  {'aircraft':10s} {'held within 5 scans':>20s} {'completeness':>13s} {'swaps a run':>12s} "
              f"{'position RMSE / bound':>22s}")  # fmt: skip
        for name in picture.target_names():
            print(f"  {name:10s} {value(table, tracker, 'held_within_5_scans', name, 'share'):20.1%} "
                  f"{value(table, tracker, 'completeness', name, 'mean'):13.3f} "
                  f"{value(table, tracker, 'swaps', name, 'mean'):12.2f} "
                  f"{value(table, tracker, 'position_rmse_over_bound', name, 'held'):21.2f}x")  # fmt: skip
        held = [value(table, tracker, "held_within_5_scans", n, "share") for n in picture.target_names()]
        gospa = value(table, tracker, "gospa", "all", "mean")
        print(f"  every aircraft held within 5 scans in {min(held):.1%} of runs at least (mean {np.mean(held):.1%})")
        print(f"  false confirmed tracks: {value(table, tracker, 'false_tracks', 'all', 'count'):.0f} "
              f"({value(table, tracker, 'false_tracks', 'all', 'per_hour'):.2f} an hour of radar time)")  # fmt: skip
        print(f"  mean GOSPA {gospa:.0f} m, true-association {yardstick:.0f} m: ratio {gospa / yardstick:.2f}\n")
    batch = simulate_picture(picture, truth, range(max(args.reference_runs, 2)))
    for entry in (e for e in picture.trackers if e.association != "truth"):
        settings = tracker_settings(picture.radar, entry)
        track_picture_fast = engine_tracker("fast", settings.association)
        track_picture = engine_tracker("reference", settings.association)
        fast, reference = [], []
        for r in range(len(batch.seeds)):
            args_r = (truth.t, batch.scans[r], batch.counts[r], batch.observer_used[r], settings)
            started = time.perf_counter()
            track_picture_fast(*args_r)
            fast.append(time.perf_counter() - started)
            started = time.perf_counter()
            track_picture(*args_r)
            reference.append(time.perf_counter() - started)
        fast_s, reference_s = float(np.median(fast[1:])), float(np.median(reference))
        print(f"{entry.name}: time a run (median, in one process): fast {fast_s * 1e3:.1f} ms, reference "
              f"{reference_s * 1e3:.0f} ms ({len(reference)} runs): {reference_s / fast_s:.0f} times")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
