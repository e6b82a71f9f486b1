"""A random scenario end to end: compare's per-phase figures, bounds and detection delays are
each run's own (recomputed here from the tracks and each run's drawn turn), no number depends
on the chunking, and the files say what was drawn."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.evaluation.metrics import time_quantiles
from radar_ekf.experiments.bounds import scenario_bounds
from radar_ekf.experiments.compare import CompareResult, run_compare
from radar_ekf.experiments.filter_choice import resolved_filters
from radar_ekf.experiments.filter_runs import run_filter
from radar_ekf.experiments.scoring import compare_table, figure
from radar_ekf.experiments.simulation import realised_scenario, simulate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.reports.by_draw import by_draw_table, run_errors_table
from radar_ekf.reports.common import draws_frame
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.scenario.schema import Scenario
from tests.conftest import SCENARIOS

RUNS = 8
RANDOM = SCENARIOS / "s2-random-turn.yaml"
START = "target.maneuvers[0].start_s"
# Sums of the same squares in another order: relative 1e-12 is floating point, far below any
# change of a phase's cells (one cell more or less moves a pooled RMSE by ~1e-3).
SUM_ORDER = 1e-12


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    full = load_scenario(RANDOM)
    assert full.filters is not None
    keep = {"ekf-chi2", "imm-cv-ct"}
    return full.model_copy(update={"filters": [f for f in full.filters if f.name in keep]})


@pytest.fixture(scope="module")
def result(scenario: Scenario) -> CompareResult:
    return run_compare(scenario, RUNS, tradeoff=False)


def own_phases(t: np.ndarray, t0: float, start: float, end: float) -> dict[str, np.ndarray]:
    """compare.csv's phases for one run, written out from their definition: after the first 20
    estimates; before the run's turn, inside it, after it."""
    started = t > t0
    settled = started & (np.cumsum(started) > 20)
    inside = (t >= start) & (t <= end)
    return {"before": settled & (t < start), "during": settled & inside, "after": settled & ~inside & (t >= start)}


def own_errors(scenario: Scenario, result: CompareResult) -> Iterator[tuple[str, Any, Any, np.ndarray, list]]:
    """Per filter, recomputed here from a fresh simulation: its name, the batch, its track, the
    squared position errors (runs, T) and each run's own phases."""
    batch = simulate_batch(scenario, range(RUNS))
    for resolved in resolved_filters(scenario):
        _, track, _ = run_filter(scenario, batch, resolved, "fast")
        d = track.x - batch.filter_truth
        t0 = result.filters[resolved.name].t0
        phases = [own_phases(batch.t, t0, *batch.run_maneuvers[n][0]) for n in range(RUNS)]
        yield resolved.name, batch, track, (d[..., 3:6] ** 2).sum(axis=-1), phases


def test_phase_rmse_and_delays_are_each_runs_own(scenario: Scenario, result: CompareResult) -> None:
    table = compare_table(result)
    for name, batch, track, squared, phases in own_errors(scenario, result):
        for phase in ("before", "during", "after"):
            cells = np.array([p[phase] for p in phases]) & np.isfinite(squared)
            want = np.sqrt(squared[cells].sum() / cells.sum())
            got = figure(table, name, "position_rmse", phase)
            assert got == pytest.approx(want, rel=SUM_ORDER), (name, phase)
        # detection delay: from each run's own turn start to its first flag at or after it
        starts = np.array(batch.drawn[START])
        delays = np.array([batch.t[(batch.t >= s) & track.maneuver[n]][0] - s for n, s in enumerate(starts)])
        np.testing.assert_allclose(result.filters[name].detector.detection_delay_s, delays, rtol=1e-15)


def test_each_runs_errors_and_the_groups_by_draw_recomputed_from_the_tracks(
    scenario: Scenario, result: CompareResult
) -> None:
    """run_errors.csv: each run's phase RMSE over its own phase's steps; by_draw.csv: the runs
    that drew each direction pooled, and a range's one group (8 runs) pooled back to compare.csv."""
    errors = run_errors_table(result)
    groups = by_draw_table(result, draws_frame(scenario, RUNS))
    table = compare_table(result)
    direction = "target.maneuvers[0].direction"
    for name, batch, _, squared, phases in own_errors(scenario, result):
        valid = np.isfinite(squared)
        mine = errors[errors["filter"] == name]
        for phase in ("before", "during", "after"):
            cells = np.array([p[phase] for p in phases]) & valid
            with np.errstate(invalid="ignore"):
                want = np.sqrt(np.where(cells, squared, 0.0).sum(axis=1) / cells.sum(axis=1))
            rows = mine[mine["phase"] == phase].sort_values("run")
            assert rows["steps"].tolist() == cells.sum(axis=1).tolist()
            np.testing.assert_allclose(rows["position_rmse_m"], want, rtol=SUM_ORDER)
            if phase == "before":
                continue
            for option in ("clockwise", "counterclockwise"):
                members = np.array(batch.drawn[direction]) == option
                row = groups[(groups["field"] == direction) & (groups["drawn"] == option)
                             & (groups["filter"] == name) & (groups["phase"] == phase)]  # fmt: skip
                if not members.any():
                    assert row.empty
                    continue
                pooled = np.sqrt(squared[cells & members[:, None]].sum() / (cells & members[:, None]).sum())
                assert (int(row["runs"].iloc[0]), row["position_rmse_m"].iloc[0]) == (
                    int(members.sum()),
                    pytest.approx(pooled, rel=SUM_ORDER),
                )
            whole = groups[(groups["field"] == START) & (groups["filter"] == name) & (groups["phase"] == phase)]
            assert len(whole) == 1 and int(whole["runs"].iloc[0]) == RUNS  # 8 runs: one group
            assert whole["position_rmse_m"].iloc[0] == pytest.approx(
                figure(table, name, "position_rmse", phase), rel=SUM_ORDER
            )


def test_bounds_are_each_runs_own_pooled_as_the_rmse(scenario: Scenario, result: CompareResult) -> None:
    """bounds.csv pools the runs' bounds (each along its own turn, from its own start) per step:
    sqrt(mean of bound^2) over the runs with one. Recomputed with the one-run scenario_bounds."""
    batch = simulate_batch(scenario, range(RUNS))
    setups = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=True)
    per_run = [scenario_bounds(realised_scenario(scenario, batch.seeds[n]), batch.t, setups[n]) for n in range(RUNS)]
    for index, name in enumerate(("cv", "truth")):
        on = np.array([per_run[n][index].on(batch.t)[0] for n in range(RUNS)])
        has = np.isfinite(on)
        want = np.sqrt(np.where(has, on**2, 0.0).sum(axis=0)[has.any(axis=0)] / has.sum(axis=0)[has.any(axis=0)])
        bound = result.bound(name)
        assert bound is not None
        np.testing.assert_allclose(bound.position_rmse_m, want, rtol=1e-9)
    # Before the earliest turn every run is on its straight leg, where the truth has no process
    # noise: its pooled bound lies below the filter model's (cv); the turns lift it above.
    truth, cv = result.bound("truth"), result.bound("cv")
    assert truth is not None and cv is not None
    before = (truth.t > truth.t[0]) & (truth.t < min(batch.drawn[START]))
    assert (truth.position_rmse_m[before] < cv.position_rmse_m[before]).all()
    turns = truth.t >= min(batch.drawn[START])
    assert truth.velocity_rmse_mps[turns].max() > 2 * cv.velocity_rmse_mps[turns].max()


def test_no_number_depends_on_the_chunking(scenario: Scenario, result: CompareResult) -> None:
    chunked = run_compare(scenario, RUNS, tradeoff=False, chunk_runs=3)
    a, b = compare_table(result), compare_table(chunked)
    keep = a["quantity"] != "cpu_per_step"
    pd.testing.assert_frame_equal(a[keep].reset_index(drop=True), b[keep].reset_index(drop=True))
    for x, y in zip(result.bounds, chunked.bounds, strict=True):
        np.testing.assert_array_equal(x.position_rmse_m, y.position_rmse_m)
    pd.testing.assert_frame_equal(run_errors_table(result), run_errors_table(chunked))


def invoke(*args: str) -> Any:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_compare_and_run_files_say_what_was_drawn(tmp_path: Path) -> None:
    out = tmp_path / "compare"
    done = invoke("compare", str(RANDOM), "--runs", "3", "--no-tradeoff", "--out", str(out), "-q")
    assert done.exit_code == 0, done.output
    draws = pd.read_csv(out / "draws.csv")
    batch = simulate_batch(load_scenario(RANDOM), range(3))
    assert list(draws.columns) == ["run", *batch.drawn]
    for path, values in batch.drawn.items():
        assert draws[path].tolist() == values
    from radar_ekf.api import compare_filters

    comparison = compare_filters(load_scenario(RANDOM), runs=3, tradeoff=False)
    pd.testing.assert_frame_equal(comparison.draws, draws)
    # The files hold 7 significant digits (float_format="%.7g"): half a unit of the 7th, relative.
    for name, frame in (("by_draw.csv", comparison.by_draw), ("run_errors.csv", comparison.run_errors)):
        pd.testing.assert_frame_equal(pd.read_csv(out / name), frame, check_dtype=False, rtol=5e-7)
    assert len(comparison.figure("by_draw").axes) == 2 * len(batch.drawn)
    md = (out / "compare.md").read_text(encoding="utf-8")
    assert "**The scenario is random:** each run draws `target.maneuvers[0].start_s` ~ U(200, 400)" in md
    assert "`draws.csv`" in md and "## By draw" in md and "`target.maneuvers[0].turn_rate_dps`:" in md
    assert {"by_draw.csv", "by_draw.png", "run_errors.csv"} <= {p.name for p in out.iterdir()}
    runs = tmp_path / "run"
    done = invoke("run", str(RANDOM), "--runs", "3", "--out", str(runs), "-q")
    assert done.exit_code == 0, done.output
    frame = pd.read_csv(runs / "runs.csv")
    first = frame[
        (frame["filter"] == "adaptive_q") & (frame["phase"] == "after_maneuver") & (frame["parameter"] == "course")
    ]
    assert first[START].tolist() == batch.drawn[START]
    assert "This run drew `target.maneuvers[0].start_s` = " in (runs / "summary.md").read_text(encoding="utf-8")


def test_a_bad_distribution_from_the_command_line_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "x"
    result = CliRunner().invoke(
        main, ["compare", str(RANDOM), "--set", f"{START}.uniform=[300, 100]", "--out", str(out)]
    )
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert lines == [f"error: {RANDOM}: {START}: expected uniform: [lo, hi] with lo < hi, got [300, 100]"]
    assert not out.exists()


def test_a_sweep_over_a_distributions_parameter(tmp_path: Path) -> None:
    sweep = tmp_path / "rate.yaml"
    sweep.write_text(
        f"name: rate\nbase: {RANDOM}\ngrid:\n  target.maneuvers[0].turn_rate_dps.uniform[1]: [2, 6]\n"
        "  duration_s: [600]\nruns: 3\nseed: 5\nfilters: [ekf-chi2]\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    done = invoke("sweep", str(sweep), "--out", str(out))
    assert done.exit_code == 0, done.output
    frame = pd.read_csv(out / "sweep.csv")
    assert sorted(set(frame["target.maneuvers[0].turn_rate_dps.uniform[1]"])) == [2, 6]
    after = frame[(frame["phase"] == "after_maneuver") & (frame["parameter"] == "course")]
    assert after["median_s"].nunique() == 2  # the faster turns move the course convergence


def test_convergence_after_the_turn_is_also_counted_from_each_runs_own_start(
    scenario: Scenario, result: CompareResult
) -> None:
    table = compare_table(result)
    batch = simulate_batch(scenario, range(RUNS))
    starts = np.array(batch.drawn[START])
    for name, summary in result.filters.items():
        values = summary.convergence[("after_maneuver", "course")]
        np.testing.assert_array_equal(summary.maneuver_spans[:, 0, 0], starts)
        want = time_quantiles(values - starts)
        for stat in ("median", "p10", "p90"):
            got = figure(table, name, "convergence_time_from_turn_start", "after_maneuver", "course", stat)
            np.testing.assert_equal(got, want[f"{stat}_s"])
        # from the run's start, the same runs converge, each later by its own start
        assert (
            figure(table, name, "convergence_time", "after_maneuver", "course", "converged_fraction")
            == (want["converged_fraction"])
        )
        assert (values[np.isfinite(values)] >= starts[np.isfinite(values)]).all()


def test_a_single_runs_bounds_follow_its_own_draw(tmp_path: Path) -> None:
    """`run` on a random scenario: bounds.csv is run 0's bound along run 0's drawn turn."""
    from radar_ekf.experiments.bound_sums import first_run_bounds
    from radar_ekf.experiments.single import run_single

    scenario = load_scenario(RANDOM)
    single = run_single(scenario)
    for got, want in zip(single.bounds, first_run_bounds(scenario), strict=True):
        np.testing.assert_array_equal(got.position_rmse_m, want.position_rmse_m)
    start = single.sim.drawn[START]
    truth = single.bounds[1]
    assert truth.name == "truth" and start != 300.0
    rising = truth.t[1:][np.diff(truth.velocity_rmse_mps) > 1.0]  # the turn's departure lifts it at once
    assert rising.min() == pytest.approx(np.ceil(start), abs=1.0)


def test_runs_whose_turn_comes_before_the_filter_starts_in_any_chunk() -> None:
    """Turns drawn to start at 0-4 s: some runs turn before the filter's first estimate and have
    no sample before their turn. Chunks of one run, whichever has the phase, give the same table
    as one chunk; those runs count as not converged before the turn (NaN), the others converge."""
    scenario = load_scenario(RANDOM, [f"{START}={{uniform: [0, 4]}}"])
    single = run_compare(scenario, 4, tradeoff=False, chunk_runs=1)
    whole = run_compare(scenario, 4, tradeoff=False)
    a, b = compare_table(single), compare_table(whole)
    keep = a["quantity"] != "cpu_per_step"
    pd.testing.assert_frame_equal(a[keep].reset_index(drop=True), b[keep].reset_index(drop=True))
    before = single.filters["ekf-chi2"].convergence[("before_maneuver", "elevation")]
    starts = np.array(simulate_batch(scenario, range(4)).drawn[START])
    t0 = single.filters["ekf-chi2"].t0
    assert np.isnan(before[starts <= t0]).all() and (starts <= t0).any() and (starts > t0).any()
