"""Monte Carlo: consistency over many runs where the model is right, and the CLI's outputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from scipy.stats import binom

from radar_ekf.cli import main
from radar_ekf.experiments.monte_carlo import FilterSummary, run_monte_carlo
from radar_ekf.experiments.single import FIXED
from tests.conftest import SCENARIOS, straight_scenario

RUNS = 100
SPACING = 25  # steps; the ANEES autocorrelation here falls below 0.1 at a lag of about 25 steps


@pytest.fixture(scope="module")
def consistent_batch() -> FilterSummary:
    """100 runs, 800 s, of a manoeuvre-free track whose truth carries the filter's own process
    noise (sigma_w = 0.5 m/s^2 in both), fixed Q: the setting where the EKF is consistent."""
    scenario = straight_scenario(process_noise_mps2=0.5, sigma_w_mps2=0.5, duration_s=800.0, seed=7)
    scenario = scenario.model_copy(update={"detector": scenario.detector.model_copy(update={"enabled": False})})
    return run_monte_carlo(scenario, RUNS, "fast").filters[FIXED]


def test_anees_inside_its_95_percent_bounds(consistent_batch: FilterSummary) -> None:
    """A consistent filter's ANEES over 100 runs lies inside [chi2.ppf(0.025, 600)/100,
    chi2.ppf(0.975, 600)/100] with probability 0.95 at each step. Neighbouring steps are
    strongly correlated (lag-1 autocorrelation 0.85), so the count of inside steps is not
    binomial over all steps; over steps 25 apart (after the first 20) it nearly is:
    32 steps, X ~ Bin(32, 0.95), and P(X <= 26) = 0.005. Require X >= 27."""
    steps = consistent_batch.steps
    k = np.flatnonzero(np.isfinite(steps["anees"]))[20::SPACING]
    inside = (steps["anees"][k] >= steps["anees_low"][k]) & (steps["anees"][k] <= steps["anees_high"][k])
    assert k.size == 32
    assert binom.cdf(26, k.size, 0.95) < 0.006
    assert inside.sum() >= 27, f"{inside.sum()} of {k.size} spaced steps inside"


def test_false_alarm_rate_matches_alpha(consistent_batch: FilterSummary) -> None:
    """Flag rate on a consistent, non-manoeuvring track against alpha = 0.01, within 4 standard
    errors. Flags at neighbouring steps are correlated (successive windows share L - 1 NIS
    values), so the standard error is taken from the spread of the 100 runs' own rates, which
    are independent: SE = std(rate per run) / sqrt(runs). About 0.0011 here: a threshold with
    the wrong degrees of freedom (3 L + 3: rate 0.26 %) or twice the rate would fail."""
    rates = consistent_batch.detector  # no manoeuvre: every decided step is "before" it
    per_run = rates.false_alarm_rate
    pooled = rates.pooled_false_alarm_rate()
    standard_error = per_run.std(ddof=1) / np.sqrt(per_run.size)
    assert standard_error < 0.0015
    assert abs(pooled - 0.01) <= 4 * standard_error


def test_run_with_runs_writes_monte_carlo_outputs(tmp_path: Path) -> None:
    single, many = tmp_path / "one", tmp_path / "many"
    assert CliRunner().invoke(main, ["run", str(SCENARIOS / "s2.yaml"), "--out", str(single), "-q"]).exit_code == 0
    result = CliRunner().invoke(main, ["run", str(SCENARIOS / "s2.yaml"), "--out", str(many), "--runs", "6"])
    assert result.exit_code == 0, result.output
    assert "Monte Carlo, 6 runs (fast engine" in result.stdout
    for name in ("runs.csv", "consistency.csv", "mc_summary.md", "rmse.png", "nees.png", "convergence_hist.png"):
        assert (many / name).exists(), name
    runs = pd.read_csv(many / "runs.csv")
    assert len(runs) == 6 * 2 * 2 * 4  # runs x filters x phases x (3 parameters + solution)
    assert sorted(runs["run"].unique()) == list(range(6))
    assert set(runs["spawn_key"].astype(str)) == {str(i) for i in range(6)}
    assert not runs["diverged"].any()
    consistency = pd.read_csv(many / "consistency.csv")
    assert len(consistency) == 2 * 801 and {"anees", "anees_low", "anis_high", "flag_rate"} <= set(consistency)
    # Run 0's single-run files are exactly those of a plain `run`.
    for name in ("track.csv", "track_fixed_q.csv", "convergence.csv", "summary.md"):
        assert (many / name).read_bytes() == (single / name).read_bytes(), name
    # Run 0 of the Monte Carlo agrees with the single run.
    run0 = runs[(runs["run"] == 0) & (runs["filter"] == "adaptive_q")].set_index(["phase", "parameter"])
    conv = pd.read_csv(single / "convergence.csv")
    conv = conv[conv["filter"] == "adaptive_q"].set_index(["phase", "parameter"])
    pd.testing.assert_series_equal(run0["converged_at_s"], conv["converged_at_s"], check_names=False)
    summary = (many / "mc_summary.md").read_text()
    assert "| Phase | Parameter | Paper | Adaptive Q | Fixed Q |" in summary


def test_bad_runs_count_is_refused(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["run", str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "x"), "--runs", "0"])
    assert result.exit_code == 2 and "expected a number of runs" in result.stderr
    assert not (tmp_path / "x").exists()
