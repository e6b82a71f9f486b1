"""A comparison over recorded flights (target.flights, target.flight drawn per run, a window of
each drawn per run): each run's truth is exactly that of the single-flight scenario it drew, a
hole (past a flight's end) is a scan without truth, measurement or score, the by-draw table
splits the runs by flight, and a bad set of flights is one line, exit 2, nothing written."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.experiments.bound_sums import BoundSums
from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.scenario.loading import load_scenario, scenario_from_data
from tests.conftest import ROOT

FLIGHTS = ROOT / "data" / "flights"
SITES = {
    "toulouse": {"lat_deg": 43.6293, "lon_deg": 1.3638, "alt_m": 200},
    "rega_sg": {"lat_deg": 47.4850, "lon_deg": 9.5608, "alt_m": 420},
}


def invoke(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def flights_data() -> dict:
    """The bundled comparison over flights cut to two flights and 20 minutes: Toulouse's window
    drawn, the helicopter's whole flight (1 186 s, so the last scans are a hole)."""
    data = yaml.safe_load((ROOT / "scenarios" / "flights-compare.yaml").read_text(encoding="utf-8"))
    data["target"] = {
        "flight": {"choice": ["toulouse", "rega_sg"]},
        "flights": {
            "toulouse": {"file": str(FLIGHTS / "toulouse.json.gz"), "start_s": {"uniform": [600, 9000]},
                         "site": dict(SITES["toulouse"])},
            "rega_sg": {"file": str(FLIGHTS / "rega_sg.json.gz"), "start_s": 0, "site": dict(SITES["rega_sg"])},
        },
    }  # fmt: skip
    data["filters"] = data["filters"][:4]  # EKFs and the IMM: enough to see the tables fill
    return data


def write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "flights.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_each_run_flies_the_single_flight_scenario_it_drew() -> None:
    """Run n's truth is the truth of the fixed scenario with run n's flight, window and site:
    the same floats (one smoothing of the whole flight serves every window)."""
    scenario = scenario_from_data(flights_data(), "flights.yaml")
    batch = simulate_batch(scenario, range(12))
    flights = batch.drawn["target.flight"]
    assert {"toulouse", "rega_sg"} <= set(flights)
    for n in range(batch.runs):
        data = flights_data()
        chosen = data["target"]["flights"][flights[n]]
        start = batch.drawn[f"target.flights.{flights[n]}.start_s"][n] if flights[n] == "toulouse" else 0
        data["target"] = {"recording": {**chosen, "start_s": start}}
        fixed = simulate_batch(scenario_from_data(data, "one.yaml"), [n])
        np.testing.assert_array_equal(batch.target_position[n], fixed.target_position[0])
        np.testing.assert_array_equal(batch.z[n], fixed.z[0])  # the same noise: run n's own streams
        np.testing.assert_array_equal(batch.seen[n], fixed.seen[0])


def test_a_hole_has_no_truth_measurement_or_bound() -> None:
    """The helicopter's flight ends at 1 186 s of the 1 200 s window: its last scans are a hole."""
    scenario = scenario_from_data(flights_data(), "flights.yaml")
    batch = simulate_batch(scenario, range(12))
    rega = [n for n, f in enumerate(batch.drawn["target.flight"]) if f == "rega_sg"]
    assert rega
    tail = batch.t > 1186.0
    assert tail.any() and not batch.has_truth[np.ix_(rega, np.flatnonzero(tail))].any()
    assert np.isnan(batch.z[rega][:, tail]).all() and not batch.seen[rega][:, tail].any()
    bounds = BoundSums(scenario, batch.t).chunk(batch)
    position, velocity = bounds["truth"]
    assert np.isnan(position[rega][:, tail]).all() and np.isnan(velocity[rega][:, tail]).all()
    assert np.isfinite(position[rega][:, ~tail][:, -5:]).all()  # up to the hole, a bound


def test_compare_over_flights_reports_each_flight(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    result = invoke("compare", str(write(tmp_path, flights_data())), "--out", str(out), "--runs", "8", "-q")
    assert result.exit_code == 0, result.output
    draws = pd.read_csv(out / "draws.csv")
    toulouse = draws["target.flight"] == "toulouse"
    # A draw a run does not use (the window of a flight it does not fly) is left empty.
    assert draws.loc[toulouse, "target.flights.toulouse.start_s"].notna().all()
    assert draws.loc[~toulouse, "target.flights.toulouse.start_s"].isna().all()
    by_draw = pd.read_csv(out / "by_draw.csv")
    flight_rows = by_draw[by_draw["field"] == "target.flight"]
    assert set(flight_rows["drawn"]) == set(draws["target.flight"])
    starts = by_draw[by_draw["field"] == "target.flights.toulouse.start_s"]
    assert starts.drop_duplicates("group")["runs"].sum() == toulouse.sum()
    compare = (out / "compare.md").read_text(encoding="utf-8")
    assert "a window of one drawn per run" in compare and "runs that fly toulouse" in compare
    table = pd.read_csv(out / "compare.csv")
    ratios = table[table["quantity"] == "position_rmse_over_bound"]["value"]
    assert len(ratios) and np.isfinite(ratios).all()


def test_bad_sets_of_flights_are_one_line(tmp_path: Path) -> None:
    def refused(data: dict, expected: str) -> None:
        out = tmp_path / "never"
        result = invoke("compare", str(write(tmp_path, data)), "--out", str(out), "--runs", "2")
        assert result.exit_code == 2 and expected in result.output, result.output
        assert len(result.output.strip().splitlines()) == 1 and not out.exists()

    data = flights_data()
    data["target"]["flight"] = "vienna"
    refused(data, "target: expected flight to be one of ")
    data = flights_data()
    data["target"]["recording"] = copy.deepcopy(data["target"]["flights"]["rega_sg"])
    refused(data, "expected either recording or flights")
    data = flights_data()
    data["observer"] = {"site": dict(SITES["toulouse"])}
    refused(data, "site: expected one site: observer.site or this one, not both")
    data = flights_data()
    del data["target"]["flights"]["rega_sg"]["site"]
    refused(data, "target.flights.rega_sg.site: required without observer.site")
    data = flights_data()
    data["target"]["flights"]["toulouse"]["start_s"] = {"uniform": [600, 13000]}  # the flight is 12 455 s
    refused(data, "expected less than the flight's length")


def test_the_bundled_comparison_over_flights_loads() -> None:
    scenario = load_scenario(ROOT / "scenarios" / "flights-compare.yaml")
    assert scenario.is_recorded and scenario.is_random
    assert scenario.random_fields[0].dotted == "target.flight"


def test_one_flight_with_its_window_drawn() -> None:
    """A single recording may draw its start too: each run a different part of the flight."""
    data = flights_data()
    data["target"] = {"recording": {**data["target"]["flights"]["toulouse"]}}
    scenario = scenario_from_data(data, "window.yaml")
    assert [f.dotted for f in scenario.random_fields] == ["target.recording.start_s"]
    batch = simulate_batch(scenario, range(3))
    starts = batch.drawn["target.recording.start_s"]
    assert len(set(starts)) == 3 and all(600 <= s <= 9000 for s in starts)
    assert not np.allclose(batch.target_position[0], batch.target_position[1])
