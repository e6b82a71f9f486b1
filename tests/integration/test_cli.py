"""The command line end to end (click's CliRunner), and every bad-input case: one line on
stderr naming the file and the field, exit code 2, no traceback, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import DATA, SCENARIOS

BAD = DATA / "bad"
OUTPUTS = {
    "run.json",
    "track.csv",
    "track_fixed_q.csv",
    "convergence.csv",
    "bounds.csv",
    "summary.md",
    "trajectory.png",
    "speed.png",
    "course.png",
    "elevation.png",
    "errors.png",
    "detector.png",
}


def invoke(*args: str) -> object:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


@pytest.mark.parametrize("name", ["s1", "s2"])
def test_run_bundled_scenario_writes_the_contract(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = invoke("run", str(SCENARIOS / f"{name}.yaml"))
    assert result.exit_code == 0, result.output
    assert f"{name}: wrote results/{name}/" in result.stdout
    folder = tmp_path / "results" / name
    assert {p.name for p in folder.iterdir()} == OUTPUTS
    meta = json.loads((folder / "run.json").read_text())
    assert meta["scenario"]["name"] == name and meta["seed"]["root"] == meta["scenario"]["seed"]
    f = meta["filter"]
    assert f["state"] == ["vx", "vy", "vz", "rx", "ry", "rz"]
    assert f["dt"] == 1.0 and f["t0"] == 1.0 and f["window"] == 5 and f["alpha"] == 0.01
    assert f["threshold"] == pytest.approx(30.578, abs=1e-3) and f["q_factor"] == 10
    assert len(f["x0"]) == 6 and len(f["P0"]) == 6 and len(f["Q"]) == 6 and len(f["R"]) == 3
    assert set(meta["library_versions"]) >= {"filterpy", "numpy", "python"}
    track = pd.read_csv(folder / "track.csv")
    assert len(track) == 801
    cov = [c for c in track.columns if c.startswith("cov_")]
    assert len(cov) == 21 and cov[0] == "cov_vx_vx" and cov[1] == "cov_vx_vy" and cov[-1] == "cov_rz_rz"
    for column in ("q_scale", "nis", "nis_window", "maneuver", "est_course_deg", "err_speed_mps", "z_bearing_deg"):
        assert column in track.columns
    assert track["est_vx"].iloc[:2].isna().all() and track["est_vx"].iloc[2:].notna().all()
    conv = pd.read_csv(folder / "convergence.csv")
    assert set(conv["filter"]) == {"adaptive_q", "fixed_q"}
    assert set(conv["phase"]) == {"before_maneuver", "after_maneuver"}
    summary = (folder / "summary.md").read_text()
    assert "| Phase | Parameter | Tolerance | Paper | Adaptive Q | Fixed Q |" in summary
    bounds = pd.read_csv(folder / "bounds.csv")
    assert list(bounds.columns) == ["t", "bound", "pos_rmse_bound_m", "vel_rmse_bound_mps"]
    assert list(dict.fromkeys(bounds["bound"])) == ["cv", "truth"]
    for _, rows in bounds.groupby("bound"):
        assert rows["t"].tolist() == track["t"].iloc[1:].tolist(), "from t0 (run.json) to the last sample"
        P0 = np.array(f["P0"])
        assert rows["pos_rmse_bound_m"].iloc[0] == pytest.approx(np.sqrt(np.trace(P0[3:, 3:])), rel=1e-6)  # %.7g
        assert rows["vel_rmse_bound_mps"].iloc[0] == pytest.approx(np.sqrt(np.trace(P0[:3, :3])), rel=1e-6)
        assert (rows[["pos_rmse_bound_m", "vel_rmse_bound_mps"]] > 0).all().all()


def test_run_overrides_and_quiet(tmp_path: Path) -> None:
    out = tmp_path / "o"
    result = invoke(
        "run",
        str(SCENARIOS / "s2.yaml"),
        "--out",
        str(out),
        "--quiet",
        "--set",
        "radar.sigma_range_m=20",
        "--set",
        "detector.enabled=false",
        "--set",
        "duration_s=400",
    )
    assert result.exit_code == 0 and result.stdout == ""
    meta = json.loads((out / "run.json").read_text())
    assert meta["scenario"]["radar"]["sigma_range_m"] == 20.0
    assert "--set" in meta["command"]
    assert not (out / "track_fixed_q.csv").exists(), "detector off: only the fixed-Q filter runs"
    assert len(pd.read_csv(out / "track.csv")) == 401


def test_validate_and_schema() -> None:
    ok = invoke("validate", str(SCENARIOS / "s1.yaml"), str(SCENARIOS / "s2.yaml"))
    assert ok.exit_code == 0 and ok.stdout.count("ok: ") == 2
    schema = invoke("schema")
    assert schema.exit_code == 0 and json.loads(schema.stdout)["title"] == "radar-ekf scenario"


BAD_CASES = [
    ("unknown_key_typo", "target.sped_mps", "did you mean 'speed_mps'"),
    ("unknown_top_level_key", "durations_s", "did you mean 'duration_s'"),
    ("yaml_syntax_error", "", "YAML syntax error at line 15"),
    ("wrong_type_quoted_number", "radar.sigma_range_m", "remove the quotes"),
    ("negative_sigma", "radar.sigma_bearing_deg", "expected > 0, got -0.33"),
    ("zero_dt", "radar.dt_s", "expected >= 0.000001, got 0"),
    ("zero_speed", "target.speed_mps", "expected > 0, got 0"),
    ("maneuver_after_end", "target.maneuvers[0].start_s", "inside the run"),
    ("bearing_out_of_range", "target.initial_bearing_deg", "expected <= 360, got 400"),
    ("elevation_out_of_range", "target.initial_elevation_deg", "expected < 90, got 90"),
    ("zero_turn_rate_with_course_change", "target.maneuvers[0].turn_rate_dps", "course change of +125 deg"),
    ("duplicate_key", "", "duplicate key 'course_deg'"),
    ("missing_required", "radar.dt_s", "required field is missing"),
    ("python_object_tag", "", "is not allowed"),
    ("nan_value", "radar.sigma_range_m", "finite number"),
    ("not_a_mapping", "", "expected a mapping"),
    ("empty", "", "empty file"),
    ("random_lo_above_hi", "target.maneuvers[0].start_s", "expected uniform: [lo, hi] with lo < hi, got [400, 200]"),
    ("random_below_field_bound", "target.maneuvers[0].start_s", "U(-50, 100) reaches -50: expected >= 0"),
    ("random_normal_untruncated", "target.maneuvers[0].turn_rate_dps", "add truncate: [a, b] inside them"),
    ("random_bad_choice", "target.maneuvers[0].direction", "option sideways of the choice: expected 'shortest'"),
    ("random_outside_target", "radar.sigma_range_m", "for target fields only; radar is shared by every run"),
    ("random_turns_overlap_at_an_end", "target.maneuvers[1].start_s", "when target.maneuvers[0].turn_rate_dps = 1"),
]


def assert_one_line_error(result: object, *needles: str) -> None:
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.mark.parametrize(("name", "path", "message"), BAD_CASES)
def test_bad_scenario_gives_one_line_and_writes_nothing(
    name: str, path: str, message: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    file = BAD / f"{name}.yaml"
    result = invoke("run", str(file))
    assert_one_line_error(result, f"{file}: {path}" if path else str(file), message)
    assert list(tmp_path.iterdir()) == [], "nothing may be written"
    checked = invoke("validate", str(file))
    assert checked.exit_code == 2 and message in checked.stderr


def test_missing_file_and_bad_overrides(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(invoke("run", "nope.yaml"), "nope.yaml: no such file")
    s2 = str(SCENARIOS / "s2.yaml")
    assert_one_line_error(
        invoke("run", s2, "--set", "radar.sigma_rang_m=3"), "--set radar.sigma_rang_m", "did you mean 'sigma_range_m'"
    )
    assert_one_line_error(invoke("run", s2, "--set", "radar.dt_s=-1"), "radar.dt_s", "expected >= 0.000001")
    assert_one_line_error(invoke("run", s2, "--set", "target.maneuvers[0].start_s=801"), "inside the run")
    assert_one_line_error(invoke("run", s2, str(SCENARIOS / "s1.yaml"), "--out", "x"), "single FILE")
    # One bad file among good ones: nothing at all is run or written.
    assert_one_line_error(invoke("run", s2, str(BAD / "zero_dt.yaml")), "radar.dt_s")
    # A run with one detection in 20 s never starts the filter: found once simulated, still one line.
    never = ["--set", "radar.p_detect=0.05", "--set", "duration_s=20", "--set", "target.maneuvers=[]"]
    assert_one_line_error(invoke("run", s2, *never), f"{s2}: radar.p_detect", "needs two to start")
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_is_refused_before_running(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(blocker / "sub"))
    assert_one_line_error(result, "not a folder")


def test_failed_write_leaves_previous_results_intact(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "res"
    assert invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(out), "-q").exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    import radar_ekf.reports.plots.run

    def crash(*_: object, **__: object) -> None:
        raise RuntimeError("simulated crash while drawing")

    monkeypatch.setattr(radar_ekf.reports.plots.run, "draw_run_figures", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(out), "--set", "radar.sigma_range_m=50")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["res"], "no staging folder is left behind"


def test_output_folder_of_something_else_needs_force(tmp_path: Path) -> None:
    """run replaces its results folder whole, so a folder holding anything but this
    scenario's earlier results is refused unless --force."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious", encoding="utf-8")
    refused = invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(mine))
    assert_one_line_error(refused, "holds files that are not radar-ekf results", "--force")
    assert (mine / "thesis.tex").read_text() == "precious"
    out = tmp_path / "out"
    assert invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(out), "-q").exit_code == 0
    assert invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(out), "-q").exit_code == 0, "the same scenario again"
    other = invoke("run", str(SCENARIOS / "s1.yaml"), "--out", str(out))
    assert_one_line_error(other, "holds the run results of 's2'")
    assert invoke("run", str(SCENARIOS / "s1.yaml"), "--out", str(out), "-q", "--force").exit_code == 0
    assert json.loads((out / "run.json").read_text())["scenario"]["name"] == "s1"
