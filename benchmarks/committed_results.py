"""Every committed CSV and JSON of results/ made again with today's code, compared byte for byte.

    python benchmarks/committed_results.py [--keep DIR] [--only NAME ...]     # about 10 minutes on 2 cores

A move of code (issue 31: rooms and narrow doors) must change no result, not even in its last
bit on the machine that moves it: this script reruns the command that made each committed
results folder (the command its JSON records; ``radar-ekf tune studies/<study>.yaml`` with one
job for the tuning studies), in a scratch folder laid out as the repository (``scenarios/``,
``studies/`` and ``data/`` linked, so the recorded command lines and the relative paths are the
committed ones), and compares every CSV and JSON with the committed file.

What cannot be the same bytes, and is left out of the comparison (said in the table):

* the timings a results folder records: compare.json's ``cpu_seconds``, ``compute_seconds`` and
  ``elapsed_seconds``, run.json's ``elapsed_s`` (and ``platform``, the kernel's name),
  compare.csv's ``cpu_per_step`` rows, trials.csv's ``seconds`` column;
* ``results/chaotic.csv`` and ``results/<study>/chaotic_trials.csv``: measured by
  ``numerical_contract.py`` and ``study_contract.py`` under other CPUs' code paths, not made by
  a command.

On another machine than the one that committed them, a few values may differ in their last
bits (docs/numerical-contract.md): tests/integration/test_committed_results.py checks the
contract there; this script checks identity on one machine, before and after a change.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
LINKED = ("scenarios", "studies", "data")
TIMING_KEYS = {"cpu_seconds", "compute_seconds", "elapsed_seconds", "elapsed_s", "platform"}
TIMING_COLUMNS = {"seconds"}  # trials.csv
TIMING_FIGURES = {"cpu_per_step"}  # compare.csv's rows of filtering time
MEASURED = {"chaotic.csv", "chaotic_trials.csv"}
STUDIES = ("s2-imm-cv-ct", "s2-random-turn-imm-cv-ct", "s2-paper-table2")


def recorded_commands() -> list[list[str]]:
    """The distinct command lines recorded in the committed results' JSON, then the studies'."""
    commands: list[list[str]] = []
    for path in sorted(RESULTS.glob("*/*.json")):
        command = json.loads(path.read_text(encoding="utf-8")).get("command")
        if command and command not in commands:
            commands.append(command)
    commands += [["radar-ekf", "tune", f"studies/{name}.yaml", "--jobs", "1"] for name in STUDIES]
    return commands


def without_timings(value: object) -> object:
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def comparable(path: Path) -> bytes:
    """The file's bytes, its timings taken out (JSON re-dumped in its own key order)."""
    data = path.read_bytes()
    if path.suffix == ".json":
        parsed = json.loads(data)
        if isinstance(parsed, dict) and TIMING_KEYS & parsed.keys():
            return json.dumps(without_timings(parsed), indent=2).encode()
        return data
    if path.name == "compare.csv":
        lines = data.decode("utf-8").splitlines()
        return "\n".join(line for line in lines if line.split(",")[3:4] != ["cpu_per_step"]).encode()
    if path.name == "trials.csv":
        rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
        keep = [i for i, name in enumerate(rows[0]) if name not in TIMING_COLUMNS]
        return "\n".join(",".join(row[i] for i in keep) for row in rows).encode()
    return data


def run(command: list[str], workdir: Path) -> float:
    """Runs one recorded command line in ``workdir``; returns its whole-process seconds."""
    import time

    executable = Path(sys.executable).parent / command[0]
    started = time.perf_counter()
    done = subprocess.run([str(executable), *command[1:]], cwd=workdir, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
    return time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--keep", type=Path, help="regenerate into DIR and keep it (default: a temporary folder)")
    parser.add_argument("--no-run", action="store_true", help="compare what --keep DIR holds, without running")
    parser.add_argument("--only", nargs="*", default=[], help="only the commands whose line contains one of these")
    args = parser.parse_args()
    workdir = args.keep or Path(tempfile.mkdtemp(prefix="committed-results-"))
    workdir.mkdir(parents=True, exist_ok=True)
    for name in LINKED:
        if not (workdir / name).exists():
            os.symlink(ROOT / name, workdir / name)
    commands = [c for c in recorded_commands() if not args.only or any(o in " ".join(c) for o in args.only)]
    for command in [] if args.no_run else commands:
        seconds = run(command, workdir)
        print(f"{seconds:8.1f} s  {' '.join(command)}", flush=True)
    same = differ = 0
    print(f"\n{'file':60s} verdict")
    fresh_results = workdir / "results"
    written = {p.relative_to(fresh_results) for p in fresh_results.rglob("*") if p.suffix in {".csv", ".json"}}
    kept = {p.relative_to(RESULTS) for p in RESULTS.rglob("*") if p.suffix in {".csv", ".json"}}
    for relative in sorted(written | kept if not args.only else kept):
        committed, fresh = RESULTS / relative, fresh_results / relative
        if not committed.exists():
            verdict, differ = "NEW (not committed)", differ + 1
        elif committed.name in MEASURED:
            verdict = "not made by a command (a benchmark measures it)"
        elif not fresh.exists():
            verdict = "NOT REGENERATED" if not args.only else "not regenerated (--only)"
            differ += not args.only
        elif comparable(fresh) == comparable(committed):
            same += 1
            verdict = "identical" if fresh.read_bytes() == committed.read_bytes() else "identical (timings left out)"
        else:
            differ += 1
            verdict = "DIFFERS"
        print(f"{relative.as_posix():60s} {verdict}")
    print(f"\n{same} identical, {differ} differ or missing; regenerated in {workdir}")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
