"""``radar-ekf compare`` in clutter (scenarios/s2-clutter.yaml): the track-loss table, figure and
columns, the clutter bound beside the others, and bad clutter input refused in one line."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner, Result

from radar_ekf.cli import main
from tests.conftest import SCENARIOS

CLUTTER = SCENARIOS / "s2-clutter.yaml"


def invoke(*args: str | Path) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_compare_in_clutter_reports_track_loss_and_the_clutter_bound(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    result = invoke("compare", CLUTTER, "--runs", "6", "--no-tradeoff", "--out", out, "--set", "duration_s=400")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "compare.csv")
    lost = table[table["quantity"] == "track_lost"].set_index("filter")["value"]
    assert set(lost.index) == {"ekf-chi2", "nn-chi2", "nn-wide", "pda-chi2", "pda-wide", "pda-ct"}
    assert ((lost >= 0) & (lost <= 1)).all()
    steps = pd.read_csv(out / "compare_steps.csv")
    for name, share in lost.items():  # the last step's share lost is the table's
        assert steps[steps["filter"] == name]["lost_share"].iloc[-1] == pytest.approx(share)
    bounds = pd.read_csv(out / "bounds.csv")
    by = {name: part.set_index("t") for name, part in bounds.groupby("bound")}
    assert set(by) == {"cv", "truth", "clutter"}
    # less information a scan (q < 1) can only raise the bound
    assert (by["clutter"]["pos_rmse_bound_m"] >= by["truth"]["pos_rmse_bound_m"]).all()
    ratios = table[(table["quantity"] == "position_rmse_over_bound") & (table["parameter"] == "clutter")]
    assert len(ratios) == 6 * 3
    text = (out / "compare.md").read_text()
    assert "## In clutter" in text and "PDA gate 0.9999" in text and "the target's own detection" in text
    assert (out / "track_loss.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("setting", "path", "message"),
    [
        ("radar.clutter.per_gate=-1", "radar.clutter.per_gate", "expected >= 0"),
        ("radar.clutter.density_per_m_rad2=5", "radar.clutter", "exactly one of density_per_m_rad2 and per_gate"),
        ("radar.clutter.per_gate=900", "radar.clutter", "expected at most 2000 false alarms a scan"),
        ("filters[3].association.gate_probability=1.0", "filters[3].association.gate_probability", "expected < 1"),
        ("filters[3].association.gate_probability=0", "filters[3].association.gate_probability", "expected > 0"),
    ],
)
def test_bad_clutter_settings_are_one_line(setting: str, path: str, message: str, tmp_path: Path) -> None:
    result = invoke("compare", CLUTTER, "--set", setting, "--out", tmp_path / "x")
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and path in lines[0] and message in lines[0], result.stderr
    assert not (tmp_path / "x").exists()


def test_the_clutter_scenario_validates() -> None:
    assert invoke("validate", CLUTTER).exit_code == 0
