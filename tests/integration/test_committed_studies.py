"""The committed tuning studies (results/<study>/, made by ``radar-ekf tune studies/<study>.yaml``
with one job) hold what the code computes today, under the numerical contract
(docs/numerical-contract.md, "Tuning studies"):

- their first 12 trials (the untuned trial 0, 9 random start-up trials and TPE's first two proposals) and their
  first 4 pruned ones, each filtered again at its committed settings: its value (at the chunk where it
  finished or was pruned) within 1e-6 relative of the value Optuna was told (at 7 digits), or, for a trial
  benchmarks/study_contract.py found chaotic at its settings (results/<study>/chaotic_trials.csv),
  within three times the largest move seen there;
- the untuned entry and the winner filtered again, on the tuning and the validation runs:
  every figure of validation.csv to FLOAT_ORDER.

Which settings TPE proposes after a trial whose value moved is this machine's (the chain can
branch on another CPU), so the proposals themselves are checked on one machine only
(tests/integration/test_tune.py: the same study twice).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from radar_ekf.experiments.filter_choice import default_filters
from radar_ekf.experiments.tuning import TrialTask, evaluate_trial, written
from radar_ekf.experiments.tuning_study import TuneResult, candidate
from radar_ekf.reports.tune import validation_frame
from radar_ekf.scenario.study import SearchParameter
from radar_ekf.scenario.study_loading import load_study
from tests.conftest import ROOT
from tests.contract import CHAOTIC_MARGIN, FLOAT_ORDER, WRITTEN_DIGITS, relative_moves

STUDIES = ("s2-imm-cv-ct", "s2-random-turn-imm-cv-ct", "s2-paper-table2", "s2-random-turn-imm-cv-lr",
           "s2-random-turn-imm-cv-ct-cv", "flights-imm-cv-lr", "flights-imm-cv-ct-cv")
FIRST_TRIALS = 12  # past the 10 random start-up trials: TPE's own proposals begin
PRUNED_TRIALS = 4  # and the first pruned ones, as many as there are (pruning starts once 10 trials are complete)
# two values each rounded to 7 significant digits: 1e-6 relative is one unit of the 7th digit
# for a value with leading digit 1, and up to ten units for a leading 9 (a looser check there)
ONE_WRITTEN_UNIT = 2 * WRITTEN_DIGITS


def settings_of(row: pd.Series, space: dict[str, SearchParameter]) -> dict[str, float | int | str]:
    """A trials.csv row's settings, typed as the study's space gives them."""
    return {path: parameter.typed(row[path]) for path, parameter in space.items()}


@pytest.mark.parametrize("name", STUDIES)
def test_the_committed_trials_have_the_committed_values(name: str) -> None:
    study, scenario, entry = load_study(ROOT / "studies" / f"{name}.yaml", default_filters)
    trials = pd.read_csv(ROOT / "results" / name / "trials.csv")
    pruned = trials.index[trials["state"] == "PRUNED"][:PRUNED_TRIALS]
    committed = trials.loc[sorted({*trials.index[:FIRST_TRIALS], *pruned})]
    assert (committed["state"] == "PRUNED").sum() == min(PRUNED_TRIALS, int((trials["state"] == "PRUNED").sum()))
    fresh = []
    for _, row in committed.iterrows():
        task = TrialTask(scenario, entry, settings_of(row, study.space), study.objectives, study.runs, {})
        fresh.append(written(evaluate_trial(task).steps[int(row["chunks"]) - 1]))
    moved = relative_moves(np.array(fresh), committed["value"].to_numpy(dtype=float))
    chaotic = pd.read_csv(ROOT / "results" / name / "chaotic_trials.csv")
    seen = chaotic.set_index("number")["largest_relative_move"].reindex(committed["number"]).fillna(0.0)
    allowed = np.maximum(ONE_WRITTEN_UNIT, CHAOTIC_MARGIN * seen.to_numpy(dtype=float))
    worst = int(np.argmax(moved / allowed))
    assert moved[worst] <= allowed[worst], (
        f"{name}: trial {committed['number'].iloc[worst]} moved by {moved[worst]:.3g} (allowed {allowed[worst]:.3g})"
    )


@pytest.mark.parametrize("name", STUDIES)
def test_the_committed_winner_validates_as_committed(name: str) -> None:
    study, scenario, entry = load_study(ROOT / "studies" / f"{name}.yaml", default_filters)
    committed = pd.read_csv(ROOT / "results" / name / "validation.csv", keep_default_na=False, na_values=[""])
    trials = pd.read_csv(ROOT / "results" / name / "trials.csv").set_index("number")
    numbers = [int(n) for n in committed["trial"].dropna().unique()]
    complete = trials[trials["state"] == "COMPLETE"]
    assert numbers == [int(complete["value"].idxmin())], "validation.csv holds trials.csv's best trial"
    untuned = candidate(study, scenario, entry, None, {})
    chosen = [candidate(study, scenario, entry, n, settings_of(trials.loc[n], study.space)) for n in numbers]
    fresh = validation_frame(TuneResult(study, scenario, untuned, chosen, len(chosen), [], 1))
    keys = ["candidate", "runs", "quantity", "phase"]
    assert fresh[keys].fillna("").astype(str).equals(committed[keys].fillna("").astype(str))
    moved = relative_moves(fresh["value"].to_numpy(float), committed["value"].to_numpy(float))
    worst = int(np.argmax(moved))
    where = list(committed.iloc[worst][keys])
    assert moved[worst] <= FLOAT_ORDER, f"{name}: {where} moved by {moved[worst]:.3g}"
