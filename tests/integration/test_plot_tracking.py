"""``radar-ekf track`` of a plot file: a picture's run written by ``simulate``, its truth column
cut away, is tracked from the file alone (tracks started, confirmed and deleted), the file
carries the scans exactly (the tracks and the GOSPA from the file are those of the run in
memory), ``--truth`` scores the tracks, and every bad input is one line that writes nothing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.experiments.picture_compare import engine_tracker, tracker_settings
from radar_ekf.experiments.picture_simulation import checked_truth, simulate_picture
from radar_ekf.reports.plot_tracks import TRACK_COLUMNS
from radar_ekf.scenario.picture import load_picture
from radar_ekf.tracking.logic import CONFIRMED
from tests.conftest import SCENARIOS

CROSSING = SCENARIOS / "crossing.yaml"
RUN = 2
YARDSTICK = [entry["name"] for entry in yaml.safe_load(CROSSING.read_text())["trackers"]].index("true-association")


def invoke(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def plot_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """Run RUN of crossing.yaml as its plot file, the same without the truth column, and its truth."""
    folder = tmp_path_factory.mktemp("plots")
    labelled = folder / "plots.csv"
    assert invoke("simulate", str(CROSSING), "--out", str(labelled), "--run-index", str(RUN))[0] == 0
    table = pd.read_csv(labelled, dtype=str, keep_default_na=False)
    plain = folder / "plain.csv"
    table.drop(columns=["truth"]).to_csv(plain, index=False)
    return labelled, plain, folder / "plots_truth.csv"


def test_a_plot_file_without_labels_is_tracked_and_scored(plot_files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    labelled, plain, truth = plot_files
    out = tmp_path / "out"
    code, stdout, stderr = invoke("track", str(plain), "--config", str(CROSSING), "--truth", str(truth),
                                  "--engine", "fast", "--out", str(out))  # fmt: skip
    assert code == 0, stderr
    assert "tracks started" in stdout and "mean GOSPA" in stdout
    assert sorted(p.name for p in out.iterdir()) == ["gospa.csv", "map.png", "run.json", "track.md", "tracks.csv",
                                                     "tracks.png"]  # fmt: skip
    tracks = pd.read_csv(out / "tracks.csv")
    assert tuple(tracks.columns) == TRACK_COLUMNS
    assert set(tracks["status"]) == {"tentative", "confirmed"}
    assert (tracks[[c for c in TRACK_COLUMNS if c.startswith("sigma_")]] > 0).all().all()
    confirmed = tracks[tracks["status"] == "confirmed"]["track"].unique()
    assert 7 <= confirmed.size <= 12  # seven aircraft, and a few broken tracks at most (test_gnn_tracker's rates)
    last = tracks["t"].max()
    assert (tracks.groupby("track")["t"].max() < last).any()  # some tracks were deleted before the end
    meta = json.loads((out / "run.json").read_text())
    assert meta["kind"] == "track" and meta["tracker"]["name"] == "gnn" and meta["false_confirmed_tracks"] == 0
    report = (out / "track.md").read_text()
    for name in ("east-1", "south-1", "shallow", "pair-a", "pair-b", "turner", "passer"):
        assert f"| {name} |" in report
    gospa = pd.read_csv(out / "gospa.csv")
    assert list(gospa.columns) == ["t", "gospa", "localisation", "missed", "false", "confirmed_tracks",
                                   "targets_in_coverage"]  # fmt: skip
    # GOSPA^p is the sum of its parts (p = 2), to gospa.csv's 7 significant digits
    np.testing.assert_allclose(gospa["gospa"] ** 2, gospa[["localisation", "missed", "false"]].sum(axis=1), rtol=1e-6)

    again = tmp_path / "again"
    assert invoke("track", str(labelled), "--config", str(CROSSING), "--engine", "fast", "--out", str(again))[0] == 0
    assert (again / "tracks.csv").read_bytes() == (out / "tracks.csv").read_bytes()  # the truth column unread


def test_the_file_carries_the_scans_exactly(plot_files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The tracks from the plot file are the tracks of the same run in memory (csv_cell writes
    the shortest repr that round-trips, degrees back to radians aside: 1e-9 m)."""
    _, plain, _ = plot_files
    out = tmp_path / "out"
    assert invoke("track", str(plain), "--config", str(CROSSING), "--engine", "fast", "--out", str(out))[0] == 0
    picture = load_picture(CROSSING)
    truth = checked_truth(picture, "crossing")
    batch = simulate_picture(picture, truth, [RUN])
    ids, status, state, _, _, _ = engine_tracker("fast")(truth.t, batch.scans[0], batch.counts[0],
                                                      batch.observer_used[0],
                                                      tracker_settings(picture.radar, picture.trackers[0]))  # fmt: skip
    tracks = pd.read_csv(out / "tracks.csv")
    k, slot = np.nonzero(ids >= 0)
    np.testing.assert_array_equal(tracks["track"], ids[k, slot])
    np.testing.assert_array_equal(tracks["status"] == "confirmed", status[k, slot] == CONFIRMED)
    position = state[k, slot, 3:] + batch.observer_used[0][k]
    np.testing.assert_allclose(tracks[["x_m", "y_m", "z_m"]], position, rtol=1e-9, atol=1e-6)  # 10 digits in the CSV


def test_both_engines_track_the_file_alike(plot_files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    _, plain, _truth = plot_files
    tables = {}
    for engine in ("filterpy", "fast"):
        out = tmp_path / engine
        assert invoke("track", str(plain), "--config", str(CROSSING), "--engine", engine, "--out", str(out),
                      "--tracker", "gnn-score")[0] == 0  # fmt: skip
        tables[engine] = pd.read_csv(out / "tracks.csv")
    np.testing.assert_array_equal(tables["fast"]["track"], tables["filterpy"]["track"])
    np.testing.assert_array_equal(tables["fast"]["status"], tables["filterpy"]["status"])
    np.testing.assert_allclose(tables["fast"]["x_m"], tables["filterpy"]["x_m"], rtol=0, atol=1e-6)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


HEADER = "t,range_m,bearing_deg,elevation_deg,obs_x_m,obs_y_m,obs_z_m\n"


@pytest.mark.parametrize(
    ("plots", "extra", "expected"),
    [
        (HEADER + "4,1000,10,1,0,0,0\n0,1000,10,1,0,0,0\n", [], "row 3, column t: expected a time at or after"),
        (HEADER + "0,1000,10,1,0,0,0\n" + "4,1000,10,1,0,0,0\n" * 2001, [],
         "row 3: expected at most 2000 detections in a scan"),
        (HEADER + "0,1000,10,1,0,0,0\n", [], "expected at least two scans"),
        (HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n", ["--tracker", "nope"],
         "trackers: expected a tracker named 'nope'"),
        (HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n", ["--tracker", "true-association"],
         f"trackers[{YARDSTICK}].association: expected gnn"),
        (HEADER.replace("obs_z_m", "sigma_range_m,obs_z_m") + "0,1000,10,1,0,0,5,0\n", [],
         "row 1, column sigma_range_m: unknown column"),
        (HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n", ["--report", "r.jsonl"],
         "trackers: expected one target's filter for --report"),
        (HEADER + "0,1000,10,1,0,0,0\n0.0001,1000,10,1,0,0,0\n", [],
         "row 3, column t: expected scans at least 0.001 s apart"),
        (HEADER + "0,1000,10,1,0,0,0\n4,0.5,10,1,0,0,0\n", [],
         "row 3, column range_m: expected a range of at least 1 m"),
    ],
    ids=["back-in-time", "crowded-scan", "one-scan", "unknown-tracker", "yardstick", "sigma-column", "report",
         "scans-too-close", "range-too-near"],
)  # fmt: skip
def test_a_bad_plot_file_or_option_is_one_line(tmp_path: Path, plots: str, extra: list[str], expected: str) -> None:
    source = _write(tmp_path / "plots.csv", plots)
    out = tmp_path / "out"
    code, _stdout, stderr = invoke("track", str(source), "--config", str(CROSSING), "--out", str(out), *extra)
    assert code == 2 and stderr.count("\n") == 1 and expected in stderr, stderr
    assert not out.exists() and not (Path.cwd() / "r.jsonl").exists()


@pytest.mark.parametrize(
    ("truth", "expected"),
    [
        ("t,target,tgt_x_m,tgt_y_m,tgt_z_m,tgt_vx_mps,tgt_vy_mps,tgt_vz_mps,seen\n2,a,0,0,0,0,0,0,1\n",
         "row 2, column t: expected the time of one of the plot file's scans, got '2'"),
        ("t,target,tgt_x_m,tgt_y_m,tgt_z_m,tgt_vx_mps,tgt_vy_mps,tgt_vz_mps,seen\n0,a,0,0,0,0,0,0,1\n0,a,1,0,0,0,0,0,1\n",
         "row 3: expected one row a target and scan"),
        ("t,target,tgt_x_m,tgt_y_m,tgt_z_m,tgt_vx_mps,tgt_vy_mps,tgt_vz_mps,seen\n0,a,0,0,0,0,0,0,2\n",
         "row 2, column seen: expected 1 (in coverage) or 0"),
        ("t,target,tgt_x_m,tgt_y_m,tgt_z_m,tgt_vx_mps,tgt_vy_mps,seen\n0,a,0,0,0,0,0,1\n",
         "row 1, column tgt_vz_mps: required column is missing"),
        ("t,target,tgt_x_m,tgt_y_m,tgt_z_m,tgt_vx_mps,tgt_vy_mps,tgt_vz_mps,seen\n0,a b,0,0,0,0,0,0,1\n",
         "row 2, column target: expected a target's name"),
        ("t,target,tgt_x_m,tgt_y_m,tgt_z_m,tgt_vx_mps,tgt_vy_mps,tgt_vz_mps,seen\n0,a,nan,0,0,0,0,0,1\n",
         "row 2, column tgt_x_m: expected a finite number"),
    ],
    ids=["not-a-scan", "twice", "seen", "missing-column", "name", "nan"],
)  # fmt: skip
def test_a_bad_truth_file_is_one_line(tmp_path: Path, truth: str, expected: str) -> None:
    plots = _write(tmp_path / "plots.csv", HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n")
    source = _write(tmp_path / "truth.csv", truth)
    out = tmp_path / "out"
    code, _, stderr = invoke("track", str(plots), "--config", str(CROSSING), "--truth", str(source), "--out", str(out))
    assert code == 2 and stderr.count("\n") == 1 and expected in stderr, stderr
    assert not out.exists()


def test_a_config_of_trackers_alone_and_its_problems(tmp_path: Path) -> None:
    """A file of radar and trackers (no targets) configures the tracking; M > N in it, or
    --truth with a one-target config, is one line."""
    picture = yaml.safe_load(CROSSING.read_text())
    config = {"name": "cdg", "radar": picture["radar"], "trackers": picture["trackers"]}
    plots = _write(tmp_path / "plots.csv", HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n8,1000,10,1,0,0,0\n")
    good = _write(tmp_path / "cdg.yaml", yaml.safe_dump(config))
    code, _stdout, stderr = invoke("track", str(plots), "--config", str(good), "--out", str(tmp_path / "ok"))
    assert code == 0, stderr
    assert json.loads((tmp_path / "ok" / "run.json").read_text())["config"]["name"] == "cdg"
    config["trackers"][0]["confirm"] = {"hits": 5, "scans": 4}
    bad = _write(tmp_path / "bad.yaml", yaml.safe_dump(config))
    code, _, stderr = invoke("track", str(plots), "--config", str(bad), "--out", str(tmp_path / "no"))
    assert code == 2 and "trackers[0].confirm.hits: expected at most confirm.scans = 4" in stderr
    one = SCENARIOS / "s2.yaml"
    code, _, stderr = invoke("track", str(plots), "--config", str(one), "--truth", str(plots), "--out",
                             str(tmp_path / "no"))  # fmt: skip
    assert code == 2 and "expected for --truth: a plot file is tracked with a config of trackers:" in stderr
    assert not (tmp_path / "no").exists()


def test_hostile_plot_and_truth_files_are_one_line(tmp_path: Path) -> None:
    """The plot file and the truth file go through the guarded way in (files/inputs.py): a FIFO
    is refused before it is opened, a binary file at its NUL byte, a file past the CSV limit
    from its size; a plot file whose scans padded to the widest would hold more than
    MAX_PADDED_DETECTIONS is refused before the padding is allocated (one scan of 2000
    detections among 10 001 scans of one: 20 million cells)."""
    import os

    from radar_ekf.files.inputs import LIMITS
    from radar_ekf.sensor.detection_rows import MAX_PADDED_DETECTIONS

    good = _write(tmp_path / "good.csv", HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n")
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(HEADER.encode() + b"0,1000,10,1,0,0\x00,0\n")
    huge = tmp_path / "huge.csv"
    with huge.open("wb") as handle:
        handle.truncate(LIMITS["a CSV file"] + 1)
    wide = tmp_path / "wide.csv"
    wide.write_text(HEADER + "0,1000,10,1,0,0,0\n" * 2000
                    + "".join(f"{4 * (k + 1)},1000,10,1,0,0,0\n" for k in range(10_001)))  # fmt: skip
    assert MAX_PADDED_DETECTIONS < 2000 * 10_002
    cases = [
        ((fifo,), "a FIFO"),
        ((binary,), "NUL byte"),
        ((huge,), "MiB"),
        ((wide,), "padded to the widest"),
        ((good, fifo), "a FIFO"),
        ((good, binary), "NUL byte"),
    ]
    for files, needle in cases:
        out = tmp_path / "out"
        truth = ["--truth", str(files[1])] if len(files) > 1 else []
        code, _, stderr = invoke("track", str(files[0]), "--config", str(CROSSING), "--out", str(out), *truth)
        assert code == 2 and stderr.count("\n") == 1 and needle in stderr, (files, stderr)
        assert not out.exists()


def test_a_track_score_that_could_not_work_is_refused(tmp_path: Path) -> None:
    """logic: score without clutter (every pair would be confirmed: the false-alarm density
    would be the fallback's) and a new-target density that confirms a lone detection are one
    line each, in a plot-track config and in a picture alike."""
    picture = yaml.safe_load(CROSSING.read_text())
    plots = _write(tmp_path / "plots.csv", HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n")
    clear = {"radar": {**picture["radar"], "clutter": None}, "trackers": [{"name": "s", "logic": "score"}]}
    crowded = {"radar": picture["radar"], "trackers": [{"name": "s", "logic": "score",
                                                         "score": {"new_target_density": 1.0}}]}  # fmt: skip
    for config, expected in ((clear, "trackers[0].logic: expected radar.clutter"),
                             (crowded, "trackers[0].score.new_target_density: expected below")):  # fmt: skip
        path = _write(tmp_path / "config.yaml", yaml.safe_dump(config))
        code, _, stderr = invoke("track", str(plots), "--config", str(path), "--out", str(tmp_path / "out"))
        assert code == 2 and stderr.count("\n") == 1 and expected in stderr, stderr
        picture_file = _write(tmp_path / "picture.yaml", yaml.safe_dump({**picture, **config}))
        code, _, stderr = invoke("validate", str(picture_file))
        assert code == 2 and expected in stderr, stderr
    assert not (tmp_path / "out").exists()


def test_a_plot_file_past_the_memory_here_is_one_line(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from radar_ekf.experiments import memory

    monkeypatch.setattr(memory, "memory_available", lambda: (1e4, "a test's limit"))
    plots = _write(tmp_path / "plots.csv", HEADER + "0,1000,10,1,0,0,0\n4,1000,10,1,0,0,0\n")
    code, _, stderr = invoke("track", str(plots), "--config", str(CROSSING), "--out", str(tmp_path / "out"))
    assert code == 2 and stderr.count("\n") == 1 and "expected a plot file whose tracks fit in memory" in stderr
    assert not (tmp_path / "out").exists()


def test_track_lives_are_each_tracks_first_confirmed_and_last_scan(plot_files) -> None:  # type: ignore[no-untyped-def]
    """experiments/plot_tracking.track_lives (vectorised) against a loop over each track id."""
    from radar_ekf.experiments.plot_tracking import track_lives, track_plots
    from radar_ekf.scenario.picture import load_plot_track_config
    from radar_ekf.sensor.plot_files import read_plots

    config = load_plot_track_config(CROSSING)
    tracked = track_plots(config, read_plots(plot_files[1], None), config.trackers[0])
    expected = {}
    for ident in np.unique(tracked.track_id[tracked.track_id >= 0]):
        k, slot = np.nonzero(tracked.track_id == ident)
        confirmed = k[tracked.status[k, slot] == CONFIRMED]
        expected[int(ident)] = (int(k[0]), int(confirmed[0]) if confirmed.size else -1, int(k[-1]))
    assert track_lives(tracked) == expected and len(expected) > 10
