"""A picture of many targets through the command line: ``simulate`` writes its unlabelled plots
and their truth, ``validate`` reads it, the commands of one target refuse it in one line, and
a bad picture writes nothing."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import SCENARIOS

CROSSING = SCENARIOS / "crossing.yaml"


def invoke(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.stdout, result.stderr


def test_simulate_writes_the_plots_and_their_truth(tmp_path: Path) -> None:
    plots = tmp_path / "plots.csv"
    code, out, _ = invoke("simulate", str(CROSSING), "--out", str(plots), "--run-index", "3")
    assert code == 0 and "7 targets" in out
    table = pd.read_csv(plots, keep_default_na=False)
    assert list(table.columns) == ["t", "range_m", "bearing_deg", "elevation_deg", "obs_x_m", "obs_y_m", "obs_z_m",
                                   "truth"]  # fmt: skip
    assert set(table["truth"]) - {""} == {"east-1", "south-1", "shallow", "pair-a", "pair-b", "turner", "passer"}
    numbers = table[table["range_m"] != ""]
    ranges = numbers["range_m"].astype(float).to_numpy()
    times = numbers["t"].to_numpy()
    for t in set(times):  # each scan in order of range
        here = ranges[times == t]
        assert (here[1:] >= here[:-1]).all()
    truth = pd.read_csv(tmp_path / "plots_truth.csv")
    born = truth[truth["target"] == "pair-b"]["t"]
    assert born.min() >= 60 and born.max() <= 540
    again = tmp_path / "again.csv"
    assert invoke("simulate", str(CROSSING), "--out", str(again), "--run-index", "3")[0] == 0
    assert again.read_bytes() == plots.read_bytes()  # the same run, the same bytes


def test_validate_reads_a_picture_and_run_refuses_it(tmp_path: Path) -> None:
    code, out, _ = invoke("validate", str(CROSSING))
    assert code == 0 and out.startswith("ok:")
    for command in (["run"],):
        code, _, err = invoke(*command, str(CROSSING), "--out", str(tmp_path / "x"))
        assert code == 2 and err.count("\n") == 1 and "targets: expected target:" in err
    assert not (tmp_path / "x").exists()
    code, _, err = invoke("compare", str(CROSSING), "--jobs", "2", "--out", str(tmp_path / "x"))
    assert code == 2 and err.startswith("error: --jobs: not read for a picture") and not (tmp_path / "x").exists()
    code, _, err = invoke("simulate", str(CROSSING), "--geodetic", "--out", str(tmp_path / "g.csv"))
    assert code == 2 and "--geodetic" in err and not (tmp_path / "g.csv").exists()


@pytest.mark.parametrize(
    ("change", "where"),
    [
        (lambda d: d["targets"][1].update(appear_s=500, disappear_s=100), "targets[1].disappear_s"),
        (lambda d: d["targets"][0].update(initial_range_m=900_000), "targets[0]"),
        (lambda d: d["radar"]["coverage"].pop("max_range_m"), "radar.coverage.max_range_m"),
    ],
)
def test_a_bad_picture_is_one_line_and_writes_nothing(tmp_path: Path, change, where: str) -> None:  # type: ignore[no-untyped-def]
    data = yaml.safe_load(CROSSING.read_text(encoding="utf-8"))
    change(data)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data), encoding="utf-8")
    for command in ("simulate", "validate"):
        code, _, err = invoke(command, str(bad), *(["--out", str(tmp_path / "p.csv")] if command == "simulate" else []))
        assert code == 2 and f"bad.yaml: {where}: expected" in err and err.count("\n") == 1, err
    assert not (tmp_path / "p.csv").exists()


def test_a_picture_too_long_or_too_large_is_one_line_before_any_allocation(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Past a million scans a run (the single-target limit), or past what this process can be
    given (the memory check, here with 1 MiB available): exit 2, nothing written."""
    data = yaml.safe_load(CROSSING.read_text(encoding="utf-8"))
    data["duration_s"] = 1e7
    long = tmp_path / "long.yaml"
    long.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = invoke("simulate", str(long), "--out", str(tmp_path / "p.csv"))
    assert code == 2 and "radar.dt_s: expected at most 1,000,000 samples" in err and err.count("\n") == 1
    import radar_ekf.experiments.memory as memory

    monkeypatch.setattr(memory, "memory_available", lambda: (float(1 << 20), "a test's limit"))
    for command in ("simulate", "validate", "compare"):
        args = ["--out", str(tmp_path / ("p.csv" if command == "simulate" else "c"))] if command != "validate" else []
        code, _, err = invoke(command, str(CROSSING), *args)
        assert code == 2 and "duration_s: expected a picture that fits in memory" in err and err.count("\n") == 1
    assert not (tmp_path / "p.csv").exists() and not (tmp_path / "c").exists()


def test_set_reaches_a_pictures_trackers_and_targets(tmp_path: Path) -> None:
    """``--set`` paths are checked against the picture's schema: a tracker's and a target's
    fields change the results, a misspelt one is one line naming the key it meant."""
    out = tmp_path / "out"
    code, _, err = invoke("compare", str(CROSSING), "--runs", "1", "--out", str(out), "--quiet",
                          "--set", "trackers[0].sigma_w_mps2=3", "--set", "targets[0].speed_mps=240")  # fmt: skip
    assert code == 0, err
    assert "CV EKF, sigma_w 3 m/s^2" in (out / "compare.md").read_text(encoding="utf-8")
    code, _, err = invoke("simulate", str(CROSSING), "--out", str(tmp_path / "p.csv"), "--truth",
                          str(tmp_path / "t.csv"), "--set", "targets[0].speed_mps=240")  # fmt: skip
    assert code == 0, err
    truth = pd.read_csv(tmp_path / "t.csv")
    east = truth[truth["target"] == "east-1"]
    assert abs((east["tgt_vx_mps"] ** 2 + east["tgt_vy_mps"] ** 2).iloc[0] ** 0.5 - 240.0) < 1e-6  # floating point
    code, _, err = invoke("compare", str(CROSSING), "--runs", "1", "--out", str(tmp_path / "x"), "--set",
                          "trackers[0].sigmaw=3")  # fmt: skip
    assert code == 2 and "trackers[0].sigmaw: unknown key (did you mean 'sigma_w_mps2'?)" in err, err
