"""A picture of many targets (scenario/picture.py): the bundled crossing.yaml reads, and every
bad input is one problem naming its dotted path."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from radar_ekf.errors import InputError
from radar_ekf.scenario.picture import is_picture, load_picture, picture_from_data
from tests.conftest import SCENARIOS

CROSSING = SCENARIOS / "crossing.yaml"


def crossing_data() -> dict[str, Any]:
    data = yaml.safe_load(CROSSING.read_text(encoding="utf-8"))
    assert isinstance(data, dict)
    return data


def test_the_bundled_picture_reads() -> None:
    picture = load_picture(CROSSING)
    assert is_picture(crossing_data()) and not is_picture({"target": {}})
    assert picture.name == "crossing" and len(picture.targets) == 7
    assert picture.target_names()[:2] == ["east-1", "south-1"]
    assert picture.lives()[4] == (60.0, 540.0) and picture.lives()[6] == (0.0, 450.0)


def problem(change: Any) -> tuple[str, str]:
    data = copy.deepcopy(crossing_data())
    change(data)
    with pytest.raises(InputError) as caught:
        picture_from_data(data, "crossing.yaml")
    return caught.value.path, caught.value.line()


def test_a_life_that_ends_before_it_begins() -> None:
    field, line = problem(lambda d: d["targets"][4].update(appear_s=300, disappear_s=200))
    assert field == "targets[4].disappear_s" and "after appear_s = 300" in line


def test_a_target_that_appears_after_the_run() -> None:
    field, _ = problem(lambda d: d["targets"][0].update(appear_s=600))
    assert field == "targets[0].appear_s"


def test_two_targets_of_one_name() -> None:
    field, _ = problem(lambda d: d["targets"][1].update(name="east-1"))
    assert field == "targets[1].name"


def test_clutter_over_no_bounded_region() -> None:
    field, _ = problem(lambda d: d["radar"]["coverage"].pop("max_range_m"))
    assert field == "radar.coverage.max_range_m"


def test_a_random_field_in_a_picture_reads_and_outside_targets_is_refused() -> None:
    data = crossing_data()
    data["targets"][2]["speed_mps"] = {"uniform": [200, 250]}
    picture = picture_from_data(data, "crossing.yaml")
    assert [f.dotted for f in picture.random_fields] == ["targets[2].speed_mps"]
    assert picture.targets[2].speed_mps == 225.0  # its nominal value, the midpoint
    field, line = problem(lambda d: d["radar"].update(p_detect={"uniform": [0.8, 0.9]}))
    assert field == "radar.p_detect" and "target fields only" in line


def test_a_random_field_whose_range_breaks_a_target() -> None:
    """A disappear time drawn before its target appears at one end of its range: one line
    naming the field and the value that breaks it."""
    field, line = problem(lambda d: d["targets"][4].update(disappear_s={"uniform": [30, 500]}))
    assert field == "targets[4].disappear_s" and "reaches 30" in line and "after appear_s = 60" in line
    field, line = problem(lambda d: d["targets"][5]["maneuvers"][0].update(start_s={"uniform": [100, 700]}))
    assert field == "targets[5].maneuvers[0].start_s" and "reaches 700" in line


def test_a_recorded_target_needs_the_radars_site_and_no_site_of_its_own() -> None:
    field, line = problem(lambda d: d["targets"].append({"recording": {"file": "x.json"}}))
    assert field == "observer.site" and "targets[7].recording" in line
    site = {"lat_deg": 43.6, "lon_deg": 1.36}

    def own_site(d: dict[str, Any]) -> None:
        d["observer"] = {"site": site}
        d["targets"].append({"recording": {"file": "x.json", "site": site}})

    field, _ = problem(own_site)
    assert field == "targets[7].recording.site"


def test_an_unknown_key_and_a_bad_value() -> None:
    assert problem(lambda d: d["targets"][0].update(speeed_mps=3))[0] == "targets[0].speeed_mps"
    assert problem(lambda d: d["radar"]["clutter"].update(per_scan=-1))[0] == "radar.clutter.per_scan"
    assert problem(lambda d: d["radar"]["clutter"].update(per_scan=1999))[0] == "radar.clutter.per_scan"


def test_a_turn_outside_the_run(tmp_path: Path) -> None:
    field, _ = problem(lambda d: d["targets"][5]["maneuvers"][0].update(start_s=700))
    assert field == "targets[5].maneuvers[0].start_s"


def test_a_tracker_confirming_m_of_fewer_scans_and_a_cutoff_at_zero() -> None:
    field, line = problem(lambda d: d.update(trackers=[{"name": "g", "confirm": {"hits": 4, "scans": 3}}]))
    assert field == "trackers[0].confirm.hits" and "at most confirm.scans = 3" in line
    assert problem(lambda d: d.update(compare={"cutoff_m": 0}))[0] == "compare.cutoff_m"
    assert problem(lambda d: d.update(trackers=[{"name": "g"}, {"name": "g"}]))[0] == "trackers[1].name"


IMM = {"models": [{"name": "cv", "sigma_w_mps2": 1.0}, {"name": "ct", "sigma_w_mps2": 1.0, "motion": "ct"}],
       "transition": [[0.95, 0.05], [0.05, 0.95]], "initial_probabilities": [0.8, 0.2]}  # fmt: skip


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        (lambda t: t["imm"]["transition"].pop(), "trackers[0].imm.transition", "2 rows"),
        (lambda t: t["imm"]["transition"][1].__setitem__(0, 0.5), "trackers[0].imm.transition[1]", "summing to 1"),
        (
            lambda t: t["imm"].update(initial_probabilities=[1.0]),
            "trackers[0].imm.initial_probabilities",
            "2 probabilities",
        ),
        (
            lambda t: t["imm"]["models"][0].update(turn_rate_noise_dps2=0.3),
            "trackers[0].imm.models[0].turn_rate_noise_dps2",
            "motion ct",
        ),
        (lambda t: t["imm"]["models"][1].update(name="cv"), "trackers[0].imm.models", "distinct"),
        (lambda t: t.update(motion="ct"), "trackers[0].motion", "without imm"),
        (lambda t: t.update(q_policy="chi2_window"), "trackers[0].q_policy", "without imm"),
        (lambda t: t.update(sigma_w_mps2=3.0), "trackers[0].sigma_w_mps2", "without imm"),
    ],
    ids=["rows", "row-sum", "initial", "ct-key-on-cv", "names", "motion", "q-policy", "sigma-w"],
)
def test_an_imm_per_track_that_cannot_be(change: Any, field: str, words: str) -> None:
    """An IMM tracker's matrices, its models, and the single filter's keys beside it: each
    one problem at its path."""

    def with_imm(data: dict[str, Any]) -> None:
        tracker = {"name": "imm", "imm": copy.deepcopy(IMM)}
        change(tracker)
        data["trackers"] = [tracker]

    path, line = problem(with_imm)
    assert path == field and words in line, line


def test_an_imm_per_track_reads() -> None:
    data = crossing_data()
    data["trackers"] = [{"name": "imm", "imm": IMM, "logic": "score"}]
    entry = picture_from_data(data, "crossing.yaml").trackers[0]
    assert entry.imm is not None and [m.motion for m in entry.imm.models] == ["cv", "ct"]


def test_jpda_keys_and_the_imm_jpda() -> None:
    def tracker(entry: dict[str, Any]) -> Any:
        return lambda d: d.update(trackers=[entry])

    for key, value in (("hit_threshold", 0.5), ("k_best_events", 5)):
        field, line = problem(tracker({"name": "g", key: value}))
        assert field == f"trackers[0].{key}" and "only used with association jpda" in line
    field, line = problem(tracker({"name": "j", "association": "jpda", "k_best_events": 0}))
    assert field == "trackers[0].k_best_events" and "expected >= 1, got 0" in line
    data = crossing_data()
    data["trackers"] = [{"name": "j", "association": "jpda", "hit_threshold": 0.5, "max_joint_events": 100,
                         "k_best_events": 20}, {"name": "ij", "association": "jpda", "imm": IMM}]  # fmt: skip
    entry, imm = picture_from_data(data, "crossing.yaml").trackers
    assert (entry.association, entry.hit_threshold, entry.max_joint_events, entry.k_best_events) == (
        "jpda", 0.5, 100, 20)  # fmt: skip
    assert imm.association == "jpda" and imm.imm is not None


def test_mht_entries_read_with_the_score_logic_and_refuse_what_is_not_built() -> None:
    """An MHT entry's logic is the score unless written, with an EKF or an IMM per hypothesis;
    M of N, a Q policy and the ``mht`` section on another association are each one problem at
    its path."""

    def tracker(entry: dict[str, Any]) -> Any:
        return lambda d: d.update(trackers=[entry])

    data = crossing_data()
    data["trackers"] = [{"name": "m", "association": "mht", "mht": {"n_scan": 2, "max_branches": 5}}]
    entry = picture_from_data(data, "crossing.yaml").trackers[0]
    assert (entry.logic, entry.mht.n_scan, entry.mht.max_branches, entry.mht.k_best) == ("score", 2, 5, 5)
    data["trackers"] = [{"name": "m", "association": "mht", "imm": IMM}]  # an IMM per hypothesis
    assert picture_from_data(data, "crossing.yaml").trackers[0].imm is not None
    cases = [
        ({"name": "m", "association": "mht", "logic": "history"}, "trackers[0].logic", "weighed by their"),
        ({"name": "m", "association": "mht", "q_policy": "chi2_window"}, "trackers[0].q_policy", "not built"),
        ({"name": "g", "mht": {"n_scan": 2}}, "trackers[0].mht", "only used with association mht"),
        ({"name": "m", "association": "mht", "mht": {"n_scan": 0}}, "trackers[0].mht.n_scan", "expected >= 1"),
    ]
    for entry_data, field, words in cases:
        path, line = problem(tracker(entry_data))
        assert path == field and words in line, line
    no_clutter = crossing_data()
    del no_clutter["radar"]["clutter"]
    no_clutter["trackers"] = [{"name": "m", "association": "mht"}]
    with pytest.raises(InputError, match=r"radar\.clutter"):
        picture_from_data(no_clutter, "crossing.yaml")
