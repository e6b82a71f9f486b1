"""``radar-ekf compare`` in clutter (scenarios/s2-clutter.yaml): the track-loss table, figure and
columns, the clutter bound beside the others, and bad clutter input refused in one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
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
    assert set(lost.index) == {"ekf-chi2", "nn-chi2", "nn-wide", "pda-chi2", "pda-wide", "pda-ct", "imm-pda"}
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
    assert len(ratios) == 7 * 3
    text = (out / "compare.md").read_text()
    assert "## Track loss and divergence" in text and "In clutter: every scan holds" in text
    assert "PDA gate 0.9999" in text and "the target's own detection" in text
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


def test_simulate_writes_scans_that_track_reads_back(tmp_path: Path) -> None:
    """simulate writes each scan's detections (the target column marking the target's); the
    file read back holds the simulation's detections to the written digits; a file whose first
    two scans alone are marked (a recorded file with a cue) is tracked by a PDAF from the
    example config on both engines, which agree to 1e-6 m."""
    from radar_ekf.experiments.simulation import simulate
    from radar_ekf.sensor.measurement_files import read_measurements

    meas = tmp_path / "meas.csv"
    result = invoke("simulate", CLUTTER, "--out", meas, "--set", "duration_s=120", "--set", "target.maneuvers=[]")
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(meas)
    assert frame["target"].isin([0, 1]).all() and frame.groupby("t")["target"].sum().max() == 1
    read = read_measurements(meas, None)
    from radar_ekf.scenario.loading import load_scenario

    sim = simulate(load_scenario(CLUTTER, overrides=["duration_s=120", "target.maneuvers=[]"]))
    assert read.clutter_count is not None and sim.clutter_count is not None
    np.testing.assert_array_equal(read.clutter_count, sim.clutter_count)
    np.testing.assert_allclose(read.z, sim.z, rtol=1e-12)
    cued = tmp_path / "cued.csv"
    frame["target"] = frame["target"].where(frame["t"] < 2).astype("Int64")
    frame.to_csv(cued, index=False)
    config = SCENARIOS.parent / "examples" / "track-in-clutter.yaml"
    tracks = {}
    for engine in ("filterpy", "fast"):
        out = tmp_path / engine
        done = invoke("track", cued, "--config", config, "--engine", engine, "--out", out)
        assert done.exit_code == 0, done.output
        tracks[engine] = pd.read_csv(out / "track.csv")
    columns = ["est_rx", "est_ry", "est_rz"]
    np.testing.assert_allclose(tracks["fast"][columns], tracks["filterpy"][columns], atol=1e-6, rtol=0)
    assert tracks["fast"]["est_rx"].notna().sum() >= 115


def test_crowded_files_need_an_association_and_a_bounded_scan(tmp_path: Path) -> None:
    meas = tmp_path / "meas.csv"
    assert (
        invoke("simulate", CLUTTER, "--out", meas, "--set", "duration_s=60", "--set", "target.maneuvers=[]").exit_code
        == 0
    )
    plain = SCENARIOS.parent / "tests" / "data" / "track" / "filter.yaml"
    result = invoke("track", meas, "--config", plain, "--out", tmp_path / "a")
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and "association: required" in lines[0], result.stderr
    frame = pd.read_csv(meas)
    first = frame[frame["t"] == 0.0]
    crowded = pd.concat([first.iloc[[0] * 2001].assign(target=0), frame[frame["t"] > 0]])
    crowded.to_csv(tmp_path / "crowded.csv", index=False)
    config = SCENARIOS.parent / "examples" / "track-in-clutter.yaml"
    result = invoke("track", tmp_path / "crowded.csv", "--config", config, "--out", tmp_path / "b")
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1, result.stderr
    assert "row 2" in lines[0] and "at most 2000 detections in a scan, got 2001" in lines[0]
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
