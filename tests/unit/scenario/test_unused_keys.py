"""Keys that do nothing are refused (scenario/unused_keys.py): a setting that the method or the
section beside it does not use names its path in one line; and every error's path reads as the
user wrote it, without pydantic's union tags (scenario/error_paths.py)."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.errors import InputError
from radar_ekf.experiments.sweep_plan import SweepFile
from radar_ekf.scenario.loading import load_track_config, scenario_from_data, validate_data
from radar_ekf.scenario.problems import validated_mapping
from radar_ekf.scenario.study import Study
from tests.conftest import ROOT, SCENARIOS, bundled

NN = 1  # s2-clutter.yaml's filters[1], nn-chi2: association {method: nn}
IMM = 6  # its filters[6], imm-pda: association {method: pda, gate_probability: 0.9999}
TRACK_CONFIG = {
    "radar": {"sigma_range_m": 10, "sigma_bearing_deg": 0.33, "sigma_elevation_deg": 0.33},
    "filter": {"sigma_w_mps2": 20},
}


def clutter(**association: Any) -> dict[str, Any]:
    """s2-clutter's raw data with ``association`` keys added to its nearest-neighbour entry."""
    data = copy.deepcopy(bundled("s2-clutter"))
    data["filters"][NN]["association"].update(association)
    return data


def problem(data: dict[str, Any]) -> InputError:
    with pytest.raises(InputError) as caught:
        scenario_from_data(data, "f.yaml")
    return caught.value


def track_problem(config: dict[str, Any], tmp_path: Path) -> InputError:
    path = tmp_path / "config.yaml"
    path.write_text(json.dumps(config), encoding="utf-8")
    with pytest.raises(InputError) as caught:
        load_track_config(path)
    return caught.value


# ----------------------------------------------------------------------------- keys that do nothing


@pytest.mark.parametrize("density", [1.883, 0.0, "estimated"])
def test_density_on_nearest_neighbour_is_refused(density: float | str) -> None:
    err = problem(clutter(clutter_density=density))
    assert err.path == f"filters[{NN}].association.clutter_density"
    assert err.message == "only used with method pda (this association's is nn)"


def test_detection_probability_on_nearest_neighbour_is_refused() -> None:
    err = problem(clutter(p_detect=0.9))
    assert err.path == f"filters[{NN}].association.p_detect"
    assert "only used with method pda" in err.message


def test_pda_keys_on_an_imm_nearest_neighbour_are_refused() -> None:
    data = copy.deepcopy(bundled("s2-clutter"))
    data["filters"][IMM]["association"] = {"method": "nn", "p_detect": 0.9, "clutter_density": "estimated"}
    errors, scenario = validate_data(data, "f.yaml")
    assert scenario is None
    assert [e.path for e in errors] == [f"filters[{IMM}].association.p_detect",
                                        f"filters[{IMM}].association.clutter_density"]  # fmt: skip


def test_pda_keys_on_pda_and_the_gate_on_nearest_neighbour_are_kept() -> None:
    data = clutter(gate_probability=0.999)
    data["filters"][IMM]["association"].update(p_detect=0.9, clutter_density="estimated")
    scenario = scenario_from_data(data, "f.yaml")
    assert scenario.filters is not None
    assert scenario.filters[IMM].association.clutter_density == "estimated"  # type: ignore[union-attr]


def test_pda_keys_on_a_nearest_neighbour_track_config_are_refused(tmp_path: Path) -> None:
    err = track_problem({**TRACK_CONFIG, "association": {"method": "nn", "clutter_density": 2.0}}, tmp_path)
    assert (err.path, err.message) == ("association.clutter_density",
                                       "only used with method pda (this association's is nn)")  # fmt: skip


def test_sample_time_in_a_track_config_is_refused(tmp_path: Path) -> None:
    config = copy.deepcopy(TRACK_CONFIG)
    config["radar"]["dt_s"] = 1.0
    err = track_problem(config, tmp_path)
    assert err.path == "radar.dt_s" and "the times come from the measurement file" in err.message


def test_track_loss_is_read_with_or_without_clutter() -> None:
    """compare measures loss and divergence in every scenario, so ``track_loss`` is used in every one."""
    data = copy.deepcopy(bundled("s2"))
    data["track_loss"] = {"sigmas": 10, "scans": 4, "max_speed_mps": 600}
    assert scenario_from_data(data, "f.yaml").track_loss.scans == 4
    data["radar"]["clutter"] = {"per_gate": 0.1}
    assert scenario_from_data(data, "f.yaml").track_loss.max_speed_mps == 600


def test_the_turn_rate_bounds_are_refused_on_a_cv_entry() -> None:
    data = copy.deepcopy(bundled("s2-compare"))
    entry = next(e for e in data["filters"] if e.get("motion", "cv") == "cv" and e["kind"] == "ekf")
    entry["max_turn_rate_dps"] = 4
    err = problem(data)
    assert err.path.endswith(".max_turn_rate_dps") and "only used with motion ct" in err.message


def test_a_restart_needs_the_speed_bound_and_no_association() -> None:
    """restart_after_s takes its velocity prior from max_speed_mps, and needs the target's own
    detection: without the bound, or with an association, it is refused at its path."""
    data = copy.deepcopy(bundled("s2-compare"))
    data["filters"][0]["restart_after_s"] = 30
    err = problem(data)
    assert err.path == "filters[0].restart_after_s" and "needs max_speed_mps" in err.message
    data["filters"][0]["max_speed_mps"] = 500
    assert scenario_from_data(data, "f.yaml").filters is not None
    every_scan = copy.deepcopy(data)
    every_scan["filters"][0]["restart_after_s"] = every_scan["radar"]["dt_s"]  # every detection would restart
    err = problem(every_scan)
    assert err.path == "filters[0].restart_after_s" and "scan period" in err.message
    climb = copy.deepcopy(data)
    climb["filters"][0]["max_climb_rate_mps"] = 500  # its row the speed's
    err = problem(climb)
    assert err.path == "filters[0].max_climb_rate_mps" and "less than max_speed_mps" in err.message
    held = copy.deepcopy(bundled("s2-clutter"))
    held["filters"][NN].update(restart_after_s=30, max_speed_mps=500)
    err = problem(held)
    assert err.path == f"filters[{NN}].restart_after_s" and "association" in err.message


def test_an_unused_key_is_one_line_and_exit_2_from_validate(tmp_path: Path) -> None:
    path = tmp_path / "nn.yaml"
    path.write_text(json.dumps(clutter(p_detect=0.9)), encoding="utf-8")
    result = CliRunner().invoke(main, ["validate", str(path)])
    assert result.exit_code == 2
    assert result.stderr.strip().splitlines() == [
        f"error: {path}: filters[{NN}].association.p_detect: only used with method pda (this association's is nn)"
    ]


# ----------------------------------------------------------------------------- error paths as written


def at(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    """A copy of ``data`` with ``value`` at ``dotted`` (``filters[1].association.method``)."""
    out = copy.deepcopy(data)
    parts: list[str | int] = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", dotted)]
    node: Any = out
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value
    return out


def flights() -> dict[str, Any]:
    with open(SCENARIOS / "flights-compare.yaml", encoding="utf-8") as handle:
        return dict(yaml.safe_load(handle))


def recorded() -> dict[str, Any]:
    with open(SCENARIOS / "flight-toulouse.yaml", encoding="utf-8") as handle:
        return dict(yaml.safe_load(handle))


PLUGIN = {"name": "p", "kind": "plugin", "plugin": "singer"}
INVALID = {
    "ekf entry's motion": (lambda: at(bundled("s2-clutter"), "filters[5].motion", "singer")),
    "ekf entry's alpha quoted": (lambda: at(bundled("s2-clutter"), "filters[0].alpha", "0.01")),
    "imm model's sigma": (lambda: at(bundled("s2-clutter"), "filters[6].models[1].sigma_w_mps2", -1)),
    "ukf entry's sigma points": (lambda: at(bundled("s2-compare"), "filters[6].sigma_points", {"alpha": "x"})),
    "plugin parameter, a list": (lambda: at(bundled("s2"), "filters", [{**PLUGIN, "params": {"float": [1]}}])),
    "plugin parameter, nan": (lambda: at(bundled("s2"), "filters", [{**PLUGIN, "params": {"q": float("nan")}}])),
    "entry not a mapping": (lambda: at(bundled("s2-clutter"), "filters[2]", "nn-wide")),
    "association method": (lambda: at(bundled("s2-clutter"), "filters[1].association.method", "jpda")),
    "assumed density, a name": (lambda: at(bundled("s2-clutter"), "filters[3].association.clutter_density", "est")),
    "assumed density, negative": (lambda: at(bundled("s2-clutter"), "filters[3].association.clutter_density", -1)),
    "assumed density, a list": (lambda: at(bundled("s2-clutter"), "filters[6].association.clutter_density", [1])),
    "association's unknown key": (lambda: at(bundled("s2-clutter"), "filters[4].association.gate", 0.9)),
    "clutter, both forms": (lambda: at(bundled("s2-clutter"), "radar.clutter.density_per_m_rad2", 1.0)),
    "clutter, neither form": (lambda: at(bundled("s2-clutter"), "radar.clutter", {"cell_sigmas": [40, 12, 12]})),
    "clutter per gate, quoted": (lambda: at(bundled("s2-clutter"), "radar.clutter.per_gate", "0.1")),
    "clutter cells": (lambda: at(bundled("s2-clutter"), "radar.clutter.cell_sigmas", [1, 12])),
    "random uniform out of bounds": (lambda: at(bundled("s2"), "target.speed_mps", {"uniform": [1e6, 2e6]})),
    "random choice of a name": (lambda: at(bundled("s2"), "target.maneuvers[0].direction", {"choice": ["left"]})),
    "random normal's truncation": (
        lambda: at(bundled("s2"), "target.course_deg", {"normal": [170, 5], "truncate": [-500, 200]})
    ),
    "random flight start": (lambda: at(flights(), "target.flights.vienna.start_s", {"uniform": [-10, 20]})),
    "recording's format": (lambda: at(recorded(), "target.recording.format", "kml")),
    "recording's unknown key": (lambda: at(recorded(), "target.recording.colour", "red")),
    "recording's thresholds": (lambda: at(recorded(), "target.recording.maneuvers", {"turn_rate_dps": "1"})),
    "recording and legs together": (lambda: at(recorded(), "target.speed_mps", 400)),
    "flight's site": (lambda: at(flights(), "target.flights.toulouse.site", {"lat_deg": 91, "lon_deg": 0})),
    "flight named by a number": (lambda: at(flights(), "target.flights", {1: {"file": "a.csv"}})),
    "coverage": (lambda: at(recorded(), "radar.coverage.max_range_m", "far")),
    "target not a mapping": (lambda: at(bundled("s2"), "target", 3000)),
}


def assert_as_written(path: str) -> None:
    """No component of ``path`` (list indices left out) is a validator's tag or a class name."""
    for component in re.sub(r"\[\d+\]", "", path).split("."):
        for tag in ("[", "]", "-float", "literal", "function-", "union"):
            assert tag not in component, f"{path!r}: {tag!r} in {component!r}"
        assert re.search(r"[A-Z]", component) is None, f"{path!r}: a class name in {component!r}"


def assert_in_file(data: dict[str, Any], path: str) -> None:
    """``path`` leads to a value of the file as written, or to a key missing from one of its mappings."""
    parts: list[str | int] = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", path)]
    node: Any = data
    for part in parts[:-1]:
        node = node[part]
    assert isinstance(node, dict) or (isinstance(node, list) and isinstance(parts[-1], int)), path


@pytest.mark.parametrize("case", INVALID)
def test_error_paths_hold_no_validator_tags(case: str) -> None:
    data = INVALID[case]()
    errors, scenario = validate_data(data, "f.yaml")
    assert scenario is None and errors, f"{case}: accepted"
    for err in errors:
        assert_as_written(err.path)
        assert_in_file(data, err.path)
    assert len({e.path for e in errors}) == len(errors), [e.line() for e in errors]  # one line a key


def test_a_scalar_union_is_one_error_at_its_key() -> None:
    errors, _ = validate_data(at(bundled("s2-clutter"), "filters[3].association.clutter_density", "1.0"), "f.yaml")
    assert [(e.path, e.message) for e in errors] == [(
        "filters[3].association.clutter_density",
        "expected a number >= 0 or 'estimated' (a quoted string: remove the quotes), got '1.0'",
    )]  # fmt: skip
    errors, _ = validate_data(at(bundled("s2-clutter"), "filters[3].association.clutter_density", -1.0), "f.yaml")
    assert [(e.path, e.message) for e in errors] == [
        ("filters[3].association.clutter_density", "expected >= 0, got -1.0")
    ]


def test_a_key_of_the_other_target_kind_is_hinted_from_the_kind_written() -> None:
    errors, _ = validate_data(at(recorded(), "target.speed_mps", 400), "f.yaml")
    assert [(e.path, e.message) for e in errors] == [
        ("target.speed_mps", "unknown key for a recorded target (one with recording or flights); "
         "expected one of: recording, flights, flight")
    ]  # fmt: skip


def test_a_study_objective_error_is_the_one_of_the_kind_written() -> None:
    with open(ROOT / "studies" / "s2-imm-cv-ct.yaml", encoding="utf-8") as handle:
        study = yaml.safe_load(handle)
    cases = [
        ({"quantity": "position_rmse", "phase": "durin"}, "objective.phase", "expected 'before', 'during' or 'after'"),
        (["worst_ratio", {"quantity": "rmse", "phase": "after"}], "objective[1].quantity", "expected 'position_rmse'"),
        ("worst", "objective", "expected 'worst_ratio', 'anees' or 'reference', got 'worst'"),
    ]
    for objective, path, message in cases:
        with pytest.raises(InputError) as caught:
            validated_mapping({**study, "objective": objective}, "study.yaml", Study, "study")
        assert caught.value.path == path and caught.value.message.startswith(message), caught.value.line()
    space = {"models[1].sigma_w_mps2": {"choice": [[1]]}}
    with pytest.raises(InputError) as caught:
        validated_mapping({**study, "space": space}, "study.yaml", Study, "study")
    # a user's own key keeps its brackets; no member takes a list: each one's expectation
    assert caught.value.path == "space.models[1].sigma_w_mps2.choice[0]"
    assert caught.value.message == "expected a number, or a string, got [1]"


def test_a_sweep_value_of_no_kind_names_every_kind() -> None:
    with open(SCENARIOS / "s2-clutter-sweep.yaml", encoding="utf-8") as handle:
        sweep = yaml.safe_load(handle)
    with pytest.raises(InputError) as caught:
        validated_mapping({**sweep, "grid": {"radar.dt_s": [[1]]}}, "sweep.yaml", SweepFile, "sweep")
    assert caught.value.path == "grid.radar.dt_s[0]"
    assert caught.value.message == "expected a boolean, or an integer, or a number, or a string, got [1]"


def test_a_fixed_turn_needs_its_rate_and_takes_no_ct_keys() -> None:
    data = copy.deepcopy(bundled("s2-compare"))
    imm = next(e for e in data["filters"] if e["kind"] == "imm")
    imm["models"][-1] = {"name": "right", "sigma_w_mps2": 1, "motion": "fixed_turn"}
    err = problem(data)
    assert err.path.endswith("models[1].turn_rate_dps") and "expected the turn's rate" in err.message
    imm["models"][-1]["turn_rate_dps"] = 3
    imm["models"][-1]["turn_rate_noise_dps2"] = 0.3
    err = problem(data)
    assert err.path.endswith("models[1].turn_rate_noise_dps2") and "only used with motion ct" in err.message
    del imm["models"][-1]["turn_rate_noise_dps2"]
    imm["models"][0]["turn_rate_dps"] = 3
    err = problem(data)
    assert err.path.endswith("models[0].turn_rate_dps") and "only used with motion fixed_turn" in err.message
