"""Runs grouped by what they drew (reports/by_draw.py): groups of nearly equal size in order of
the drawn value, one per option of a choice, never one of fewer than 20 runs unless all are."""

from __future__ import annotations

import itertools
import math
import typing
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from radar_ekf.reports import by_draw
from radar_ekf.reports.by_draw import MIN_RUNS_PER_GROUP, draw_groups, pooled_with_influence, standard_error
from radar_ekf.scenario.random_fields import RandomField

RATE = RandomField(path=("target", "maneuvers", 0, "turn_rate_dps"), distribution="uniform", values=(1.0, 6.0))


def test_a_range_is_split_into_ordered_groups_of_nearly_equal_size() -> None:
    values = pd.Series(np.random.default_rng(1).uniform(1, 6, size=103))
    groups = draw_groups(RATE, values)
    assert [g[3].size for g in groups] == [21, 21, 21, 20, 20]  # numpy.array_split's sizes
    members = np.concatenate([g[3] for g in groups])
    assert sorted(members.tolist()) == list(range(103)), "every run in exactly one group"
    for (_, low, high, runs), (_, next_low, _, _) in itertools.pairwise(groups):
        assert high <= next_low and values[runs].min() == low and values[runs].max() == high
    assert groups[0][0] == f"{values.min():.3g} to {groups[0][2]:.3g}"


def test_few_runs_make_one_group_and_ties_keep_run_order() -> None:
    values = pd.Series([2.0] * (2 * MIN_RUNS_PER_GROUP - 1))
    groups = draw_groups(RATE, values)
    assert len(groups) == 1 and groups[0][3].tolist() == list(range(values.size))
    assert groups[0][0] == "2 to 2"


def test_a_choice_groups_by_option_in_the_files_order_leaving_out_options_never_drawn() -> None:
    direction = RandomField(path=("target", "maneuvers", 0, "direction"), distribution="choice",
                            values=("counterclockwise", "clockwise", "shortest"))  # fmt: skip
    drawn = pd.Series(["clockwise", "counterclockwise", "clockwise"])
    groups = draw_groups(direction, drawn)
    assert [(g[0], g[3].tolist()) for g in groups] == [("counterclockwise", [1]), ("clockwise", [0, 2])]
    assert all(np.isnan(g[1]) and np.isnan(g[2]) for g in groups)
    speeds = RandomField(path=("target", "speed_mps"), distribution="choice", values=(300.0, 250.5))
    groups = draw_groups(speeds, pd.Series([250.5, 300.0, 250.5]))
    assert [(g[0], g[1], g[3].tolist()) for g in groups] == [("300", 300.0, [1]), ("250.5", 250.5, [0, 2])]


def test_the_standard_errors_match_the_spread_over_repeated_groups() -> None:
    """Groups of m = 200 independent runs of unequal length and scale, drawn 2000 times: the
    RMSE's standard error (pooled_with_influence; root mean square over the groups, which
    Jensen's inequality does not bias as the mean of a square root would be) against the
    RMSE's spread over the groups, and the same for two filters' difference on the same runs.
    Tolerance: 4 standard errors of an sd estimated from 2000 groups (1/sqrt(2 x 1999) = 1.6 %
    each, so 6.3 %) plus the delta method's O(1/m) bias at m = 200 (0.5 %): 7 %."""
    rng = np.random.default_rng(20261217)
    groups, runs = 2000, 200
    steps = rng.integers(50, 150, size=(groups, runs)).astype(float)
    scale = rng.lognormal(0.0, 0.25, size=(groups, runs))
    # A run's sum of squared errors: scale^2 x chi-square(steps); filter b shares each run's scale.
    a = scale**2 * rng.chisquare(steps)
    b = (1.3 * scale) ** 2 * rng.chisquare(steps)
    rmse_a, rmse_b, se_a, se_diff = [], [], [], []
    for k in range(groups):
        ra, ua = pooled_with_influence(np.stack([a[k], a[k], steps[k]], axis=1), 0)
        rb, ub = pooled_with_influence(np.stack([b[k], b[k], steps[k]], axis=1), 0)
        rmse_a.append(ra)
        rmse_b.append(rb)
        se_a.append(standard_error(ua))
        se_diff.append(standard_error(ub - ua))
    rms = np.sqrt(np.mean(np.square(se_a))), np.sqrt(np.mean(np.square(se_diff)))
    assert rms[0] == pytest.approx(np.std(rmse_a, ddof=1), rel=0.07)
    assert rms[1] == pytest.approx(np.std(np.subtract(rmse_b, rmse_a), ddof=1), rel=0.07)


def test_a_group_pools_its_runs_as_compare_csv_pools_all() -> None:
    sums = np.array([[4.0, 1.0, 1.0], [0.0, 0.0, 0.0], [12.0, 3.0, 2.0]])  # a run without steps counts nothing
    rmse, influence = pooled_with_influence(sums, 0)
    assert rmse == pytest.approx(math.sqrt(16.0 / 3.0), rel=1e-15)
    assert influence.sum() == pytest.approx(0.0, abs=1e-12), "the linearisation is centred"
    assert standard_error(influence[:1]) != standard_error(influence[:1])  # one run: NaN
    empty, none = pooled_with_influence(np.zeros((2, 3)), 1)
    assert math.isnan(empty) and np.isnan(none).all()


def fake_result(fields: list[RandomField], filters: dict[str, tuple[np.ndarray, np.ndarray]]) -> typing.Any:
    """What by_draw reads of a CompareResult: the random fields, each filter's run_phases and failed_at."""
    summaries = {n: SimpleNamespace(run_phases=sums, failed_at=failed) for n, (sums, failed) in filters.items()}
    return SimpleNamespace(scenario=SimpleNamespace(random_fields=fields), filters=summaries)


def phase_sums(rng: np.random.Generator, runs: int, scale: float) -> np.ndarray:
    sums = np.zeros((runs, 3, 3))
    sums[:, :, 2] = 40.0
    sums[:, :, 0] = scale**2 * rng.chisquare(40.0, size=(runs, 3))
    sums[:, :, 1] = sums[:, :, 0] / 100.0
    return sums


def test_run_errors_written_in_blocks_equal_the_whole_table(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(5)
    result = fake_result(
        [], {"a": (phase_sums(rng, 7, 1.0), np.full(7, -1)), "b": (phase_sums(rng, 7, 2.0), np.full(7, -1))}
    )
    monkeypatch.setattr(by_draw, "RUN_BLOCK", 3)
    by_draw.write_run_errors(result, tmp_path / "run_errors.csv")
    written = pd.read_csv(tmp_path / "run_errors.csv")
    pd.testing.assert_frame_equal(written, by_draw.run_errors_table(result), check_dtype=False, rtol=5e-7)
    assert written["run"].tolist()[:9] == [0, 0, 0, 1, 1, 1, 2, 2, 2] and len(written) == 2 * 7 * 3


def test_a_filter_that_diverged_in_a_group_never_leads_it_clearly() -> None:
    """Filter a is far better than b on every run it kept; it diverged on one run of the group:
    by_draw says so and withholds the clear lead, which b, without it, would not have either."""
    rng = np.random.default_rng(6)
    rate = RandomField(path=("target", "speed_mps"), distribution="choice", values=(200.0, 300.0))
    failed = np.full(40, -1)
    failed[3] = 100
    result = fake_result(
        [rate], {"a": (phase_sums(rng, 40, 1.0), failed), "b": (phase_sums(rng, 40, 5.0), np.full(40, -1))}
    )
    draws = pd.DataFrame({"target.speed_mps": [200.0, 300.0] * 20})
    table = by_draw.by_draw_table(result, draws)
    a = table[table["filter"] == "a"]
    by_group = a.set_index(["group", "phase"])
    assert by_group["diverged_runs"].to_dict() == {(0, "during"): 0, (0, "after"): 0, (1, "during"): 1, (1, "after"): 1}
    assert by_group["clear_lead"].to_dict() == {(0, "during"): True, (0, "after"): True, (1, "during"): False,
                                                (1, "after"): False}  # fmt: skip
    assert not table[table["filter"] == "b"]["clear_lead"].any()
    assert "(1 diverged)" in "\n".join(by_draw.by_draw_lines(table, ["a", "b"]))


def test_an_option_written_twice_is_one_group_and_labels_keep_every_digit() -> None:
    twice = RandomField(path=("target", "maneuvers", 0, "direction"), distribution="choice",
                        values=("clockwise", "clockwise", "counterclockwise"))  # fmt: skip
    groups = draw_groups(twice, pd.Series(["clockwise", "counterclockwise", "clockwise"]))
    assert [(g[0], g[3].tolist()) for g in groups] == [("clockwise", [0, 2]), ("counterclockwise", [1])]
    ranges = RandomField(path=("target", "initial_range_m"), distribution="choice", values=(1000000.0, 1000001.0))
    assert [g[0] for g in draw_groups(ranges, pd.Series([1000001.0, 1000000.0]))] == ["1000000", "1000001"]


def test_runs_that_do_not_use_their_draw_are_in_no_group() -> None:
    """A flight's window drawn by runs that fly another flight is NaN in draws.csv
    (random_fields.idle_paths): those runs are left out of that field's groups."""
    from radar_ekf.scenario.random_fields import idle_paths

    start = RandomField(path=("target", "flights", "vienna", "start_s"), distribution="uniform", values=(0.0, 9.0))
    flight = ("target", "flight")
    assert idle_paths({flight: "toulouse", start.path: 3.0}, None) == {start.path}
    assert idle_paths({flight: "vienna", start.path: 3.0}, None) == set()
    assert idle_paths({start.path: 3.0}, "vienna") == set()  # the flight fixed by the scenario
    values = pd.Series([1.0, math.nan, 5.0, math.nan] * 10)
    groups = draw_groups(start, values)
    members = np.concatenate([g[3] for g in groups])
    assert sorted(members.tolist()) == [i for i in range(40) if i % 2 == 0]
    assert draw_groups(start, pd.Series([math.nan] * 4)) == []
