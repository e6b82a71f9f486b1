"""The Paris air picture's figures as issue 33's targets read them, from a committed or fresh
``radar-ekf compare scenarios/paris-cdg.yaml`` folder: for the aircraft the radar sees for a
minute at least, each tracker's completeness (the share of the time in coverage a confirmed
track holds the aircraft; its least and its mean), its false confirmed tracks an hour, and the
aircraft whose position RMSE is past twice its own bound.

    python benchmarks/air_picture.py [results/paris-cdg]

Beside each aircraft's completeness it prints the most any tracker whose tracks start on two
detections and confirm on the third (every tracker of the file; the score confirms later
still) could reach with every scan detected: in each stretch of scans in coverage the first two
are never held, so the bound is ``sum over stretches of max(0, n - 2) / sum of n``. An aircraft
seen 17 scans in one stretch cannot be held more than 15/17 = 0.88 of its time by any of them.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.experiments.picture_simulation import checked_truth, with_aircraft  # noqa: E402
from radar_ekf.scenario.picture import load_picture  # noqa: E402

MINUTE_S = 60.0


def main() -> int:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "results" / "paris-cdg"
    path = ROOT / "scenarios" / "paris-cdg.yaml"
    picture = with_aircraft(load_picture(path), str(path))
    truth = checked_truth(picture, str(path))
    seen_s = truth.seen.sum(axis=0) * picture.radar.dt_s
    names = np.array(picture.target_names())
    long = set(names[seen_s >= MINUTE_S])
    print(f"{len(names)} aircraft in the picture, {len(long)} seen for a minute at least "
          f"(mean {np.mean(seen_s[seen_s >= MINUTE_S]) / 60:.1f} min)\n")  # fmt: skip
    bound = {name: confirmation_bound(truth.seen[:, n]) for n, name in enumerate(names) if name in long}
    unreachable = sorted((b, name) for name, b in bound.items() if b < 0.95)
    print(f"{len(unreachable)} of {len(long)} aircraft cannot be held 95 % of their time by a tracker that confirms "
          f"on its third detection, whatever it does: {', '.join(f'{name} {b:.3f}' for b, name in unreachable)}\n")
    table = pd.read_csv(folder / "compare.csv")
    for tracker in dict.fromkeys(table["tracker"]):
        rows = table[table["tracker"] == tracker]
        held = rows[(rows["quantity"] == "completeness") & rows["target"].isin(long)]["value"]
        ratio = rows[(rows["quantity"] == "position_rmse_over_bound") & rows["target"].isin(long)]
        false = float(rows[(rows["quantity"] == "false_tracks") & (rows["statistic"] == "per_hour")]["value"].iloc[0])
        past = ratio[ratio["value"] > 2.0]
        completeness = rows[(rows["quantity"] == "completeness") & rows["target"].isin(long)]
        short = [f"{t} {v:.3f}" for t, v in zip(completeness["target"], completeness["value"], strict=True)
                 if v < 0.95 and bound[t] >= 0.95]  # fmt: skip
        print(f"{tracker}: completeness least {held.min():.3f}, mean {held.mean():.3f}; "
              f"{false:.2f} false confirmed tracks an hour; position RMSE over its bound: median "
              f"{ratio['value'].median():.2f}, past 2 for {len(past)} of {len(ratio)} aircraft "
              f"({', '.join(f'{t} {v:.2f}' for t, v in zip(past['target'], past['value'], strict=True))}); "
              f"held under 95 % though the bound allows it: {len(short)} ({', '.join(short)})")  # fmt: skip
    return 0


def confirmation_bound(seen: np.ndarray) -> float:
    """The share of an aircraft's scans in coverage (``seen``, (T,) bool) a tracker that starts
    on two detections and confirms on the third could hold with every scan detected."""
    edges = np.flatnonzero(np.diff(np.r_[0, seen.astype(int), 0]))
    lengths = edges[1::2] - edges[::2]
    return float(np.maximum(lengths - 2, 0).sum() / lengths.sum())


if __name__ == "__main__":
    raise SystemExit(main())
