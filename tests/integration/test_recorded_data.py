"""simulate -> CSV -> track: round trips, gaps, uneven sampling, geodetic observers, GPS
error, bad data, and the track report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.experiments.monte_carlo import run_monte_carlo
from radar_ekf.experiments.single import FIXED
from radar_ekf.scenario.schema import Origin
from radar_ekf.sensor.detection_rows import enu_from_geodetic, geodetic_from_enu
from tests.conftest import DATA, SCENARIOS, straight_scenario

STATE = ["est_vx", "est_vy", "est_vz", "est_rx", "est_ry", "est_rz"]
CONFIG = DATA / "track" / "filter.yaml"
ORIGIN = "origin={lat_deg: 52.0, lon_deg: 4.5, alt_m: 100}"


def invoke(*args: str) -> object:
    result = CliRunner().invoke(main, list(args), catch_exceptions=False)
    return result


def simulate_track_run(tmp_path: Path, *sets: str, geodetic: bool = False, config: Path | None = None) -> tuple:
    overrides = [arg for item in sets for arg in ("--set", item)]
    meas = tmp_path / "meas.csv"
    assert invoke("simulate", str(SCENARIOS / "s2.yaml"), "--out", str(meas), "-q", *overrides,
                  *(["--geodetic"] if geodetic else [])).exit_code == 0  # fmt: skip
    assert invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "run"), "-q", *overrides).exit_code == 0
    if config is None:  # a full scenario file as the config, with the same overrides written in
        data = yaml.safe_load((SCENARIOS / "s2.yaml").read_text())
        for item in sets:
            key, _, value = item.partition("=")
            node = data
            *parents, last = key.split(".")
            for part in parents:
                node = node.setdefault(part, {})
            node[last] = yaml.safe_load(value)
        config = tmp_path / "config.yaml"
        config.write_text(yaml.safe_dump(data), encoding="utf-8")
    result = invoke("track", str(meas), "--config", str(config), "--out", str(tmp_path / "track"), "-q")
    assert result.exit_code == 0, result.output
    return meas, pd.read_csv(tmp_path / "run" / "track.csv"), pd.read_csv(tmp_path / "track" / "track.csv")


def test_round_trip_reproduces_run(tmp_path: Path) -> None:
    """Floating point only: the CSV holds every float at full precision; degrees to radians and
    back moves the angles by an ulp."""
    _, run, track = simulate_track_run(tmp_path)
    np.testing.assert_allclose(track[STATE].to_numpy(), run[STATE].to_numpy(), rtol=0, atol=1e-6, equal_nan=True)
    np.testing.assert_array_equal(track["maneuver"].fillna(-1), run["maneuver"].fillna(-1))
    assert "true_course_deg" not in track.columns and "tgt_x" not in track.columns
    assert {"sigma_course_deg", "sigma_speed_mps", "detected"} <= set(track.columns)


def test_gaps_and_jittered_times_round_trip(tmp_path: Path) -> None:
    """10 % of the samples missed and sample times jittered by up to 0.2 s: the filter
    predicts through the gaps with each step's own dt, in `run` and in `track` alike."""
    meas, run, track = simulate_track_run(tmp_path, "radar.p_detect=0.9", "radar.time_jitter_s=0.2")
    table = pd.read_csv(meas)
    missed = table["range_m"].isna()
    assert 0.07 < missed.mean() < 0.13
    assert np.ptp(np.diff(table["t"])) > 0.3, "uneven sampling"
    np.testing.assert_allclose(track[STATE].to_numpy(), run[STATE].to_numpy(), rtol=0, atol=1e-6, equal_nan=True)
    rows = track[track["t"] > 20]
    assert rows.loc[missed[rows.index], "nis"].isna().all(), "a missed detection has no NIS"
    assert rows.loc[missed[rows.index], "est_rx"].notna().all(), "but it has a predicted estimate"
    # The window is the sum of the last L = 5 received NIS values.
    nis = track["nis"].to_numpy()
    for k in rows.index[~missed[rows.index]][:50]:
        received = nis[: k + 1][np.isfinite(nis[: k + 1])]
        assert track["nis_window"][k] == pytest.approx(received[-5:].sum(), rel=1e-12)


def test_blanked_rows_in_a_recorded_file(tmp_path: Path) -> None:
    """Blank every 10th row's measurement cells, as a spreadsheet edit would, and track it."""
    meas = tmp_path / "meas.csv"
    assert invoke("simulate", str(SCENARIOS / "s2.yaml"), "--out", str(meas), "-q").exit_code == 0
    lines = meas.read_text().splitlines()
    for i in range(11, len(lines), 10):
        cells = lines[i].split(",")
        lines[i] = ",".join([cells[0], "", "", "", *cells[4:]])
    meas.write_text("\r\n".join(lines) + "\r\n", encoding="utf-8-sig")  # CRLF and a BOM, as Excel saves
    result = invoke("track", str(meas), "--config", str(CONFIG), "--out", str(tmp_path / "out"))
    assert result.exit_code == 0, result.output
    assert "(721 detections)" in result.stdout
    track = pd.read_csv(tmp_path / "out" / "track.csv")
    assert (track["detected"] == 0).sum() == 80
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "721 detections, 80 missed" in summary and "| Adaptive Q: quiet |" in summary
    assert {"trajectory.png", "speed.png", "course.png", "elevation.png", "detector.png"} <= {
        p.name for p in (tmp_path / "out").iterdir()
    }


def test_fast_engine_tracks_the_same(tmp_path: Path) -> None:
    meas = tmp_path / "meas.csv"
    assert (
        invoke(
            "simulate", str(SCENARIOS / "s2.yaml"), "--out", str(meas), "-q", "--set", "radar.p_detect=0.8"
        ).exit_code
        == 0
    )
    for engine in ("filterpy", "fast"):
        assert invoke("track", str(meas), "--config", str(CONFIG), "--out", str(tmp_path / engine), "-q",
                      "--engine", engine).exit_code == 0  # fmt: skip
    a, b = (pd.read_csv(tmp_path / e / "track.csv") for e in ("filterpy", "fast"))
    np.testing.assert_allclose(a[STATE].to_numpy(), b[STATE].to_numpy(), rtol=0, atol=1e-6, equal_nan=True)


def test_geodetic_frame_round_trip_to_millimetres() -> None:
    origin = Origin(lat_deg=52.0, lon_deg=4.5, alt_m=100.0)
    rng = np.random.default_rng(3)
    enu = rng.uniform([-200e3, -200e3, -500], [200e3, 200e3, 15e3], size=(500, 3))
    geodetic = geodetic_from_enu(enu, origin)
    back = enu_from_geodetic(geodetic[:, 0], geodetic[:, 1], geodetic[:, 2], origin)
    np.testing.assert_allclose(back, enu, rtol=0, atol=1e-3)
    np.testing.assert_allclose(geodetic_from_enu(np.zeros((1, 3)), origin)[0], [52.0, 4.5, 100.0], atol=1e-9)


def test_geodetic_observer_round_trip(tmp_path: Path) -> None:
    """The observer written in WGS-84 and read back through the origin: estimates agree with
    `run` to millimetres (the geodetic conversion's round trip), and the outputs carry latitude,
    longitude and height."""
    _, run, track = simulate_track_run(tmp_path, ORIGIN, geodetic=True)
    np.testing.assert_allclose(track[STATE].to_numpy(), run[STATE].to_numpy(), rtol=0, atol=1e-3, equal_nan=True)
    for table in (run, track):
        assert {"obs_lat_deg", "obs_lon_deg", "obs_alt_m", "est_lat_deg", "est_lon_deg", "est_alt_m"} <= set(table)
    assert {"tgt_lat_deg", "tgt_lon_deg", "tgt_alt_m"} <= set(run)
    assert abs(run["est_lat_deg"].iloc[-1] - run["tgt_lat_deg"].iloc[-1]) < 0.01


def gps_batch(model_sigma: float):  # type: ignore[no-untyped-def]
    scenario = straight_scenario(process_noise_mps2=0.5, sigma_w_mps2=0.5, duration_s=800.0, seed=7, range_m=5000.0)
    scenario = scenario.model_copy(update={
        "detector": scenario.detector.model_copy(update={"enabled": False}),
        "observer": scenario.observer.model_copy(update={"gps_sigma_m": 20.0}),
        "filter": scenario.filter.model_copy(update={"observer_sigma_m": model_sigma}),
    })  # fmt: skip
    steps = run_monte_carlo(scenario, 100, "fast").filters[FIXED].steps
    k = np.flatnonzero(np.isfinite(steps["anees"]))[20::25]
    inside = (steps["anees"][k] >= steps["anees_low"][k]) & (steps["anees"][k] <= steps["anees_high"][k])
    return int(inside.sum()), k.size, float(np.median(steps["anees"][k]))


def test_gps_error_degrades_consistency_and_the_model_restores_it() -> None:
    """A 20 m white GPS error in the observer position the filter is given, at 5 km: ignored,
    the ANEES over 100 runs sits near 10 (n = 6 expected) and outside its 95 % band at almost
    every spaced step; with `filter.observer_sigma_m: 20` (the error carried into R through
    the position Jacobian) it is back inside at >= 27 of 32 steps 25 apart (for a consistent
    filter X ~ Bin(32, 0.95) and P(X <= 26) = 0.005, as in test_monte_carlo)."""
    inside, total, median = gps_batch(0.0)
    assert total == 32 and inside <= 5 and median > 8.0
    inside, total, median = gps_batch(20.0)
    assert inside >= 27 and 5.0 < median < 7.0


def test_track_report_lines(tmp_path: Path) -> None:
    meas = tmp_path / "meas.csv"
    assert invoke("simulate", str(SCENARIOS / "s2.yaml"), "--out", str(meas), "-q", "--set", ORIGIN).exit_code == 0
    config = tmp_path / "cfg.yaml"
    config.write_text(CONFIG.read_text() + "origin: {lat_deg: 52.0, lon_deg: 4.5, alt_m: 100}\n", encoding="utf-8")
    report = tmp_path / "report.jsonl"
    result = invoke("track", str(meas), "--config", str(config), "--out", str(tmp_path / "out"), "-q",
                    "--report", str(report), "--report-every", "10")  # fmt: skip
    assert result.exit_code == 0, result.output
    records = [json.loads(line) for line in report.read_text().splitlines()]
    times = [r["t_s"] for r in records]
    assert times[0] == 2.0 and np.all(np.diff(times) >= 10.0) and len(records) == 80
    keys = {"t_s", "position_m", "position_sigma_m", "velocity_mps", "velocity_sigma_mps", "course_deg",
            "course_sigma_deg", "speed_mps", "speed_sigma_mps", "elevation_deg", "elevation_sigma_deg", "maneuver",
            "lat_deg", "lon_deg", "alt_m"}  # fmt: skip
    assert set(records[0]) == keys
    assert any(r["maneuver"] for r in records)
    run_report = tmp_path / "run.jsonl"
    assert invoke("run", str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "r"), "-q", "--report",
                  str(run_report)).exit_code == 0  # fmt: skip
    assert len(run_report.read_text().splitlines()) == 799  # every update from t = 2 s to 800 s


HEADER = "t,range_m,bearing_deg,elevation_deg,obs_x_m,obs_y_m,obs_z_m\n"
GOOD = "0,3000,0,0,0,0,0\n1,2600,1,0,20,0,0\n2,2200,2,0,40,0,0\n"
BAD_DATA = [
    ("non_monotonic", HEADER + "0,3000,0,0,0,0,0\n2,2600,1,0,20,0,0\n1,2200,2,0,40,0,0\n", "row 4, column t",
     "times must not decrease"),
    ("duplicate_time_observer_moves", HEADER + "0,3000,0,0,0,0,0\n1,2600,1,0,20,0,0\n1,2200,2,0,40,0,0\n",
     "row 4", "expected the observer position (and sigmas) of the scan's first row (row 3, t = 1 s)"),
    ("missed_row_in_a_scan", HEADER + GOOD + "3,1800,2,0,60,0,0\n3,,,,60,0,0\n", "row 6",
     "expected a row without a detection alone at its time"),
    ("bad_target_mark", HEADER.replace("\n", ",target\n") + "0,3000,0,0,0,0,0,2\n", "row 2, column target",
     "expected 1 (the target's detection) or 0, got '2'"),
    ("missing_column", "t,range_m,bearing_deg,obs_x_m,obs_y_m,obs_z_m\n0,3000,0,0,0,0\n", "row 1, column elevation_deg",
     "required column is missing"),
    ("missing_observer", "t,range_m,bearing_deg,elevation_deg\n0,3000,0,0\n", "row 1, column obs_x_m",
     "required column is missing"),
    ("non_numeric", HEADER + "0,3000,0,0,0,0,0\n1,abc,1,0,20,0,0\n", "row 3, column range_m",
     "expected a number, got 'abc'"),
    ("negative_range", HEADER + GOOD + "3,-5,2,0,60,0,0\n", "row 5, column range_m", "expected a range > 0, got -5"),
    ("bearing_out_of_range", HEADER + GOOD + "3,1800,400,0,60,0,0\n", "row 5, column bearing_deg",
     "expected -180 to 360, got 400"),
    ("elevation_out_of_range", HEADER + GOOD + "3,1800,4,95,60,0,0\n", "row 5, column elevation_deg",
     "expected -90 to 90, got 95"),
    ("one_detection", HEADER + "0,3000,0,0,0,0,0\n1,,,,20,0,0\n", "", "expected at least two scans whose target"),
    ("partial_measurement", HEADER + GOOD + "3,1800,,0,60,0,0\n", "row 5, column bearing_deg",
     "or none of them (a missed detection)"),
    ("unknown_column", HEADER.replace("obs_z_m", "obs_zz_m") + GOOD, "row 1, column obs_zz_m",
     "did you mean 'obs_z_m'"),
    ("short_row", HEADER + GOOD + "3,1800,4,0\n", "row 5", "expected 7 fields as in the header, got 4"),
    ("infinite", HEADER + GOOD + "3,inf,4,0,60,0,0\n", "row 5, column range_m", "expected a finite number"),
    ("geodetic_without_origin", "t,range_m,bearing_deg,elevation_deg,obs_lat_deg,obs_lon_deg,obs_alt_m\n"
     "0,3000,0,0,52,4,0\n", "origin", "required for geodetic observer columns"),
    ("empty", "", "row 1", "expected a header row"),
]  # fmt: skip


@pytest.mark.parametrize(("name", "text", "where", "message"), BAD_DATA, ids=[c[0] for c in BAD_DATA])
def test_bad_data_gives_one_line(name: str, text: str, where: str, message: str, tmp_path: Path) -> None:
    meas = tmp_path / f"{name}.csv"
    meas.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["track", str(meas), "--config", str(CONFIG), "--out", str(out)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    source = str(CONFIG) if name == "geodetic_without_origin" else str(meas)
    assert lines[0].startswith(f"error: {source}: {where}"), lines[0]
    assert message in lines[0], lines[0]
    assert not out.exists()


def test_track_config_errors_name_the_config(tmp_path: Path) -> None:
    meas = tmp_path / "m.csv"
    meas.write_text(HEADER + GOOD, encoding="utf-8")
    config = tmp_path / "c.yaml"
    config.write_text(CONFIG.read_text().replace("sigma_w_mps2", "sigma_ww_mps2"), encoding="utf-8")
    result = CliRunner().invoke(main, ["track", str(meas), "--config", str(config)])
    assert result.exit_code == 2
    assert f"error: {config}: filter.sigma_ww_mps2: unknown key (did you mean 'sigma_w_mps2'?)" in result.stderr
