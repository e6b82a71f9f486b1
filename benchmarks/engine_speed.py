"""Speed and memory of radar-ekf's engines, side by side, in one run: what docs/performance.md's
performance table shows.

    python benchmarks/engine_speed.py [--quick]

1. Kernel level: microseconds per run-step (one run, one sample) of one filter over a batch of
   runs of scenario 2 (800 steps, adaptive Q), best of a few repetitions: the filterpy
   reference against the fast (numba) engine, for the EKF, the IMM, the UKF, the
   coordinated-turn EKF and the IMM of a CV and a CT model, and in clutter for nearest
   neighbour, the PDAF and the IMM-PDAF (s2-clutter.yaml, 200 fast runs).
2. CLI level: the marginal cost per run-step of ``radar-ekf run scenarios/s2.yaml --runs N``
   (both filters, simulation, reduction and files included), from two whole-process timings
   at different N, on each engine, and their ratio.
3. Memory: peak RSS and wall time of ``run s2 --runs N`` at 1 000, 10 000 and 100 000 runs
   (``--quick``: up to 10 000), each in a fresh process.
4. Cold start: each kernel's first call with an empty numba cache (compilation), and
   ``run s2 --runs 200`` and ``compare s2-compare`` as whole processes with the cache empty and warm
   (benchmarks/cold_start.py measures these alone, for a checkout of your choice).
5. ``radar-ekf compare scenarios/s2-compare.yaml`` (100 runs, trade-off grid) with the cache warm.

Whole-process figures are measured by a parent of their own (peak RSS from
``getrusage(RUSAGE_CHILDREN)``), so each number is one process's own.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cold_start import compare_seconds, compile_seconds  # noqa: E402

from radar_ekf.experiments.filter_choice import ResolvedFilter, resolved_filters  # noqa: E402
from radar_ekf.experiments.filter_runs import run_filter  # noqa: E402
from radar_ekf.experiments.simulation import simulate_batch  # noqa: E402
from radar_ekf.scenario.loading import load_scenario  # noqa: E402

S2 = ROOT / "scenarios" / "s2.yaml"
S2_COMPARE = ROOT / "scenarios" / "s2-compare.yaml"
S2_CLUTTER = ROOT / "scenarios" / "s2-clutter.yaml"
PROBE = (
    "import resource, subprocess, sys, time; started = time.perf_counter(); "
    "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL); "
    "print(time.perf_counter() - started, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
)


def whole_process(args: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """Wall seconds and peak RSS (MiB) of ``python -m radar_ekf ARGS`` in a parent of its own."""
    done = subprocess.run([sys.executable, "-c", PROBE, sys.executable, "-m", "radar_ekf", *args], env=env,
                          capture_output=True, text=True, check=True, cwd=ROOT)  # fmt: skip
    seconds, rss = done.stdout.split()[-2:]
    return float(seconds), int(rss) / 1024


def best_seconds(fn: Callable[[], object], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


def kernel_rows() -> list[tuple[str, float, float | None]]:
    """(filter, filterpy us/run-step, fast us/run-step) for the EKF, the IMM and the UKF, the
    coordinated-turn EKF and CV-CT IMM, and in clutter (s2-clutter.yaml, 0.1 false alarms per
    noise gate, 28.8 a scan) nearest neighbour, the PDAF and the IMM-PDAF."""
    rows = []
    for path, fast_runs, entries in (
        (S2_COMPARE, 2000, (("EKF, chi-square window", "ekf-chi2", 40), ("IMM, 2 models", "imm", 10),
                            ("UKF, chi-square window", "ukf", 10), ("EKF-CT, chi-square", "ekf-ct", 20),
                            ("IMM, CV and CT", "imm-cv-ct", 10))),
        (S2_CLUTTER, 200, (("NN, in clutter", "nn-wide", 10), ("PDAF, in clutter", "pda-wide", 10),
                           ("IMM-PDAF, in clutter", "imm-pda", 5))),
    ):  # fmt: skip
        scenario = load_scenario(path)
        chosen: dict[str, ResolvedFilter] = {r.name: r for r in resolved_filters(scenario)}
        batch = simulate_batch(scenario, range(fast_runs))
        for label, name, reference_runs in entries:
            resolved = chosen[name]
            small = simulate_batch(scenario, range(reference_runs))
            steps = batch.t.size - 1
            run_filter(scenario, small, resolved, "fast")  # compile or load the kernel
            fast = best_seconds(lambda s=scenario, b=batch, r=resolved: run_filter(s, b, r, "fast", warm_up=False), 5)
            reference = best_seconds(lambda s=scenario, b=small, r=resolved: run_filter(s, b, r, "filterpy"), 1)
            rows.append((label, 1e6 * reference / (reference_runs * steps), 1e6 * fast / (fast_runs * steps)))
    return rows


def cli_marginal(engine: str, few: int, many: int, out: Path) -> float:
    """us per run-step of both filters of ``run s2 --runs N`` between ``few`` and ``many`` runs."""
    base = ["run", str(S2), "--engine", engine, "-q", "--force", "--out", str(out)]
    t_few = min(whole_process([*base, "--runs", str(few)])[0] for _ in range(2))
    t_many = min(whole_process([*base, "--runs", str(many)])[0] for _ in range(2))
    return 1e6 * (t_many - t_few) / ((many - few) * 800)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="memory up to 10 000 runs, not 100 000")
    args = parser.parse_args()
    cpu = platform.processor() or platform.machine()
    usable = len(os.sched_getaffinity(0))
    print(f"machine: {os.cpu_count()} CPUs ({usable} usable), {cpu}, Python {platform.python_version()}")
    print()
    print(
        "1. Kernel level, one filter, us per run-step (fast: 2000 runs, 200 in clutter, best of 5; filterpy: 5-40 runs)"
    )
    print(f"   {'filter':<24} {'filterpy':>10} {'fast':>8} {'ratio':>7}")
    for label, reference, fast in kernel_rows():
        print(f"   {label:<24} {reference:>10.1f} {fast:>8.3f} {reference / fast:>6.0f}x")
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "out"
        print()
        print("2. CLI level, run s2 --runs N (both filters, simulation, reduction, files), marginal us per run-step")
        fast = cli_marginal("fast", 1000, 5000, out)
        reference = cli_marginal("filterpy", 20, 60, out)
        print(f"   fast engine (1000 -> 5000 runs): {fast:.3f}; filterpy (20 -> 60 runs): {reference:.1f}; "
              f"ratio {reference / fast:.0f}x")  # fmt: skip
        print()
        print("3. Memory, run s2 --runs N on the fast engine (whole process)")
        previous: tuple[int, float] | None = None
        for runs in (1000, 10_000) if args.quick else (1000, 10_000, 100_000):
            seconds, rss = whole_process(["run", str(S2), "--runs", str(runs), "-q", "--force", "--out", str(out)])
            marginal = ""
            if previous is not None:
                marginal = f", {1e6 * (seconds - previous[1]) / ((runs - previous[0]) * 800):.3f} us per run-step since"
            print(f"   {runs:>7} runs: {seconds:6.1f} s, peak RSS {rss:5.0f} MiB{marginal}")
            previous = (runs, seconds)
        print()
        print("4. Cold start (numba cache empty)")
        for name in ("ekf-chi2", "imm", "ukf", "ekf-ct", "imm-cv-ct"):
            print(f"   compile {name:<10} {compile_seconds(ROOT, name):5.1f} s")
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            command = ["run", str(S2), "--runs", "200", "-q", "--force", "--out", str(out)]
            cold = whole_process(command, env)[0]
            warm = whole_process(command, env)[0]
        print(f"   run s2 --runs 200: {cold:.1f} s with the cache empty, {warm:.1f} s warm (whole process)")
        with tempfile.TemporaryDirectory() as cache:
            cold = compare_seconds(ROOT, cache, out)
            warm = compare_seconds(ROOT, cache, out)
        print(f"   compare s2-compare: {cold:.1f} s with the cache empty, {warm:.1f} s warm (whole process)")
        single = min(whole_process(["run", str(S2), "-q", "--force", "--out", str(out)])[0] for _ in range(3))
        print(f"   run s2 (one run, filterpy, six figures): {single:.2f} s")
        print()
        compare = min(whole_process(["compare", str(S2_COMPARE), "-q", "--force", "--out", str(out)])[0]
                      for _ in range(2))  # fmt: skip
        print(f"5. compare s2-compare (9 filters x 100 runs, trade-off grid), cache warm: {compare:.1f} s")


if __name__ == "__main__":
    main()
