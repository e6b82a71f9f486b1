"""The numerical contract, measured: how far each committed result moves when the code paths
that differ between x86-64 CPUs are changed, one machine emulating the others.

    python benchmarks/numerical_contract.py [--out DIR] [--write-chaotic]

Every committed result (``run`` of s1 and s2, ``compare`` of s2-compare, s2-random-turn,
flight-belevingsvlucht, flights-compare and s2-clutter) is
made afresh under each setting below, in a process of its own, and compared with the default:

* ``numpy baseline``: ``NPY_DISABLE_CPU_FEATURES`` turns NumPy's SIMD dispatch down to its
  baseline (X86_V2), the code an older CPU runs;
* ``OpenBLAS Sandybridge`` / ``OpenBLAS Prescott``: ``OPENBLAS_CORETYPE`` picks BLAS kernels
  without FMA (AVX) and without AVX (SSE3), other orders of summation;
* ``numba generic``: ``NUMBA_CPU_NAME=generic`` compiles the kernels for a plain x86-64;
* ``libm without FMA``: ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA`` makes glibc pick its
  SSE2 ``sin``/``cos``/``exp``/``log``, the ones a CPU without FMA (before 2013) runs;
* ``all of them``: the above at once, a pre-2013 x86-64;
* ``1 ulp sigma_range`` / ``_bearing`` / ``_elevation``: not a code path but a probe: the
  scenario's radar sigma one unit in the last place larger (``--set``), which moves every
  measurement in its last bits as another CPU's arithmetic would. A quantity that moves by
  more than floating-point order under it is *chaotic*: a last-bit difference anywhere
  decides it (an IMM that switches model a step earlier in one run).

AVX-512 code paths cannot be emulated on a machine without AVX-512; docs/numerical-contract.md
says why the default path is also what an AVX-512 machine computes.

The table printed gives, per results folder and file, the largest difference relative to
each column's largest magnitude (``run`` tables) or to each value (``compare`` tables).
``--write-chaotic`` writes ``results/chaotic.csv``: the compare.csv values that a probe or a
code path moves by more than ``FLOAT_ORDER``, and the run_errors.csv and by_draw.csv rows (per
filter and phase) that move by more than one rounding to their 7 written digits (two written
files can differ by two roundings without a real move, but the committed-results tests allow
a fresh table one rounding from the written one: a row moving by less than two roundings here
may still move past that, so it is listed), with the largest relative move seen, which the committed-results tests read
(tests/integration/test_committed_results.py).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.contract import (  # noqa: E402
    FLOAT_ORDER,
    PER_RUN_KEYS,
    WRITTEN_DIGITS,
    compare_differences,
    per_run_differences,
    run_table_differences,
)

RUNS = ("s1", "s2")
COMPARES = ("s2-compare", "s2-random-turn", "flight-belevingsvlucht", "flights-compare", "s2-clutter")
RUN_TABLES = ("track.csv", "track_fixed_q.csv", "convergence.csv", "bounds.csv")
ONE_ULP = {"sigma_range": "radar.sigma_range_m", "sigma_bearing": "radar.sigma_bearing_deg",
           "sigma_elevation": "radar.sigma_elevation_deg"}  # fmt: skip
LIBM_SSE2 = {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA"}
SETTINGS: dict[str, dict[str, str]] = {
    "numpy baseline": {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"},
    "OpenBLAS Sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "OpenBLAS Prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "numba generic": {"NUMBA_CPU_NAME": "generic"},
    "libm without FMA": LIBM_SSE2,
    "all of them": {
        "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
        "OPENBLAS_CORETYPE": "Prescott",
        "NUMBA_CPU_NAME": "generic",
        **LIBM_SSE2,
    },
}


def regenerate(out: Path, env: dict[str, str], probe: str | None = None, reuse: bool = False) -> None:
    """The committed results afresh in ``out``, each command a process of its own; ``probe``:
    the ONE_ULP sigma made one ulp larger in each scenario."""
    if reuse and all((out / name).is_dir() for name in (*RUNS, *COMPARES)):
        return
    full_env = dict(os.environ, **env)
    for command_name, names in (("run", RUNS), ("compare", COMPARES)):
        for name in names:
            scenario = ROOT / "scenarios" / f"{name}.yaml"
            command = [command_name, str(scenario), "--out", str(out / name), "-q", "--force"]
            command += probe_overrides(scenario, probe) if probe else []
            subprocess.run([sys.executable, "-m", "radar_ekf", *command], env=full_env, check=True, cwd=ROOT)


def probe_overrides(scenario: Path, name: str) -> list[str]:
    """``--set`` of the scenario's own sigma one unit in the last place larger."""
    from radar_ekf.scenario.loading import load_scenario

    path = ONE_ULP[name]
    value = float(getattr(load_scenario(scenario).radar, path.split(".")[-1]))
    return ["--set", f"{path}={float(np.nextafter(value, np.inf))!r}"]


def markdown(table: pd.DataFrame) -> str:
    """The pivot as a Markdown table, each figure to two significant digits (0 when equal)."""
    header = ["results", "file", *table.columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for (results, file), row in table.iterrows():
        cells = ["0" if v == 0 else f"{v:.1e}" for v in row]
        lines.append("| " + " | ".join([results, file, *cells]) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, help="keep the regenerated folders here (default: a temporary one)")
    parser.add_argument("--write-chaotic", action="store_true", help="write results/chaotic.csv")
    parser.add_argument("--reuse", action="store_true", help="keep the folders already made in --out (compare only)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        base = args.out or Path(scratch)
        cases: dict[str, tuple[dict[str, str], str | None]] = {name: (env, None) for name, env in SETTINGS.items()}
        cases.update({f"1 ulp {name}": ({}, name) for name in ONE_ULP})
        regenerate(base / "default", {}, None, args.reuse)
        rows, moved = [], []
        for label, (env, probe) in cases.items():
            folder = base / label.replace(" ", "_")
            regenerate(folder, env, probe, args.reuse)
            for name in RUNS:
                for table in RUN_TABLES:
                    worst = run_table_differences(folder / name / table, base / "default" / name / table)
                    rows.append({"setting": label, "results": name, "file": table, "largest": worst})
            for name in COMPARES:
                diff = compare_differences(folder / name / "compare.csv", base / "default" / name / "compare.csv")
                rows.append({"setting": label, "results": name, "file": "compare.csv",
                             "largest": float(diff["relative"].max())})  # fmt: skip
                moving = diff[diff["relative"] > FLOAT_ORDER].assign(results=name, file="compare.csv")
                moved.append(moving)
                for file in PER_RUN_KEYS:
                    if not (base / "default" / name / file).is_file():
                        continue
                    rows_diff = per_run_differences(folder / name / file, base / "default" / name / file, file)
                    rows.append({"setting": label, "results": name, "file": file,
                                 "largest": float(rows_diff["relative"].max())})  # fmt: skip
                    # Beyond one rounding of the 7 written digits: what the tests allow a row that is
                    # not listed (a real move of up to two roundings can hide in two written files).
                    beyond = rows_diff["relative"] > WRITTEN_DIGITS + FLOAT_ORDER
                    moved.append(rows_diff[beyond].assign(results=name, file=file))
        table = pd.DataFrame(rows).pivot_table(index=["results", "file"], columns="setting", values="largest",
                                               sort=False)  # fmt: skip
        print(markdown(table))
        chaotic = pd.concat(moved, ignore_index=True)
        if chaotic.empty:
            print("\nno compare.csv value moves by more than floating-point order")
            return
        keys = ["results", "file", "filter", "quantity", "phase", "parameter", "statistic"]
        chaotic = chaotic.reindex(columns=[*keys, "relative"])
        worst = chaotic.groupby(keys, dropna=False, sort=True)["relative"].max().reset_index()
        print(f"\n{len(worst)} compare.csv values move by more than {FLOAT_ORDER:g} (chaotic):")
        print(worst.to_string(index=False))
        if args.write_chaotic:
            path = ROOT / "results" / "chaotic.csv"
            worst.rename(columns={"relative": "largest_relative_move"}).to_csv(path, index=False, float_format="%.3g")
            print(f"written {path}")


if __name__ == "__main__":
    main()
