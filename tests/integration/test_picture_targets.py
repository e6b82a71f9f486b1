"""A picture's targets beyond legs and turns: recorded flights (scenario/picture_targets.py)
and fields drawn anew for each run (scenario/picture_draws.py), through ``compare``,
``simulate`` and ``validate``."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.experiments.picture_simulation import checked_truth, simulate_picture
from radar_ekf.scenario.picture import load_picture
from tests.conftest import ROOT, SCENARIOS

TOULOUSE = ROOT / "data" / "flights" / "toulouse.json.gz"
SITE = {"lat_deg": 43.6293, "lon_deg": 1.3638, "alt_m": 200}  # Toulouse-Blagnac (scenarios/flight-toulouse.yaml)


def radar(max_range_m: float, per_scan: float, max_elevation_deg: float) -> dict[str, Any]:
    """A surveillance radar of a 4 s scan, P_D 0.9, its range and clutter as given."""
    return {"dt_s": 4, "sigma_range_m": 50, "sigma_bearing_deg": 0.1, "sigma_elevation_deg": 0.3, "p_detect": 0.9,
            "coverage": {"max_range_m": max_range_m, "min_elevation_deg": 0.5},
            "clutter": {"per_scan": per_scan, "max_elevation_deg": max_elevation_deg}}  # fmt: skip


def written(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def recorded_picture(folder: Path) -> Path:
    """Two windows of the Toulouse calibration flight (the second from 100 s) and one planned
    aircraft, from the airport's radar, the flight file beside the picture (a relative path)."""
    shutil.copy(TOULOUSE, folder / "toulouse.json.gz")
    data: dict[str, Any] = {
        "schema_version": 1, "name": "toulouse-pair", "duration_s": 400, "seed": 3,
        "targets": [
            {"name": "early", "recording": {"file": "toulouse.json.gz", "start_s": 1200}},
            {"name": "late", "recording": {"file": "toulouse.json.gz", "start_s": 6000}, "appear_s": 100},
            {"name": "planned", "initial_range_m": 30000, "initial_bearing_deg": 45, "initial_elevation_deg": 5,
             "course_deg": 270, "speed_mps": 200},
        ],
        "observer": {"site": SITE},
        "radar": radar(150_000, 10, 20),
        "trackers": [{"name": "gnn"}, {"name": "true-association", "association": "truth"}],
    }  # fmt: skip
    return written(folder / "pair.yaml", data)


def test_a_recorded_target_flies_its_smoothed_flight(tmp_path: Path) -> None:
    """Each recorded target is its flight's smoothed truth at the scans, in the radar's frame
    (the single-target scenario's truth of the same window, to the bit), alive from its
    appear time; the planned one as any planned target."""
    from radar_ekf.experiments.simulation import noise_free_truth
    from radar_ekf.scenario.loading import load_scenario

    picture = load_picture(recorded_picture(tmp_path))
    truth = checked_truth(picture, "pair.yaml")
    single = tmp_path / "single.yaml"
    scenario = yaml.safe_load((SCENARIOS / "flight-toulouse.yaml").read_text(encoding="utf-8"))
    scenario.update(duration_s=400, seed=3)
    scenario["target"]["recording"].update(file=str(TOULOUSE), start_s=1200)
    scenario["radar"]["dt_s"] = 4  # the picture's scans
    single.write_text(yaml.safe_dump(scenario), encoding="utf-8")
    alone = load_scenario(single)
    position, velocity, _ = noise_free_truth(alone, truth.t)
    np.testing.assert_array_equal(truth.target_position[:, 0], position)
    np.testing.assert_array_equal(truth.target_velocity[:, 0], velocity)
    assert not truth.alive[truth.t < 100, 1].any() and truth.alive[truth.t >= 100, 1].all()
    assert truth.seen.any(axis=0).all()


def test_compare_and_simulate_of_recorded_targets(tmp_path: Path) -> None:
    path = recorded_picture(tmp_path)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["compare", str(path), "--runs", "3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "compare.csv")
    assert set(table["target"]) - {"all"} == {"early", "late", "planned"}
    held = table[(table["quantity"] == "completeness") & (table["tracker"] == "gnn")].set_index("target")["value"]
    assert (held > 0.8).all(), held  # a regression on three seeds, not a rate (benchmarks/ measure rates)
    result = CliRunner().invoke(main, ["simulate", str(path), "--out", str(tmp_path / "plots.csv"),
                                       "--truth", str(tmp_path / "truth.csv")])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert set(pd.read_csv(tmp_path / "truth.csv")["target"]) == {"early", "late", "planned"}


def drawn_picture(change: Any = None) -> Any:
    """crossing.yaml with the turner's turn rate and east-1's speed drawn for each run."""
    from radar_ekf.scenario.picture import picture_from_data

    data = yaml.safe_load((SCENARIOS / "crossing.yaml").read_text(encoding="utf-8"))
    data["targets"][5]["maneuvers"][0]["turn_rate_dps"] = {"uniform": [1.5, 4.5]}
    data["targets"][0]["speed_mps"] = {"normal": [230, 10], "truncate": [200, 260]}
    if change is not None:
        change(data)
    return picture_from_data(data, "drawn.yaml")


def test_each_run_flies_its_own_draws_whatever_the_batch() -> None:
    """Runs differ in the drawn targets only, and run i's truth and scans are the same simulated
    alone or with others (its draws come from its own seed)."""
    picture = drawn_picture()
    truth = checked_truth(picture, "drawn.yaml")
    batch = simulate_picture(picture, truth, [0, 1, 2])
    speeds = [np.linalg.norm(batch.run_truth(r).target_velocity[0, 0]) for r in range(3)]
    assert len(set(speeds)) == 3 and all(200 <= s <= 260 for s in speeds)
    for n in (1, 2, 3, 4, 6):  # the fixed targets
        np.testing.assert_array_equal(batch.run_truth(1).target_position[:, n], truth.target_position[:, n])
    alone = simulate_picture(picture, truth, [2])
    np.testing.assert_array_equal(alone.run_truth(0).target_position, batch.run_truth(2).target_position)
    np.testing.assert_array_equal(alone.scans[0], batch.scans[2, :, : alone.scans.shape[2]])


def test_a_drawn_picture_compares_the_same_whatever_the_chunking(tmp_path: Path) -> None:
    from radar_ekf.experiments.picture_compare import run_picture_compare
    from radar_ekf.reports.picture import picture_table

    picture = drawn_picture()
    truth = checked_truth(picture, "drawn.yaml")
    whole = picture_table(run_picture_compare(picture, truth, runs=4))
    chunked = picture_table(run_picture_compare(picture, truth, runs=4, chunk_runs=1))
    pd.testing.assert_frame_equal(whole, chunked)
    ratios = whole[whole["quantity"].str.endswith("_rmse_over_bound")]["value"]
    assert np.isfinite(ratios).all() and (ratios > 0).all()


def test_a_draw_that_hides_a_target_is_one_line() -> None:
    """A drawn appear time inside the run (the schema's check passes it) that puts a target's
    life after its last scan in coverage: found at the ends of the ranges when the file is
    checked, and, for a run that draws it, when the run is made."""
    from radar_ekf.errors import InputError
    from radar_ekf.experiments.picture_simulation import picture_truth

    def late(data: dict[str, Any]) -> None:  # passer is in the picture until it leaves at 450 s
        data["targets"][6]["appear_s"] = {"choice": [0, 449.5]}

    picture = drawn_picture(late)
    with pytest.raises(InputError) as caught:
        checked_truth(picture, "drawn.yaml")
    assert caught.value.path == "targets[6]" and "targets[6].appear_s = 449.5" in caught.value.line()
    assert "ends of their ranges" in caught.value.line()
    with pytest.raises(InputError) as caught:
        simulate_picture(picture, picture_truth(picture), range(20))  # runs drawing 449.5 among them
    assert caught.value.path == "targets[6]" and "drew" in caught.value.line()
    assert "targets[6].appear_s = 449.5" in caught.value.line()


def air_picture_file(folder: Path, **air: Any) -> Path:
    """A picture of the three-aircraft collection of tests/unit/truth/test_air_picture.py, from
    a radar 10 km from them, the collection beside the file."""
    from tests.unit.truth.test_air_picture import write_collection

    write_collection(folder / "few.json.gz")
    data: dict[str, Any] = {
        "schema_version": 1, "name": "few", "duration_s": 70, "seed": 5,
        "air_picture": {"file": "few.json.gz", **air},
        "observer": {"site": {"lat_deg": 48.95, "lon_deg": 2.45, "alt_m": 100}},
        "radar": radar(60_000, 2, 30),
        "trackers": [{"name": "gnn"}, {"name": "jpda", "association": "jpda"}],
    }  # fmt: skip
    return written(folder / "few.yaml", data)


def test_an_air_picture_makes_every_airborne_aircraft_a_target(tmp_path: Path) -> None:
    """The taxiing aircraft is in no scan, the one with a transmission error flies its kept
    reports; compare and simulate name them by icao24."""
    path = air_picture_file(tmp_path)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["compare", str(path), "--runs", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "compare.csv")
    assert set(table["target"]) - {"all"} == {"aaaaaa", "cccccc"}
    assert np.isfinite(table["value"].dropna()).all()
    result = CliRunner().invoke(main, ["simulate", str(path), "--out", str(tmp_path / "p.csv"), "--truth",
                                       str(tmp_path / "t.csv")])  # fmt: skip
    assert result.exit_code == 0, result.output
    truth = pd.read_csv(tmp_path / "t.csv")
    assert set(truth["target"]) == {"aaaaaa", "cccccc"}
    assert truth["tgt_z_m"].max() < 8000 * 0.3048  # the 100 000 ft report left out, not smoothed through


@pytest.mark.parametrize(
    ("change", "where"),
    [
        (lambda d: d["air_picture"].update(file="missing.json.gz"), "missing.json.gz"),
        (lambda d: d.pop("observer"), "observer.site"),
        (lambda d: d["air_picture"].update(start_s=-1), "air_picture.start_s"),
        (lambda d: d["air_picture"].update(start_s=100_000), "air_picture: expected an aircraft the radar sees"),
    ],
    ids=["no-file", "no-site", "negative-start", "empty-window"],
)
def test_a_bad_air_picture_is_one_line_and_writes_nothing(tmp_path: Path, change: Any, where: str) -> None:
    path = air_picture_file(tmp_path)
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    change(data)
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["compare", str(path), "--runs", "1", "--out", str(out)])
    assert result.exit_code == 2 and where in result.stderr and result.stderr.count("\n") == 1, result.stderr
    assert not out.exists()


def test_an_address_that_is_no_name_still_names_its_aircraft() -> None:
    """OpenSky writes a non-ICAO (TIS-B) address as ~3c6444: a target name all the same."""
    from radar_ekf.experiments.picture_simulation import aircraft_name

    assert aircraft_name("3c6444") == "3c6444"
    assert aircraft_name("~3c6444") == "tisb-3c6444" and aircraft_name("#!") == "ac-unknown"


def test_an_air_picture_of_more_aircraft_than_a_picture_holds_is_one_line(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The aircraft count is checked against the picture's limit (here lowered to 1)."""
    from radar_ekf.experiments import picture_simulation

    monkeypatch.setattr(picture_simulation, "MAX_TARGETS", 1)
    path = air_picture_file(tmp_path)
    result = CliRunner().invoke(main, ["compare", str(path), "--runs", "1", "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "expected at most 1 targets in a picture, got 2" in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()
