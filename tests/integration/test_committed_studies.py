"""The committed tuning studies (results/<study>/, made by ``radar-ekf tune studies/<study>.yaml``
with one job) are what the code makes today, under the numerical contract
(docs/numerical-contract.md, "Tuning"):

- the study's first trials again (the same seed, one job): the same states and settings (to
  FLOAT_ORDER; they are bit for bit the same while no value's order changes), and values within
  one unit of their 7th digit (Optuna is told each value at 7 digits, so a last-bit difference
  between CPUs moves a told value by one unit at most, and changes a proposal only if it
  reorders two values);
- the untuned entry and the winner, filtered again on the tuning and the validation runs at
  their committed settings (trials.csv writes settings at full precision): validation.csv to
  FLOAT_ORDER.
"""

from __future__ import annotations

import typing
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.experiments.filter_choice import default_filters
from radar_ekf.experiments.tuning_study import TuneResult, candidate
from radar_ekf.reports.tune import validation_frame
from radar_ekf.scenario.study import SearchParameter
from radar_ekf.scenario.study_loading import load_study
from tests.conftest import ROOT
from tests.contract import FLOAT_ORDER, WRITTEN_DIGITS

STUDIES = ("s2-imm-cv-ct", "s2-random-turn-imm-cv-ct", "s2-paper-table2")
FIRST_TRIALS = 16  # past the 10 random start-up trials: TPE's own proposals, and pruning, begin
ONE_WRITTEN_UNIT = 2 * WRITTEN_DIGITS  # two values each rounded to 7 digits: one unit of the 7th apart at most


def _relative(fresh: np.ndarray, committed: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.maximum(np.abs(fresh), np.abs(committed))
        out = np.where(fresh == committed, 0.0, np.abs(fresh - committed) / scale)
    return np.where(np.isnan(fresh) & np.isnan(committed), 0.0, np.where(np.isnan(fresh) != np.isnan(committed),
                                                                          np.inf, out))  # fmt: skip


@pytest.mark.parametrize("name", STUDIES)
def test_a_committed_study_starts_again_with_the_same_trials(tmp_path: Path, name: str) -> None:
    out = tmp_path / name
    result = CliRunner().invoke(main, ["tune", str(ROOT / "studies" / f"{name}.yaml"), "--trials",
                                       str(FIRST_TRIALS), "--out", str(out), "-q"], catch_exceptions=False)  # fmt: skip
    assert result.exit_code == 0, result.output
    fresh = pd.read_csv(out / "trials.csv").drop(columns="seconds")
    committed = pd.read_csv(ROOT / "results" / name / "trials.csv").drop(columns="seconds").iloc[:FIRST_TRIALS]
    assert list(fresh.columns) == list(committed.columns)
    assert fresh["state"].tolist() == committed["state"].tolist()
    for column in fresh.columns:
        if column in ("number", "state"):
            continue
        if not (pd.api.types.is_numeric_dtype(fresh[column]) and pd.api.types.is_numeric_dtype(committed[column])):
            assert fresh[column].fillna("").astype(str).equals(committed[column].fillna("").astype(str)), column
            continue
        moved = _relative(fresh[column].to_numpy(float), committed[column].to_numpy(float))
        allowed = ONE_WRITTEN_UNIT if column.startswith("value") else FLOAT_ORDER  # settings: the same proposals
        assert moved.max() <= allowed, f"{name}: trials.csv {column} moved by {moved.max():.3g}"


@pytest.mark.parametrize("name", STUDIES)
def test_the_committed_winner_validates_as_committed(name: str) -> None:
    study, scenario, entry = load_study(ROOT / "studies" / f"{name}.yaml", default_filters)
    committed = pd.read_csv(ROOT / "results" / name / "validation.csv", keep_default_na=False, na_values=[""])
    trials = pd.read_csv(ROOT / "results" / name / "trials.csv")
    numbers = [int(n) for n in committed["trial"].dropna().unique()]
    params = {}
    for number in numbers:
        row = trials[trials["number"] == number].iloc[0]
        params[number] = {path: _setting(row[path], study.space[path]) for path in study.space}
    untuned = candidate(study, scenario, entry, None, {})
    chosen = [candidate(study, scenario, entry, n, params[n]) for n in numbers]
    result = TuneResult(study, scenario, untuned, chosen, len(chosen), [], 1)
    fresh = validation_frame(result)
    keys = ["candidate", "runs", "quantity", "phase"]
    assert fresh[keys].fillna("").astype(str).equals(committed[keys].fillna("").astype(str))
    moved = _relative(fresh["value"].to_numpy(float), committed["value"].to_numpy(float))
    worst = int(np.argmax(moved))
    where = list(committed.iloc[worst][keys])
    assert moved[worst] <= FLOAT_ORDER, f"{name}: {where} moved by {moved[worst]:.3g}"


def _setting(value: typing.Any, parameter: SearchParameter) -> float | int | str:
    """A trial's setting as trials.csv holds it, as the study's space gives it."""
    if parameter.choice is not None:
        return value if isinstance(value, str) else float(value)
    if parameter.integer is not None:
        return int(value)
    return float(value)
