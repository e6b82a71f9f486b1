"""Random scenario fields: parsed and checked over their whole range, drawn per run from a
stream of the run's own, and a run's draws and noise independent of the batch it is made in."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

from radar_ekf.errors import InputError
from radar_ekf.experiments import geometry_check
from radar_ekf.experiments.geometry_check import geometry_problems
from radar_ekf.experiments.simulation import maneuver_intervals, realised_scenario, simulate_batch
from radar_ekf.geometry import cartesian_to_polar, wrap_pi
from radar_ekf.scenario.loading import load_scenario, scenario_from_data
from radar_ekf.scenario.overrides import apply_overrides
from radar_ekf.scenario.random_fields import RandomField, draw_values, extract, normal_mass
from radar_ekf.scenario.seeds import run_seed
from tests.conftest import SCENARIOS, bundled

START = "target.maneuvers[0].start_s"


def s2_with_turn(**turn: Any) -> dict[str, Any]:
    """s2's raw data with its turn's keys replaced (``None`` drops a key)."""
    data = copy.deepcopy(bundled("s2"))
    for key, value in turn.items():
        if value is None:
            data["target"]["maneuvers"][0].pop(key, None)
        else:
            data["target"]["maneuvers"][0][key] = value
    return data


def problem(data: dict[str, Any]) -> InputError:
    with pytest.raises(InputError) as caught:
        scenario_from_data(data, "s2.yaml (test)")
    return caught.value


def test_a_fixed_scenario_has_no_random_fields() -> None:
    scenario = load_scenario(SCENARIOS / "s2.yaml")
    assert not scenario.is_random and scenario.random_fields == ()


def test_distributions_are_taken_out_and_the_scenario_holds_their_nominal_values() -> None:
    scenario = load_scenario(SCENARIOS / "s2-random-turn.yaml")
    assert [f.dotted for f in scenario.random_fields] == [
        START,
        "target.maneuvers[0].turn_rate_dps",
        "target.maneuvers[0].course_change_deg",
        "target.maneuvers[0].direction",
    ]
    turn = scenario.target.maneuvers[0]
    # uniform: the midpoint; choice: the first option
    assert (turn.start_s, turn.turn_rate_dps, turn.course_change_deg, turn.direction) == (
        300.0,
        3.5,
        105.0,
        "clockwise",
    )
    # recorded in the scenario's dump (run.json, compare.json, sweep cell digests)
    assert scenario.model_dump(mode="json")["random_fields"][0]["values"] == [200.0, 400.0]


@pytest.mark.parametrize(
    ("value", "where", "message"),
    [
        ({"uniform": [300, 300]}, START, "a fixed value: write it"),
        ({"uniform": [300]}, START, "expected uniform: [lo, hi] (two numbers)"),
        ({"normal": [300, 0]}, START, "expected normal: [mean, sd] with sd > 0"),
        ({"normal": [300, 10]}, START, "its tails leave this field's bounds; add truncate"),
        ({"normal": [300, 10], "truncate": [400, 500]}, START, "keeps at least 1% of the normal"),
        ({"normal": [300, 10], "truncate": [320, 310]}, START, "truncate: [a, b] with a < b"),
        ({"uniform": [200, 400], "truncate": [0, 500]}, START, "truncate is for a normal"),
        ({"uniform": [200, 400], "normal": [300, 10]}, START, "expected one distribution, got uniform and normal"),
        ({"choice": []}, START, "expected choice: [a, b, ...]"),
        ({"choice": [[1, 2]]}, START, "expected numbers or names as the options"),
        ({"uniform": [200, 900]}, START, "U(200, 900) reaches 900: expected a start time inside the run"),
        ({"choice": [100, "late"]}, START, "option late of the choice: expected a valid number"),
    ],
)
def test_bad_distributions_name_the_field(value: dict[str, Any], where: str, message: str) -> None:
    error = problem(s2_with_turn(start_s=value))
    assert error.path == where
    assert message in error.message


def test_a_normal_inside_its_truncation_is_accepted_and_drawn_inside_it() -> None:
    scenario = scenario_from_data(s2_with_turn(start_s={"normal": [300, 50], "truncate": [250, 320]}), "t")
    field = scenario.random_fields[0]
    draws = np.array([field.draw(np.random.default_rng(i)) for i in range(2000)])
    assert draws.min() >= 250 and draws.max() <= 320
    # The truncated normal's mean, against the sample mean within 4 standard errors.
    grid = np.linspace(250, 320, 20001)
    density = np.exp(-0.5 * ((grid - 300) / 50) ** 2)
    mean = float((grid * density).sum() / density.sum())
    assert abs(draws.mean() - mean) < 4 * draws.std(ddof=1) / np.sqrt(draws.size)
    assert normal_mass(0.0, 1.0, -1.959964, 1.959964) == pytest.approx(0.95, abs=1e-6)


def test_random_values_outside_the_target_are_refused() -> None:
    data = copy.deepcopy(bundled("s2"))
    data["filter"]["sigma_w_mps2"] = {"uniform": [0.1, 1]}
    error = problem(data)
    assert (error.path, "for target fields only; filter is shared" in error.message) == ("filter.sigma_w_mps2", True)
    data = copy.deepcopy(bundled("s2"))
    data["random_fields"] = []
    assert problem(data).path == "random_fields"


def test_the_ends_of_the_ranges_are_checked_together() -> None:
    """Each range alone is valid; a late start with a slow, large turn is too (turns may run past
    the end), but a second turn must start after the first ends at every combination of ends."""
    data = s2_with_turn(start_s={"uniform": [200, 300]}, turn_rate_dps={"uniform": [1, 6]})
    data["target"]["maneuvers"].append({"start_s": 410, "final_course_deg": 200, "turn_rate_dps": 3})
    error = problem(data)
    assert error.path == "target.maneuvers[1].start_s"
    assert f"when {START} = 300, target.maneuvers[0].turn_rate_dps = 1 (ends of their ranges)" in error.message


def test_course_change_is_a_signed_turn_of_that_size() -> None:
    """course_change_deg 125 clockwise is s2's turn to 295 deg: the same truth; counterclockwise
    mirrors it; a change needs a direction, and only one of the two keys may be given."""
    fixed = scenario_from_data(bundled("s2"), "t")
    change = scenario_from_data(s2_with_turn(final_course_deg=None, course_change_deg=125, direction="clockwise"), "t")
    a, b = simulate_batch(fixed, [0]), simulate_batch(change, [0])
    np.testing.assert_allclose(b.target_position, a.target_position, rtol=0, atol=1e-8)
    np.testing.assert_allclose(maneuver_intervals(change), maneuver_intervals(fixed), rtol=1e-15)
    left = scenario_from_data(
        s2_with_turn(final_course_deg=None, course_change_deg=125, direction="counterclockwise"), "t"
    )
    velocity = simulate_batch(left, [0]).target_velocity[0, -1]
    assert np.degrees(np.arctan2(velocity[0], velocity[1])) % 360 == pytest.approx((170 - 125) % 360, abs=1e-9)
    assert "no shortest way" in problem(s2_with_turn(final_course_deg=None, course_change_deg=125)).message
    assert "exactly one of" in problem(s2_with_turn(course_change_deg=125, direction="clockwise")).message


def test_overrides_set_a_distribution_or_its_parameters() -> None:
    data = copy.deepcopy(bundled("s2-random-turn"))
    apply_overrides(data, [f"{START}.uniform[1]=350", "target.maneuvers[0].turn_rate_dps={uniform: [2, 3]}"], "t")
    scenario = scenario_from_data(data, "t")
    assert scenario.random_fields[0].values == (200.0, 350.0)
    assert scenario.random_fields[1].values == (2.0, 3.0)
    with pytest.raises(InputError, match=r"expected one of uniform, normal, choice, truncate"):
        apply_overrides(copy.deepcopy(bundled("s2-random-turn")), [f"{START}.unifrom=[1, 2]"], "t")
    bad = copy.deepcopy(bundled("s2-random-turn"))
    apply_overrides(bad, [f"{START}.uniform[0]=-5"], "t")
    assert "reaches -5: expected >= 0" in problem(bad).message


def test_each_run_draws_from_its_own_stream_whatever_the_batch() -> None:
    scenario = load_scenario(SCENARIOS / "s2-random-turn.yaml")
    alone = simulate_batch(scenario, [7])
    among = simulate_batch(scenario, range(3, 10))
    k = 7 - 3
    assert {p: v[0] for p, v in alone.drawn.items()} == {p: v[k] for p, v in among.drawn.items()}
    assert alone.run_maneuvers[0] == among.run_maneuvers[k]
    np.testing.assert_array_equal(alone.z[0], among.z[k])
    # the run's turn is its own: it starts at its drawn time, as its realised scenario says
    realised = realised_scenario(scenario, run_seed(scenario.seed, 7))
    assert alone.run_maneuvers[0] == maneuver_intervals(realised)
    assert alone.run_maneuvers[0][0][0] == alone.drawn[START][0]
    assert len({tuple(m) for m in among.run_maneuvers}) == among.runs


def test_draws_leave_the_measurement_noise_streams_as_they_are() -> None:
    """Run i of the random scenario has the same measurement noise (z - h(truth)) as run i of
    the fixed one: the draws come from a stream no other draw uses."""
    fixed = simulate_batch(load_scenario(SCENARIOS / "s2-compare.yaml"), range(4))
    drawn = simulate_batch(load_scenario(SCENARIOS / "s2-random-turn.yaml"), range(4))

    def noise(batch: Any) -> np.ndarray:
        z = batch.z - cartesian_to_polar(batch.target_position - batch.observer_position)
        z[..., 1] = wrap_pi(z[..., 1])
        return np.asarray(z)

    np.testing.assert_allclose(noise(drawn), noise(fixed), rtol=0, atol=1e-9)
    assert not np.allclose(drawn.target_position, fixed.target_position)


def test_draws_follow_their_distributions() -> None:
    """Over 4000 runs: a uniform's mean within 4 standard errors of (lo + hi) / 2 and all inside;
    each of two options drawn 50 % of the time within 4 binomial standard errors."""
    fields = [
        RandomField(path=("target", "a"), distribution="uniform", values=(1.0, 6.0)),
        RandomField(path=("target", "b"), distribution="choice", values=("clockwise", "counterclockwise")),
    ]
    runs = 4000
    draws = [draw_values(fields, run_seed(2, i)) for i in range(runs)]
    a = np.array([d[("target", "a")] for d in draws])
    assert a.min() >= 1.0 and a.max() <= 6.0
    assert abs(a.mean() - 3.5) < 4 * (5.0 / np.sqrt(12)) / np.sqrt(runs)
    share = np.mean([d[("target", "b")] == "clockwise" for d in draws])
    assert abs(share - 0.5) < 4 * np.sqrt(0.25 / runs)


def test_the_truths_white_noise_cannot_be_random() -> None:
    data = copy.deepcopy(bundled("s2"))
    data["target"]["process_noise_mps2"] = {"uniform": [0, 1]}
    error = problem(data)
    assert (error.path, error.message.startswith("cannot be random")) == ("target.process_noise_mps2", True)


def test_values_that_break_the_file_inside_a_range_are_found_by_the_check_draws() -> None:
    """A shortest turn's length is not monotone in its final course (180 deg is the longest):
    from 170 deg, finals of 345 and 356 give 175 and 174 deg (turns ending by 275 s at 1 deg/s
    from 100 s), 350 gives 180 deg (280 s), past the next turn's start at 279.7 s. The range
    ends pass; the draws made to check the file find it."""
    data = s2_with_turn(start_s=100, turn_rate_dps=1, final_course_deg={"uniform": [345, 356]})
    data["target"]["maneuvers"].append({"start_s": 279.7, "final_course_deg": 90, "turn_rate_dps": 3})
    error = problem(data)
    assert error.path == "target.maneuvers[1].start_s"
    assert "draws made to check the file fail" in error.message


def test_geometry_is_checked_over_the_draws_and_in_every_run() -> None:
    """A stationary radar, a target flying straight at it from one of two ranges: from 3000 m
    it passes through the radar at t = 10 s (refused, with the values named); a run that draws
    such a value despite the checks stops with one line naming the file, the run and its draw."""
    data = copy.deepcopy(bundled("s2"))
    data["observer"]["speed_mps"] = 0
    data["target"].update(course_deg=180, speed_mps=300, maneuvers=[])
    data["target"]["initial_range_m"] = {"choice": [3100, 3000]}
    scenario = scenario_from_data(data, "s2.yaml (test)")
    problems = geometry_problems(scenario)
    assert "expected a track that does not pass through the observer" in problems[0][1]
    assert "when target.initial_range_m = 3000" in problems[0][1]
    with pytest.raises(InputError) as caught:
        simulate_batch(scenario, range(6))
    assert caught.value.source == "s2.yaml (test)"
    assert "(run " in caught.value.message and "drew target.initial_range_m = 3000" in caught.value.message


def test_the_geometry_verdict_is_kept_by_what_it_depends_on_only() -> None:
    """A sweep's cells that change only the radar reuse one verdict; a cell that changes the
    target (here: through the radar) is checked anew."""
    data = copy.deepcopy(bundled("s2"))
    data["observer"]["speed_mps"] = 0
    data["target"].update(course_deg=180, speed_mps=300, maneuvers=[], initial_range_m={"choice": [3100, 3050]})
    geometry_check._geometry_verdicts.clear()
    assert geometry_problems(scenario_from_data(data, "a.yaml")) == []
    noisier = copy.deepcopy(data)
    noisier["radar"]["sigma_range_m"] = 50
    assert geometry_problems(scenario_from_data(noisier, "b.yaml")) == []
    assert len(geometry_check._geometry_verdicts) == 1, "the radar's noise is not part of the key"
    data["target"]["initial_range_m"] = {"choice": [3100, 3000]}
    assert "when target.initial_range_m = 3000" in geometry_problems(scenario_from_data(data, "c.yaml"))[0][1]
    data["observer"]["speed_mps"] = 100  # the observer moves away: the target no longer meets it
    assert geometry_problems(scenario_from_data(data, "d.yaml")) == []
    assert len(geometry_check._geometry_verdicts) == 3


def test_plugin_parameters_are_never_taken_for_distributions() -> None:
    data = {"filters": [{"name": "p", "kind": "plugin", "plugin": "x", "params": {"normal": 3, "choice": [1]}}]}
    fields, problems = extract(data)
    assert (fields, problems) == ([], [])
    assert data["filters"][0]["params"] == {"normal": 3, "choice": [1]}


def test_an_input_error_survives_pickling() -> None:
    """A run's error raised in a worker process (a sweep cell) reaches the CLI whole."""
    import pickle

    error = InputError("s.yaml", START, "expected a start after the previous turn ends (run 3 drew ...)")
    again = pickle.loads(pickle.dumps(error))
    assert (again.source, again.path, again.message, str(again)) == (error.source, error.path, error.message,
                                                                   str(error))  # fmt: skip


def test_overrides_past_a_distributions_value_are_refused() -> None:
    data = copy.deepcopy(bundled("s2-random-turn"))
    with pytest.raises(InputError, match=r"expected nothing after target\.maneuvers\[0\]\.start_s\.uniform\[0\]"):
        apply_overrides(data, [f"{START}.uniform[0].x=1"], "t")
    with pytest.raises(InputError, match=r"expected an index \[i\] after target\.maneuvers\[0\]\.start_s\.uniform"):
        apply_overrides(data, [f"{START}.uniform.x=1"], "t")
