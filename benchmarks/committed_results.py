"""Every committed CSV, JSON, Markdown and YAML file of results/ made again with today's code,
compared byte for byte.

    python benchmarks/committed_results.py [--keep DIR [--no-run]] [--only TEXT ...]
    # about 8 minutes on 2 cores

A move of code (issue 31: rooms and narrow doors) must change no result, not even in its last
bit on the machine that moves it. This script reruns the command that made each committed
results folder (the command its JSON records; ``radar-ekf tune studies/<study>.yaml --jobs 1``
for the tuning studies, which were made with one job: tests/integration/test_committed_studies.py)
in a scratch folder laid out as the repository (``scenarios/``, ``studies/`` and ``data/``
linked, so the recorded command lines and the relative paths are the committed ones), and
compares every file with the committed one.

What cannot be the same bytes is left out of the comparison, and the table says so:

* the timings a results folder records: compare.json's ``cpu_seconds``, ``compute_seconds`` and
  ``elapsed_seconds``, run.json's ``elapsed_s`` (and ``platform``, the kernel's name),
  compare.csv's ``cpu_per_step`` rows, trials.csv's ``seconds`` column;
* in the Markdown, every number (the reports quote the timings in their prose and tables): the
  words, the paths and the layout are compared, the numbers are those of the CSV files;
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
import re
import shutil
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
COMPARED = {".csv", ".json", ".md", ".yaml"}
NUMBER = re.compile(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?")
STUDIES = ("s2-imm-cv-ct", "s2-random-turn-imm-cv-ct", "s2-paper-table2", "s2-random-turn-imm-cv-lr",
           "s2-random-turn-imm-cv-ct-cv", "flights-imm-cv-lr", "flights-imm-cv-ct-cv")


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
    """The file's bytes with its timings taken out (the module docstring)."""
    data = path.read_bytes()
    if path.suffix == ".json":
        return json.dumps(without_timings(json.loads(data)), indent=2).encode()
    if path.suffix == ".md":
        return NUMBER.sub("#", data.decode("utf-8")).encode()
    if path.name == "compare.csv":
        rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
        figure = rows[0].index("quantity")
        return "\n".join(",".join(row) for row in rows if row[figure] not in TIMING_FIGURES).encode()
    if path.name == "trials.csv":
        rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
        keep = [i for i, name in enumerate(rows[0]) if name not in TIMING_COLUMNS]
        return "\n".join(",".join(row[i] for i in keep) for row in rows).encode()
    return data


def files_in(folder: Path) -> set[Path]:
    return {p.relative_to(folder) for p in folder.rglob("*") if p.suffix in COMPARED and p.is_file()}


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
    parser.add_argument("--no-run", action="store_true", help="with --keep: compare what DIR holds, without running")
    parser.add_argument("--only", nargs="*", default=[], help="only the commands whose line contains one of these")
    args = parser.parse_args()
    if args.no_run and args.keep is None:
        parser.error("--no-run compares what --keep DIR holds: give --keep")
    workdir = args.keep or Path(tempfile.mkdtemp(prefix="committed-results-"))
    workdir.mkdir(parents=True, exist_ok=True)
    fresh_results = workdir / "results"
    for name in LINKED:
        if not (workdir / name).exists():
            os.symlink(ROOT / name, workdir / name)
    if not args.no_run:
        shutil.rmtree(fresh_results, ignore_errors=True)  # what an earlier run left is never counted
        for command in recorded_commands():
            if not args.only or any(o in " ".join(command) for o in args.only):
                print(f"{run(command, workdir):8.1f} s  {' '.join(command)}", flush=True)
    written = files_in(fresh_results) if fresh_results.is_dir() else set()
    committed_files = files_in(RESULTS)
    same = differ = 0
    print(f"\n{'file':60s} verdict")
    for relative in sorted(written | committed_files if not args.only else written):
        committed, fresh = RESULTS / relative, fresh_results / relative
        if not committed.exists():
            verdict, differ = "NEW (not committed)", differ + 1
        elif committed.name in MEASURED:
            verdict = "not made by a command (a benchmark measures it)"
        elif not fresh.exists():
            verdict, differ = "NOT REGENERATED", differ + 1
        elif comparable(fresh) == comparable(committed):
            same += 1
            exact = fresh.read_bytes() == committed.read_bytes()
            verdict = (
                "identical" if exact else "identical words" if relative.suffix == ".md" else "identical but timings"
            )
        else:
            verdict, differ = "DIFFERS", differ + 1
        print(f"{relative.as_posix():60s} {verdict}")
    print(f"\n{same} identical, {differ} differ or missing; regenerated in {workdir}")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
