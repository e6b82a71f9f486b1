"""JPDA's k-best approximation measured: on scenarios/crossing.yaml at a stated clutter rate
and P_D, the exact JPDA against JPDA with every cluster past its cap (``max_joint_events: 1``)
given the marginals of its k most probable joint events (Murty's ranking), k = 1, 10 and 100;
what the approximation changes in the figures, and what it costs a run in the fast engine.

    python benchmarks/jpda_k_best.py [--runs 50] [--clutter 100] [--p-detect 0.8]

The figures are those ``radar-ekf compare`` writes for these trackers; every tracker tracks the
same seeded scans. The cost of a run is the whole comparison's time for that tracker alone
(the simulation, the tracking and the scoring) over the runs, measured after a first run
compiled the kernels (one process).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.experiments.picture_compare import run_picture_compare  # noqa: E402
from radar_ekf.experiments.picture_simulation import checked_truth  # noqa: E402
from radar_ekf.reports.picture import picture_table  # noqa: E402
from radar_ekf.scenario.picture import load_picture  # noqa: E402
from radar_ekf.scenario.picture_trackers import TrackerEntry  # noqa: E402

TRACKERS = [TrackerEntry(name="exact", association="jpda")] + [
    TrackerEntry(name=f"k{k}", association="jpda", max_joint_events=1, k_best_events=k) for k in (1, 10, 100)
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--clutter", type=float, default=100.0)
    parser.add_argument("--p-detect", type=float, default=0.8)
    args = parser.parse_args()
    base = load_picture(ROOT / "scenarios" / "crossing.yaml")
    assert base.radar.clutter is not None
    radar = base.radar.model_copy(update={"p_detect": args.p_detect,
                                          "clutter": base.radar.clutter.model_copy(update={"per_scan": args.clutter})})
    print(f"crossing.yaml, {args.runs} runs, {args.clutter:g} false alarms a scan, P_D {args.p_detect:g}\n")
    print(f"{'JPDA':8s} {'mean GOSPA (m)':>15s} {'false tracks/h':>15s} {'swaps a run':>12s} "  # every aircraft's
          f"{'track-scans past the cap':>25s} {'s a run':>9s}")  # fmt: skip
    for entry in TRACKERS:
        picture = base.model_copy(update={"radar": radar, "trackers": [entry]})
        truth = checked_truth(picture, "crossing.yaml")
        run_picture_compare(picture, truth, 1)  # compiles the kernels
        start = time.perf_counter()
        table = picture_table(run_picture_compare(picture, truth, args.runs))
        seconds = (time.perf_counter() - start) / args.runs
        every = table[table.target == "all"].set_index(["quantity", "statistic"])["value"]
        print(f"{entry.name:8s} {every['gospa', 'mean']:15.1f} {every['false_tracks', 'per_hour']:15.2f} "
              f"{float(table[table.quantity == 'swaps']['value'].sum()):12.2f} "
              f"{every['jpda_past_cap', 'count']:25.0f} {seconds:9.3f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
