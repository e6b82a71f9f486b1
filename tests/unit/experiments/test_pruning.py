"""tune's pruning (experiments/tuning.py, is_pruned, with the thresholds of
tuning_study.pruning_thresholds) decides as Optuna's MedianPruner(n_startup_trials=10,
n_warmup_steps=1) does, trial for trial, on studies of random intermediate values."""

from __future__ import annotations

import numpy as np
import optuna
import pytest

from radar_ekf.experiments.tuning import is_pruned
from radar_ekf.experiments.tuning_study import PRUNING_STARTUP, pruning_thresholds

STEPS = 4


def study_of(rng: np.random.Generator, complete: int) -> optuna.Study:
    """Complete trials with values after each of the first STEPS - 1 chunks (3 decimals: no
    value lands within a rounding of a median), and a few pruned ones."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study()
    distribution = {"x": optuna.distributions.FloatDistribution(0.0, 1.0)}
    for _ in range(complete):
        steps = np.round(rng.uniform(1.0, 10.0, STEPS), 3)
        study.add_trial(optuna.trial.create_trial(
            params={"x": 0.5}, distributions=distribution, value=float(steps[-1]),
            intermediate_values={s: float(v) for s, v in enumerate(steps[:-1])},
        ))  # fmt: skip
    for _ in range(3):
        steps = np.round(rng.uniform(1.0, 10.0, 2), 3)
        study.add_trial(optuna.trial.create_trial(
            params={"x": 0.5}, distributions=distribution, state=optuna.trial.TrialState.PRUNED,
            intermediate_values={s: float(v) for s, v in enumerate(steps)},
        ))  # fmt: skip
    return study


@pytest.mark.parametrize("complete", [PRUNING_STARTUP - 1, PRUNING_STARTUP, 15, 40])
def test_the_median_rule_decides_as_optunas_median_pruner(complete: int) -> None:
    rng = np.random.default_rng(complete)
    pruner = optuna.pruners.MedianPruner(n_startup_trials=PRUNING_STARTUP, n_warmup_steps=1)
    decided = 0
    for _ in range(20):
        study = study_of(rng, complete)
        thresholds = pruning_thresholds(study)
        steps = [float(v) for v in np.round(rng.uniform(1.0, 10.0, STEPS - 1), 3)]
        for last in range(STEPS - 1):
            mine = is_pruned(steps[: last + 1], thresholds.get(last))
            candidate = optuna.trial.create_trial(
                params={"x": 0.5}, distributions={"x": optuna.distributions.FloatDistribution(0.0, 1.0)},
                state=optuna.trial.TrialState.RUNNING,
                intermediate_values={s: v for s, v in enumerate(steps[: last + 1])},
            )  # fmt: skip
            assert mine == pruner.prune(study, candidate), (complete, steps[: last + 1], thresholds)
            decided += mine
    if complete < PRUNING_STARTUP:
        assert decided == 0
    else:
        assert decided > 0, "some trials were pruned: the comparison saw both decisions"
