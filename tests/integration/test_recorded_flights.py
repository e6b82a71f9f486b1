"""A recorded flight as the target, end to end through the CLI: the bundled scenario runs and
compares with finite results on every built-in filter's first steps, and a bad recording or a
radar that never sees the flight is one line, exit 2, nothing written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import ROOT

SCENARIO = ROOT / "scenarios" / "flight-toulouse.yaml"


def invoke(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def short_copy(tmp_path: Path, **changes: object) -> Path:
    """The bundled scenario, 10 minutes long, its file path made absolute, with ``changes``
    (dotted keys) written in."""
    data = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    data["duration_s"] = 600
    data["target"]["recording"]["file"] = str(ROOT / "data" / "flights" / "toulouse.json.gz")
    for key, value in changes.items():
        node = data
        *parents, last = key.split(".")
        for part in parents:
            node = node[part]
        node[last] = value
    path = tmp_path / "flight.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_a_recorded_flight_runs_and_compares(tmp_path: Path) -> None:
    scenario = short_copy(tmp_path)
    result = invoke("run", str(scenario), "--out", str(tmp_path / "run"), "-q")
    assert result.exit_code == 0, result.output
    track = pd.read_csv(tmp_path / "run" / "track.csv")
    assert track["t"].iloc[-1] <= 600 and np.isfinite(track[["tgt_x", "tgt_y", "tgt_z"]].to_numpy()).all()
    result = invoke("compare", str(scenario), "--out", str(tmp_path / "cmp"), "--runs", "4", "-q")
    assert result.exit_code == 0, result.output
    compare = (tmp_path / "cmp" / "compare.md").read_text(encoding="utf-8")
    assert "manoeuvres found in its truth" in compare
    bounds = pd.read_csv(tmp_path / "cmp" / "bounds.csv")
    truth = bounds[bounds["bound"] == "truth"]
    assert len(truth) > 100 and np.isfinite(truth[["pos_rmse_bound_m", "vel_rmse_bound_mps"]].to_numpy()).all()
    # The truth bound follows the flight's own departures from constant velocity, not the CV model's Q.
    cv = bounds[bounds["bound"] == "cv"]
    assert not np.allclose(truth["vel_rmse_bound_mps"].to_numpy(), cv["vel_rmse_bound_mps"].to_numpy(), rtol=0.01)


def test_a_relative_file_is_read_from_beside_the_scenario(tmp_path: Path) -> None:
    result = invoke("validate", str(SCENARIO))
    assert result.exit_code == 0, result.output


def test_bad_recordings_are_one_line_and_write_nothing(tmp_path: Path) -> None:
    cases = {
        "target.recording.icao24": ("ffffff", "target.recording.icao24: 'ffffff' is not in the file"),
        "target.recording.start_s": (1e6, "target.recording.start_s: expected less than the flight's length"),
        "radar.coverage.max_range_m": (10.0, "radar.coverage: expected the target in the radar's coverage"),
        "target.recording.file": (str(tmp_path / "none.json"), "no such file"),
    }
    for key, (value, expected) in cases.items():
        scenario = short_copy(tmp_path, **{key: value})
        out = tmp_path / "out"
        result = invoke("run", str(scenario), "--out", str(out), "-q")
        assert result.exit_code == 2, (key, result.output)
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], (key, result.output)
        assert not out.exists()
    data = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    del data["observer"]
    path = tmp_path / "no-site.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    result = invoke("run", str(path), "--out", str(tmp_path / "out"), "-q")
    assert result.exit_code == 2 and "observer.site: required with target.recording" in result.output


def test_a_simulated_target_out_of_coverage_is_refused(tmp_path: Path) -> None:
    """Coverage holds for any scenario: scenario 2's target flies level with the radar, never
    45 deg above it."""
    out = tmp_path / "out"
    result = invoke("run", str(ROOT / "scenarios" / "s2.yaml"), "--set", "radar.coverage={min_elevation_deg: 45}",
                    "--out", str(out), "-q")  # fmt: skip
    assert result.exit_code == 2 and "radar.coverage: expected the target in the radar's coverage" in result.output
    assert not out.exists()


@pytest.mark.slow
def test_every_filter_and_the_example_plugin_run_on_every_bundled_flight(tmp_path: Path) -> None:
    """The issue's target: each bundled flight scenario's trackers and the example plugin
    (examples/plugin, installed into a folder of its own) give finite RMSEs in every phase."""
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site),
                    str(ROOT / "examples" / "plugin")], check=True)  # fmt: skip
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    singer = {"name": "singer", "kind": "plugin", "plugin": "singer", "params": {"tau_s": 20, "sigma_m_mps2": 3}}
    for scenario in sorted((ROOT / "scenarios").glob("flight-*.yaml")):
        data = yaml.safe_load(scenario.read_text(encoding="utf-8"))
        data["target"]["recording"]["file"] = str((scenario.parent / data["target"]["recording"]["file"]).resolve())
        data["filters"].append(singer)
        path = tmp_path / scenario.name
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
        out = tmp_path / scenario.stem
        command = [sys.executable, "-m", "radar_ekf", "compare", str(path), "--runs", "3", "--no-tradeoff",
                   "--jobs", "1", "--out", str(out), "-q"]  # fmt: skip
        done = subprocess.run(command, env=env, capture_output=True, text=True)
        assert done.returncode == 0, (scenario.name, done.stderr)
        table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
        rmse = table[table["quantity"].isin(["position_rmse", "velocity_rmse"])]
        assert set(rmse["filter"]) == {entry["name"] for entry in data["filters"]}, scenario.name
        assert np.isfinite(rmse["value"].to_numpy(dtype=float)).all(), (
            scenario.name,
            rmse[~np.isfinite(rmse["value"])],
        )
