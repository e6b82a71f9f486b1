"""The numerical contract's comparisons (docs/numerical-contract.md), shared by the
committed-results tests and benchmarks/numerical_contract.py, which measures them.

Two results agree under the contract when every value agrees to ``FLOAT_ORDER`` relative,
except the compare.csv values that results/chaotic.csv names: those move with the last bit of
any input (measured by the benchmark's probes) and must agree to ``CHAOTIC_MARGIN`` times the
largest move the probes saw.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

# Floating-point order: the emulated code paths (other BLAS kernels, libm without FMA) and the
# last-bit probes move a value that is not chaotic by at most 1.9e-12 of itself, and a run
# table's column by 2.9e-13 of its range (docs/numerical-contract.md): 1e-9 leaves a factor of
# 500. A model parameter changed in its 4th significant digit moves values by 1e-6 to 1e-4.
FLOAT_ORDER = 1e-9
# A chaotic value is one draw of what a last-bit difference does to it: the probes give a few
# draws, so the committed value is allowed three times the largest move they saw.
CHAOTIC_MARGIN = 3.0
COMPARE_KEYS = ["filter", "kind", "q_policy", "quantity", "phase", "parameter", "statistic", "unit"]
CHAOTIC_KEYS = ["filter", "quantity", "phase", "parameter", "statistic"]
# Each run's errors and the groups by draw, row by row: their keys and their figures.
PER_RUN_KEYS = {"run_errors.csv": ["filter", "run", "phase"], "by_draw.csv": ["field", "group", "filter", "phase"]}
PER_RUN_FIGURES = ["position_rmse_m", "velocity_rmse_mps", "position_rmse_se_m", "velocity_rmse_se_mps"]
# run_errors.csv and by_draw.csv keep 7 significant digits (float_format "%.7g"): half a unit
# of the 7th between a written file and a fresh table.
WRITTEN_DIGITS = 5e-7


def read_compare(path: Path) -> pd.DataFrame:
    """compare.csv as written (empty cells as empty strings in the key columns)."""
    return pd.read_csv(path, keep_default_na=False, na_values=[""])


def run_table_differences(fresh: Path | pd.DataFrame, committed: Path | pd.DataFrame) -> float:
    """The largest difference between two tables of a ``run`` folder, relative to each numeric
    column's largest magnitude; inf if their shapes, columns, text or NaN patterns differ."""
    a = pd.read_csv(fresh) if isinstance(fresh, Path) else fresh
    b = pd.read_csv(committed) if isinstance(committed, Path) else committed
    if list(a.columns) != list(b.columns) or a.shape != b.shape:
        return float("inf")
    worst = 0.0
    for column in a.columns:
        if not pd.api.types.is_numeric_dtype(a[column]):
            if not a[column].fillna("").equals(b[column].fillna("")):
                return float("inf")
            continue
        x, y = a[column].to_numpy(dtype=float), b[column].to_numpy(dtype=float)
        if not np.array_equal(np.isnan(x), np.isnan(y)):
            return float("inf")
        finite = np.isfinite(y)
        if not finite.any():
            continue
        scale = float(np.max(np.abs(y[finite])))
        if scale > 0.0:
            worst = max(worst, float(np.nanmax(np.abs(x - y))) / scale)
    return worst


def compare_differences(fresh: Path | pd.DataFrame, committed: Path | pd.DataFrame) -> pd.DataFrame:
    """compare.csv's rows with ``relative``: each value's difference relative to its magnitude
    (0 for two NaNs or two zeros, inf for NaN against a number). CPU times are left out."""
    a = read_compare(fresh) if isinstance(fresh, Path) else fresh
    b = read_compare(committed) if isinstance(committed, Path) else committed
    a = a[a["quantity"] != "cpu_per_step"].reset_index(drop=True)
    b = b[b["quantity"] != "cpu_per_step"].reset_index(drop=True)
    if not a[COMPARE_KEYS].fillna("").astype(str).equals(b[COMPARE_KEYS].fillna("").astype(str)):
        raise AssertionError("the two compare tables do not hold the same rows")
    x, y = a["value"].to_numpy(dtype=float), b["value"].to_numpy(dtype=float)
    return b[COMPARE_KEYS].assign(relative=relative_moves(x, y), fresh=x, committed=y)


def relative_moves(fresh: np.ndarray, committed: np.ndarray) -> np.ndarray:
    """Element by element ``|x - y| / max(|x|, |y|)``: 0 where equal (two zeros, two infs) or
    both NaN, inf for NaN against a number."""
    x, y = np.asarray(fresh, dtype=float), np.asarray(committed, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        relative = np.where(x == y, 0.0, np.abs(x - y) / np.maximum(np.abs(x), np.abs(y)))
    return np.where(np.isnan(x) & np.isnan(y), 0.0, np.where(np.isnan(x) != np.isnan(y), np.inf, relative))


def per_run_differences(fresh: Path | pd.DataFrame, committed: Path | pd.DataFrame, file: str) -> pd.DataFrame:
    """run_errors.csv or by_draw.csv row by row: ``filter``, ``phase`` and ``relative``, the
    largest relative difference of the row's figures (0 for two NaNs, inf for NaN against a
    number)."""
    a = pd.read_csv(fresh) if isinstance(fresh, Path) else fresh
    b = pd.read_csv(committed) if isinstance(committed, Path) else committed
    keys = PER_RUN_KEYS[file]
    a, b = a.reset_index(drop=True), b.reset_index(drop=True)
    if not a[keys].astype(str).equals(b[keys].astype(str)):
        raise AssertionError(f"the two {file} tables do not hold the same rows")
    figures = [c for c in PER_RUN_FIGURES if c in b.columns]
    relative = relative_moves(a[figures].to_numpy(dtype=float), b[figures].to_numpy(dtype=float))
    return b[["filter", "phase"]].assign(relative=relative.max(axis=1))


def chaotic_values(results: str, path: Path, file: str = "compare.csv") -> pd.DataFrame:
    """results/chaotic.csv's rows for one results folder and file (CHAOTIC_KEYS,
    largest_relative_move)."""
    if not path.is_file():
        return pd.DataFrame(columns=[*CHAOTIC_KEYS, "largest_relative_move"])
    table = pd.read_csv(path, keep_default_na=False, na_values=[""])
    chosen = table[(table["results"] == results) & (table["file"] == file)]
    return chosen.drop(columns=["results", "file"]).reset_index(drop=True)


def allowed_per_run(diff: pd.DataFrame, chaotic: pd.DataFrame) -> np.ndarray:
    """Each run_errors.csv or by_draw.csv row's allowed relative difference: the written digits
    and FLOAT_ORDER, or for a filter and phase the probes found chaotic CHAOTIC_MARGIN times
    the largest move they saw there."""
    moves = chaotic.groupby(["filter", "phase"])["largest_relative_move"].max()
    keyed = diff.set_index(["filter", "phase"]).index
    seen = moves.reindex(keyed).fillna(0.0).to_numpy(dtype=float)
    return np.maximum(WRITTEN_DIGITS + FLOAT_ORDER, CHAOTIC_MARGIN * seen)


def allowed_differences(diff: pd.DataFrame, chaotic: pd.DataFrame) -> np.ndarray:
    """Each compare.csv row's allowed relative difference: FLOAT_ORDER, or for a chaotic value
    CHAOTIC_MARGIN times the largest move the probes saw."""
    keyed = diff[CHAOTIC_KEYS].fillna("").astype(str)
    chaos = chaotic.assign(**{k: chaotic[k].fillna("").astype(str) for k in CHAOTIC_KEYS})
    merged = keyed.merge(chaos, on=CHAOTIC_KEYS, how="left")
    return np.maximum(FLOAT_ORDER, CHAOTIC_MARGIN * merged["largest_relative_move"].fillna(0.0).to_numpy(dtype=float))
