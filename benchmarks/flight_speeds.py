"""How far each tracker's speed estimate runs off on recorded flights: per tracker of a scenario's
``filters:``, the runs whose speed estimate exceeds twice the aircraft's own greatest speed in
that run at any scan (issue 34's target), the largest such ratio, the runs failed, and where each
excursion begins: within a track's first SETTLE_SCANS estimates (the two-point start), at the
re-acquisition after a coverage gap (a gap of at least GAP_SCANS scans between the last few
detections before it), or elsewhere.

    python benchmarks/flight_speeds.py [SCENARIO] [--runs N]   # default flights-compare, 200 runs: ~10 s

The runs are the comparison's own (run i from the scenario's SeedSequence child i), filtered on
the fast engine, every run's whole track kept (N x T x 6 per tracker: 200 x 301 here).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.api import load_scenario  # noqa: E402
from radar_ekf.experiments.filter_choice import resolved_filters  # noqa: E402
from radar_ekf.experiments.filter_runs import run_filter  # noqa: E402
from radar_ekf.experiments.simulation import simulate_batch  # noqa: E402

SETTLE_SCANS = 20  # a two-point start's estimates (evaluation/envelope.py's SETTLE_STEPS)
GAP_SCANS = 3  # scans between two detections that make a coverage gap
RECENT = 4  # the detections before the excursion searched for a gap


def excursion_causes(ratio: np.ndarray, detected: np.ndarray) -> tuple[int, int, int, list[int]]:
    """Of the runs whose ``ratio`` (N, T) passes 2: how many first pass it at the start, after a
    gap (and the longest such gaps, in scans) or elsewhere."""
    start = after_gap = elsewhere = 0
    gaps: list[int] = []
    for n in np.flatnonzero(np.nanmax(ratio, axis=1) > 2.0):
        k = int(np.argmax(ratio[n] > 2.0))
        scans = np.flatnonzero(detected[n, : k + 1])
        if k - scans[0] < SETTLE_SCANS:
            start += 1
            continue
        longest = int(np.diff(scans[-RECENT:]).max()) if scans.size > 1 else 0
        if longest >= GAP_SCANS:
            after_gap += 1
            gaps.append(longest)
        else:
            elsewhere += 1
    return start, after_gap, elsewhere, sorted(gaps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "flights-compare.yaml"))
    parser.add_argument("--runs", type=int, default=200)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    batch = simulate_batch(scenario, range(args.runs))
    own = np.nanmax(np.linalg.norm(batch.filter_truth[..., :3], axis=2), axis=1)  # each run's greatest speed
    print(f"{scenario.name}, {args.runs} runs: runs whose speed estimate passes 2 x the aircraft's greatest speed")
    print(
        "| tracker | runs past 2 x | largest ratio | runs failed | at the start | after a gap | elsewhere | "
        "the gaps, scans |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---|")  # fmt: skip
    detected = np.isfinite(batch.z).all(axis=-1)
    for resolved in resolved_filters(scenario):
        _, track, _ = run_filter(scenario, batch, resolved)
        speed = np.nanmax(np.linalg.norm(track.x[..., :3], axis=2), axis=1)
        ratio = speed / own
        per_scan = np.linalg.norm(track.x[..., :3], axis=2) / own[:, None]
        start, after_gap, elsewhere, gaps = excursion_causes(per_scan, detected)
        print(f"| `{resolved.name}` | {int(np.sum(ratio > 2.0))} | {np.nanmax(ratio):.3g} | "
              f"{int(np.sum(track.failed_at >= 0))} | {start} | {after_gap} | {elsewhere} | "
              f"{', '.join(map(str, gaps))} |")  # fmt: skip


if __name__ == "__main__":
    main()
