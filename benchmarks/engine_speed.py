"""Microseconds per run-step of the filterpy (reference) and the fast (numba) engine.

    python benchmarks/engine_speed.py [--runs 1 100 1000] [--scenario scenarios/s2.yaml]

Times only the filtering of scenario 2 (800 steps, adaptive Q) for each number of runs, best
of a few repetitions, and prints the ratio. The fast engine's first-call compile time and the
cost of loading it from numba's cache are measured in fresh subprocesses with an empty and a
warm NUMBA_CACHE_DIR, and printed separately.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.experiments.monte_carlo import setups_and_track  # noqa: E402
from radar_ekf.scenario.loading import load_scenario  # noqa: E402
from radar_ekf.simulate import simulate_batch  # noqa: E402

FIRST_CALL = """
import time, numpy as np
started = time.perf_counter()
from radar_ekf.filters.fast.ekf import run_fast_ekf
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.simulate import simulate_batch
from radar_ekf.experiments.single import filter_setup
sc = load_scenario(__import__("pathlib").Path({scenario!r}))
b = simulate_batch(sc, [0])
ready = time.perf_counter()
run_fast_ekf(b.t, b.z, b.observer_position, b.true_state, [filter_setup(sc, b.run(0), True)])
print(time.perf_counter() - ready)
"""


def best_seconds(fn, repeat: int) -> float:  # type: ignore[no-untyped-def]
    best = float("inf")
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


def first_call_seconds(scenario: Path, cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, PYTHONPATH=str(ROOT))
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL.format(scenario=str(scenario))],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, nargs="+", default=[1, 100, 1000])
    parser.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "s2.yaml")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)

    with tempfile.TemporaryDirectory() as cache:
        compile_s = first_call_seconds(args.scenario, cache)
        cached_s = first_call_seconds(args.scenario, cache)
    print(
        f"fast engine, first call in a new process: {compile_s:.2f} s with an empty numba cache "
        f"(compilation), {cached_s:.2f} s with the cache warm"
    )
    print(f"cores: {os.cpu_count()}; scenario {scenario.name}, adaptive Q")
    print()
    print(f"{'runs':>6} {'steps':>6} {'filterpy us/run-step':>21} {'fast us/run-step':>17} {'ratio':>8}")
    setups_and_track(scenario, simulate_batch(scenario, [0]), "adaptive_q", "fast")  # load the compiled kernel
    for runs in args.runs:
        batch = simulate_batch(scenario, range(runs))
        run_steps = runs * (batch.t.size - 1)
        fast = best_seconds(
            lambda b=batch: setups_and_track(scenario, b, "adaptive_q", "fast"), repeat=5 if runs < 1000 else 3
        )
        reference = best_seconds(
            lambda b=batch: setups_and_track(scenario, b, "adaptive_q", "filterpy"), repeat=3 if runs < 100 else 1
        )
        print(
            f"{runs:>6} {batch.t.size - 1:>6} {1e6 * reference / run_steps:>21.2f} "
            f"{1e6 * fast / run_steps:>17.3f} {reference / fast:>7.0f}x"
        )


if __name__ == "__main__":
    main()
