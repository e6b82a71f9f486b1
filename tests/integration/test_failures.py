"""Numerical failure and hostile values: a failing filter stops its run and says so; it
never crashes the batch, the CLI or a sweep."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.experiments.monte_carlo import run_monte_carlo
from radar_ekf.experiments.single import ADAPTIVE, FIXED, run_single
from radar_ekf.scenario.loading import load_scenario
from tests.conftest import SCENARIOS

# Sigmas of 1e-200 make S = H P H^T + R underflow to a singular matrix at the first update.
SINGULAR = [f"radar.{k}=1e-200" for k in ("sigma_range_m", "sigma_bearing_deg", "sigma_elevation_deg")] + [
    "filter.sigma_w_mps2=1e-200"
]


@pytest.mark.parametrize("engine", ["filterpy", "fast"])
def test_singular_innovation_covariance_stops_the_run(engine: str) -> None:
    scenario = load_scenario(SCENARIOS / "s2.yaml", SINGULAR)
    result = run_single(scenario, engine=engine)
    for name in (ADAPTIVE, FIXED):
        track = result.filters[name].track
        assert track.failed_at == 2, "the first update (two-point start at sample 1)"
        assert np.isnan(track.x[2:]).all()
        assert all(row.converged_at_s is None for row in result.filters[name].convergence)


def test_a_failing_run_does_not_take_the_batch_down() -> None:
    """q_factor 1e6 with sigma_w 1e4 and a 1 mm range noise drive P's condition number past
    1e17 within 50 steps, until it is no longer positive definite in floating point: that run
    stops with that reason in both engines, the other runs and filters go on. Where cond(P)
    exceeds 1/eps = 4.5e15 round-off decides the exact step, so the engines may stop a few
    samples apart (51 and 53 here); anything else must agree."""
    # the envelope opened as wide as a file may (evaluation/envelope.py)
    scenario = load_scenario(SCENARIOS / "s2.yaml", ["detector.q_factor=1e6", "filter.sigma_w_mps2=1e4",
                                                      "radar.sigma_range_m=1e-3", "track_loss.max_speed_mps=1e6",
                                                      "track_loss.max_range_m=1e9"])  # fmt: skip
    fast = run_monte_carlo(scenario, 4, "fast")
    reference = run_monte_carlo(scenario, 4, "filterpy")
    for name in fast.filters:
        a, b = fast.filters[name], reference.filters[name]
        np.testing.assert_array_equal(a.failed_at >= 0, b.failed_at >= 0)
        np.testing.assert_array_equal(a.failed_reason, b.failed_reason)
        assert np.all(np.abs(a.failed_at - b.failed_at) <= 5)
        assert np.isnan(
            fast.filters[name].convergence[("after_maneuver", "solution")][fast.filters[name].diverged]
        ).all()
    # run 1's estimate passes even the widest envelope (1e6 m/s, 1e9 m) a few samples before its P
    # would stop being positive definite: both filters stop there, on both engines, and only it
    for name in (ADAPTIVE, FIXED):
        assert list(fast.filters[name].diverged) == [False, True, False, False]
        assert fast.filters[name].failure_names()[1].startswith("the estimate left the physical envelope")


def test_cli_reports_a_failed_filter_and_still_writes(tmp_path: Path) -> None:
    args = ["run", str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "out")]
    for item in SINGULAR:
        args += ["--set", item]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "**The Adaptive Q filter failed at t = 2 s (singular innovation covariance)**" in summary


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("? [a, b]\n: 1\n", "expected a plain key"),
        ("radar: {sigma_range_m: 1.0e+200}\n", "radar.sigma_range_m: expected <= 10000000"),
        ("detector: {alpha: 1.0e-17}\n", "detector.alpha: expected >= 0.000000000001"),
        ("duration_s: 1.0e+12\n", "duration_s: expected <= 100000000"),
    ],
)
def test_hostile_values_are_one_line_errors(text: str, needle: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    base = (SCENARIOS / "s2.yaml").read_text(encoding="utf-8")
    path.write_text(text + "\n".join(line for line in base.splitlines() if not line.startswith(text.split(":")[0]))
                    if not text.startswith("?") else text, encoding="utf-8")  # fmt: skip
    result = CliRunner().invoke(main, ["validate", str(path)])
    assert result.exit_code == 2
    assert needle in result.stderr, result.stderr


def test_exponent_without_a_dot_is_a_number() -> None:
    """PyYAML (YAML 1.1) reads 1e-3 as text; radar-ekf reads it as the number everyone means."""
    scenario = load_scenario(SCENARIOS / "s2.yaml", ["filter.sigma_w_mps2=1e-1", "radar.sigma_range_m=2E1"])
    assert scenario.filter.sigma_w_mps2 == 0.1 and scenario.radar.sigma_range_m == 20.0
