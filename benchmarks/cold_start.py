"""The fast engine's cold start: each kernel's compile time on an empty numba cache, and the
first ``radar-ekf compare scenarios/s2-compare.yaml`` on an empty cache against a warm one, as
whole processes.

    python benchmarks/cold_start.py [--root CHECKOUT] [--repeat N]

``--root`` measures another checkout of radar-ekf (an older commit, side by side with this
one: run the script once per checkout, interleaved). Every figure is one fresh process with
its own empty ``NUMBA_CACHE_DIR``; the compile time of a kernel is its first call in a process
that has already imported numba, filtering 2 runs; the warm compare is the median of the runs
after the cold one, with the cache the cold one left.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FILTERS = ("ekf-chi2", "imm", "ukf", "ekf-ct", "imm-cv-ct")
FIRST_CALL = """
import sys, time
from pathlib import Path
sys.path.insert(0, {root!r})
from radar_ekf.experiments.filter_choice import resolved_filters
from radar_ekf.experiments.filter_runs import run_filter
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.experiments.simulation import simulate_batch
scenario = load_scenario(Path({scenario!r}))
batch = simulate_batch(scenario, [0, 1])
chosen = [r for r in resolved_filters(scenario) if r.name == {name!r}][0]
import numba  # imported before the clock starts: the compilation alone is timed
started = time.perf_counter()
run_filter(scenario, batch, chosen, "fast", warm_up=False)
print(time.perf_counter() - started)
"""


def compile_seconds(root: Path, name: str) -> float:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        code = FIRST_CALL.format(root=str(root), scenario=str(root / "scenarios" / "s2-compare.yaml"), name=name)
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        return float(done.stdout.split()[-1])


def compare_seconds(root: Path, cache: str, out: Path) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(root))
    command = [sys.executable, "-m", "radar_ekf", "compare", str(root / "scenarios" / "s2-compare.yaml"),
               "--out", str(out), "--force", "-q"]  # fmt: skip
    started = time.perf_counter()
    subprocess.run(command, env=env, check=True, cwd=root, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--repeat", type=int, default=1, help="cold compares (each with warm ones after it)")
    args = parser.parse_args()
    root = args.root.resolve()
    print(f"checkout: {root}")
    for name in FILTERS:
        print(f"  compile {name:<10} {compile_seconds(root, name):5.1f} s", flush=True)
    with tempfile.TemporaryDirectory() as scratch:
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as cache:
                cold = compare_seconds(root, cache, Path(scratch) / "out")
                warm = statistics.median(compare_seconds(root, cache, Path(scratch) / "out") for _ in range(3))
            print(f"  compare s2-compare: {cold:.1f} s with the cache empty, {warm:.1f} s warm "
                  f"(median of 3): {cold / warm:.1f} times", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
