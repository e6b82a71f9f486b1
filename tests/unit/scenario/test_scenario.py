"""The scenario schema: the bundled files hold Table 1, and every bad input names its field."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from radar_ekf.errors import InputError
from radar_ekf.scenario.loading import check_scenario_file, load_scenario, scenario_from_data
from radar_ekf.scenario.overrides import apply_overrides, parse_dotted_path
from radar_ekf.scenario.schema import json_schema
from tests.conftest import SCENARIOS, bundled

TABLE_1 = {
    # name: range, bearing, course, course after the turn, speed, elevation, observer speed, course
    "s1": (2000, 0, 135, 235, 300, 0, 25, 90),
    "s2": (3000, 0, 170, 295, 400, 0, 20, 90),
}
TABLE_2 = {
    "s1": (
        {"course_s": 54, "speed_s": 84, "elevation_s": 8, "solution_s": 84},
        {"course_s": 385, "speed_s": 84, "elevation_s": 8, "solution_s": 385},
    ),
    "s2": (
        {"course_s": 67, "speed_s": 43, "elevation_s": 2, "solution_s": 67},
        {"course_s": 460, "speed_s": 43, "elevation_s": 2, "solution_s": 460},
    ),
}


@pytest.mark.parametrize("name", ["s1", "s2"])
def test_bundled_scenarios_hold_table_1(name: str) -> None:
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    rng, bearing, course, final, speed, elevation, obs_speed, obs_course = TABLE_1[name]
    assert sc.name == name
    assert sc.target.initial_range_m == rng and sc.target.initial_bearing_deg == bearing
    assert sc.target.course_deg == course and sc.target.speed_mps == speed
    assert sc.target.initial_elevation_deg == elevation and sc.target.climb_rate_mps == 0
    (turn,) = sc.target.maneuvers
    assert (turn.start_s, turn.final_course_deg, turn.turn_rate_dps) == (300, final, 3)
    assert sc.observer.speed_mps == obs_speed and sc.observer.course_deg == obs_course
    assert (sc.radar.dt_s, sc.radar.sigma_range_m) == (1, 10)
    assert sc.radar.sigma_bearing_deg == sc.radar.sigma_elevation_deg == 0.33
    assert sc.duration_s == 800
    assert sc.detector.window == 5 and sc.detector.alpha == 0.01 and sc.detector.q_factor == 10
    assert (sc.convergence.course_tol_deg, sc.convergence.speed_tol_mps) == (3, 1)
    assert sc.reference is not None
    before, after = TABLE_2[name]
    assert sc.reference.before_maneuver.model_dump() == before
    assert sc.reference.after_maneuver.model_dump() == after


def test_defaults_are_filled_in() -> None:
    data = bundled("s2")
    for key in ("detector", "convergence", "observer", "reference", "name"):
        data.pop(key)
    data["filter"] = {"sigma_w_mps2": 0.1}
    sc = scenario_from_data(data, "x.yaml", default_name="from-stem")
    assert sc.name == "from-stem"
    assert sc.detector.window == 5 and sc.detector.alpha == 0.01 and sc.detector.q_factor == 10
    assert sc.filter.init.method == "two_point"
    assert sc.convergence.elevation_tol_deg == 1.0
    assert sc.observer.speed_mps == 0.0


def problem(data: object) -> InputError:
    with pytest.raises(InputError) as info:
        scenario_from_data(data, "f.yaml")
    return info.value


def test_unknown_key_suggests_the_likely_one() -> None:
    data = bundled("s2")
    data["radar"]["sigma_rnage_m"] = data["radar"].pop("sigma_range_m")
    err = problem(data)
    assert err.path == "radar.sigma_rnage_m"
    assert "did you mean 'sigma_range_m'" in err.message


def test_unknown_key_without_a_close_match_lists_the_keys() -> None:
    data = bundled("s2")
    data["detector"]["colour"] = "red"
    err = problem(data)
    assert err.path == "detector.colour"
    assert "expected one of: enabled, window, alpha, q_factor" in err.message


@pytest.mark.parametrize(
    ("dotted", "value", "expected"),
    [
        ("radar.sigma_range_m", -1.0, "expected > 0"),
        ("radar.dt_s", 0, "expected >= 0.000001"),
        ("target.speed_mps", 0, "expected > 0"),
        ("target.initial_bearing_deg", -200, "expected >= -180"),
        ("target.course_deg", 361, "expected <= 360"),
        ("target.initial_elevation_deg", -90, "expected > -90"),
        ("detector.alpha", 1.0, "expected < 1"),
        ("detector.window", 2.5, "expected a valid integer"),
        ("detector.enabled", "yes", "expected a valid boolean"),
        ("seed", -1, "expected >= 0"),
        ("filter.sigma_w_mps2", float("inf"), "finite"),
    ],
)
def test_values_out_of_range_name_the_field(dotted: str, value: object, expected: str) -> None:
    data = bundled("s2")
    node = data
    *parents, last = dotted.split(".")
    for part in parents:
        node = node[part]
    node[last] = value
    err = problem(data)
    assert err.path == dotted
    assert expected in err.message


def test_manoeuvre_timing_and_turn_rate_checks() -> None:
    data = bundled("s2")
    data["target"]["maneuvers"].append({"start_s": 320, "final_course_deg": 10, "turn_rate_dps": 2})
    err = problem(data)
    assert err.path == "target.maneuvers[1].start_s"
    assert "after the previous turn ends (341.667 s)" in err.message
    data["target"]["maneuvers"][1]["start_s"] = 500
    data["target"]["maneuvers"][1]["turn_rate_dps"] = 0
    err = problem(data)
    assert err.path == "target.maneuvers[1].turn_rate_dps"
    # A speed change alone needs no turn rate.
    data["target"]["maneuvers"][1] = {"start_s": 500, "final_course_deg": 295, "turn_rate_dps": 0, "speed_mps": 300}
    assert scenario_from_data(data, "f.yaml").target.maneuvers[1].speed_mps == 300


def test_assumed_initialisation_needs_its_guesses() -> None:
    data = bundled("s2")
    data["filter"]["init"] = {"method": "assumed", "assumed_speed_mps": 300}
    err = problem(data)
    assert err.path == "filter.init.assumed_course_deg"


def test_too_short_a_run() -> None:
    data = bundled("s2")
    data["duration_s"] = 1.5
    data["target"]["maneuvers"] = []
    err = problem(data)
    assert err.path == "duration_s" and "two samples" in err.message


def test_overrides_set_validate_and_refuse_unknown_paths() -> None:
    data = copy.deepcopy(bundled("s2"))
    apply_overrides(data, ["radar.sigma_range_m=20", "target.maneuvers[0].start_s=250", "detector.enabled=false"], "f")
    sc = scenario_from_data(data, "f")
    assert sc.radar.sigma_range_m == 20 and sc.target.maneuvers[0].start_s == 250 and not sc.detector.enabled
    # A field the file leaves to its default can be set too.
    apply_overrides(data, ["filter.p0_sigma.velocity_mps=[50, 50, 5]"], "f")
    assert data["filter"]["p0_sigma"]["velocity_mps"] == [50, 50, 5]
    with pytest.raises(InputError, match=r"did you mean 'sigma_range_m'"):
        apply_overrides(data, ["radar.sigma_rang_m=3"], "f")
    with pytest.raises(InputError, match=r"no list item \[3\]"):
        apply_overrides(data, ["target.maneuvers[3].start_s=3"], "f")
    with pytest.raises(InputError, match=r"expected path\.to\.key=value"):
        apply_overrides(data, ["radar.dt_s"], "f")


def test_override_values_are_yaml_scalars_never_evaluated() -> None:
    data = copy.deepcopy(bundled("s2"))
    apply_overrides(data, ["description=__import__('os').getcwd()"], "f")
    assert data["description"] == "__import__('os').getcwd()"
    with pytest.raises(InputError, match="cannot parse value"):
        apply_overrides(data, ["radar.dt_s=!!python/object/apply:os.getcwd []"], "f")
    apply_overrides(data, ["radar.dt_s='2'"], "f")
    with pytest.raises(InputError, match="quoted string"):
        scenario_from_data(data, "f")


def test_dotted_paths() -> None:
    assert parse_dotted_path("target.maneuvers[0].start_s") == ["target", "maneuvers", 0, "start_s"]
    assert parse_dotted_path("target.maneuvers.1.start_s") == ["target", "maneuvers", 1, "start_s"]
    with pytest.raises(ValueError, match="bad-key"):
        parse_dotted_path("a.bad-key")


def test_validate_reports_every_problem(tmp_path: Path) -> None:
    path = tmp_path / "many.yaml"
    data = bundled("s2")
    data["radar"]["dt_s"] = -1
    data["target"]["speed_mps"] = "fast"
    path.write_text(json.dumps(data), encoding="utf-8")  # JSON is YAML too
    problems = check_scenario_file(path)
    assert {p.path for p in problems} == {"radar.dt_s", "target.speed_mps"}


def test_non_utf8_and_directory(tmp_path: Path) -> None:
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("description: caf\xe9\n".encode("latin-1"))
    with pytest.raises(InputError, match="not UTF-8"):
        load_scenario(bad)
    with pytest.raises(InputError, match="is a directory"):
        load_scenario(tmp_path)
    with pytest.raises(InputError, match="no such file"):
        load_scenario(tmp_path / "absent.yaml")


def test_json_schema_describes_the_file() -> None:
    schema = json_schema()
    assert schema["title"] == "radar-ekf scenario"
    assert set(schema["required"]) >= {"duration_s", "seed", "target", "radar", "filter"}
    assert "sigma_range_m" in schema["$defs"]["Radar"]["properties"]
    # a target field may be written as a distribution (random_fields.py); the loader's record is not a key
    start = schema["$defs"]["Maneuver"]["properties"]["start_s"]["anyOf"]
    assert start[0]["minimum"] == 0.0 and start[1] == {"$ref": "#/$defs/Distribution"}
    assert "random_fields" not in schema["properties"] and "RandomField" not in schema["$defs"]
    json.dumps(schema)
