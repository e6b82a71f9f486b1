"""The cost of clutter, measured: per run-step CPU of the associating trackers on the fast
engine at a mean of 5 false alarms inside the tracker's own gate, against the same tracker on
the same runs without clutter, side by side in one process (issue 23's target: at most 3x),
and how the cost grows with the false alarms in a scan.

    python benchmarks/clutter_cost.py [--runs N]

1. The tracker's gate holds what the density puts in it: the validated false alarms per scan
   are counted on the reference engine (its gate, instrumented) over the first 290 s of
   scenario 2 in clutter (straight flight), and the density is moved until the mean is 5
   within 0.5 (at most four steps of ``density * 5 / count``: the gate grows with the clutter).
2. CPU per run-step of the fast engine (all threads; numba's compilation excluded by a warm-up;
   best of 3) over ``--runs`` runs of those 290 s: no clutter, then at 0.2, 0.4, 1 and 2 times
   the density for 5 in the gate.
3. Peak RSS of the process at the end.
"""

from __future__ import annotations

import argparse
import resource
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.evaluation.track_loss import loss_steps, measurement_distances  # noqa: E402
from radar_ekf.experiments.filter_choice import resolved_filters  # noqa: E402
from radar_ekf.experiments.filter_runs import run_filter  # noqa: E402
from radar_ekf.experiments.simulation import simulate_batch  # noqa: E402
from radar_ekf.filters.reference import association, imm  # noqa: E402
from radar_ekf.scenario.loading import load_scenario  # noqa: E402
from radar_ekf.scenario.schema import radar_sigmas  # noqa: E402

TRACKERS = ("pda-chi2", "pda-wide", "imm-pda")
STRAIGHT = ["duration_s=290", "target.maneuvers=[]"]
PROBE_PER_GATE = 0.2
SCALES = (1, 2, 5, 10)  # densities of 1/5 to 2 times the one for 5 in the gate: the cost's growth


def validated_false_alarms(name: str, per_gate: float, runs: int = 6) -> float:
    """Mean false alarms inside tracker ``name``'s gate per scan, from its reference engine, over
    the runs it holds (track_loss.py) through the 290 s: a lost track's gate grows without end."""
    counts: list[int] = []
    original = association.gated

    def counting(x_column, P, scan, R, gate):  # type: ignore[no-untyped-def]
        inside, innovations = original(x_column, P, scan, R, gate)
        target_inside = 1 if (inside.size and scan.shape[0] and inside[0] == 0 and np.isfinite(scan[0]).all()) else 0
        counts.append(int(inside.size) - target_inside)  # the target's detection is first in the scan when detected
        return inside, innovations

    overrides = [*STRAIGHT, f"radar.clutter.per_gate={per_gate}"]
    scenario = load_scenario(ROOT / "scenarios" / "s2-clutter.yaml", overrides)
    resolved = next(r for r in resolved_filters(scenario) if r.name == name)
    sigmas = np.array(radar_sigmas(scenario.radar))
    held: list[int] = []
    association.gated = counting
    imm.gated = counting  # the IMM gates on its combined prior through the same function
    try:
        for n in range(runs):
            batch = simulate_batch(scenario, [n])
            counts.clear()
            _, track, _ = run_filter(scenario, batch, resolved, "filterpy")
            distance = measurement_distances(track.x, batch.filter_truth, sigmas)
            if loss_steps(distance, track.failed_at, scenario.track_loss.sigmas, scenario.track_loss.scans)[0] < 0:
                held += counts
    finally:
        association.gated = original
        imm.gated = original
    return float(np.mean(held)) if held else float("nan")


def cpu_per_step(name: str, overrides: list[str], runs: int) -> float:
    """Microseconds of CPU per run-step of tracker ``name`` on the fast engine (compilation excluded)."""
    scenario = load_scenario(ROOT / "scenarios" / "s2-clutter.yaml", [*STRAIGHT, *overrides])
    resolved = next(r for r in resolved_filters(scenario) if r.name == name)
    batch = simulate_batch(scenario, range(runs))
    best = np.inf
    for _ in range(3):
        _, track, cpu = run_filter(scenario, batch, resolved, "fast")
        steps = int(np.isfinite(track.x[..., 0]).sum())
        best = min(best, 1e6 * cpu / steps)
    return float(best)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args()
    print(f"{'tracker':10s} {'per_gate for 5':>15s} {'in its gate':>12s} {'no clutter us':>14s} "
          + " ".join(f"{f'x{m / 5:g}':>11s}" for m in SCALES) + f" {'ratio at 5':>11s}")  # fmt: skip
    for name in TRACKERS:
        # the gate grows with the clutter (the PDA spread term), so the density for 5 is found by
        # a fixed-point iteration on the counted mean rather than by scaling a single probe
        per_gate_5, check = PROBE_PER_GATE, validated_false_alarms(name, PROBE_PER_GATE)
        for _ in range(4):
            if abs(check - 5.0) <= 0.5 or np.isnan(check):  # NaN: no run held there (the gate is no longer the track's)
                break
            per_gate_5 *= 5.0 / check if check > 0.0 else 2.0
            check = validated_false_alarms(name, per_gate_5)
        base = cpu_per_step(name, ["radar.clutter=null"], args.runs)
        costs = {m: cpu_per_step(name, [f"radar.clutter.per_gate={per_gate_5 * m / 5.0}"], args.runs) for m in SCALES}
        print(f"{name:10s} {per_gate_5:15.3g} {check:12.2f} {base:14.3f} "
              + " ".join(f"{costs[m]:11.3f}" for m in SCALES) + f" {costs[5] / base:11.2f}")  # fmt: skip
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {peak:.0f} MiB")


if __name__ == "__main__":
    main()
