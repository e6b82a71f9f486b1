"""``radar-ekf compare``: every filter of a scenario's ``filters:`` on the same seeded runs,
and the one-screen summary printed after it."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import click

from radar_ekf.cli.common import (
    cannot_write,
    check_chunk_memory,
    check_replaceable,
    check_writable,
    chunk_runs_option,
    cluster_option,
    command_line,
    fail,
    fail_run,
    force_option,
    guarded,
    out_folder_option,
    overrides_option,
    quiet_option,
    with_geometry_checked,
)
from radar_ekf.cli.progress import TerminalProgress
from radar_ekf.errors import InputError
from radar_ekf.experiments.arguments import check_chunk_runs, check_runs, check_workers


@click.command()
@click.argument("scenario_file", metavar="FILE")
@click.option(
    "--runs",
    "runs",
    type=int,
    default=None,
    metavar="N",
    help="Monte Carlo runs (default: the file's compare.runs, 100).",
)
@out_folder_option("Results folder (default: results/<scenario name>/).")
@overrides_option
@click.option(
    "--engine",
    type=click.Choice(["fast", "filterpy"]),
    default="fast",
    show_default=True,
    help="Engine of every filter: the compiled fast one, or the filterpy reference (slow; its runs "
    "go to --jobs or --cluster).",
)
@click.option(
    "--jobs",
    "jobs",
    type=int,
    default=None,
    metavar="J",
    help="Worker processes for the filterpy engine's runs (--engine filterpy); default: the CPUs available.",
)
@cluster_option("Run the filterpy-engine filters' runs on a Dask cluster (tcp://host:8786 or local:N).")
@chunk_runs_option
@click.option("--no-tradeoff", "no_tradeoff", is_flag=True, help="Skip the detector trade-off grid.")
@force_option
@quiet_option()
@guarded
def compare(
    scenario_file: str,
    runs: int | None,
    out: Path | None,
    overrides: tuple[str, ...],
    engine: str,
    jobs: int | None,
    cluster: str | None,
    chunk_runs: int | None,
    no_tradeoff: bool,
    force: bool,
    quiet: bool,
) -> None:
    """Run every filter of FILE's `filters:` (default: EKF fixed / chi-square window / fading
    memory, IMM, UKF) on the same seeded runs; write compare.md, compare.csv and figures."""
    started = time.perf_counter()
    from radar_ekf.scenario.loading import load_scenario
    from radar_ekf.scenario.picture import is_picture
    from radar_ekf.scenario.yaml_safe import read_yaml

    try:
        if is_picture(read_yaml(Path(scenario_file))):
            for flag, given in (("--jobs", jobs is not None), ("--cluster", cluster is not None),
                                ("--no-tradeoff", no_tradeoff)):  # fmt: skip
                if given:
                    raise InputError(flag, "", f"not read for a picture of many targets ({scenario_file}): its runs "
                                     "go in this process, one chunk at a time")  # fmt: skip
            compare_picture(Path(scenario_file), runs, out, overrides, engine, chunk_runs, force, quiet, started)
            return
    except InputError as exc:
        fail(exc.line())
    try:
        if runs is not None:
            check_runs(runs, "--runs")
        check_workers(jobs, cluster, None, "--jobs", "--cluster")
        check_chunk_runs(chunk_runs, "--chunk-runs")
        scenario = with_geometry_checked(load_scenario(Path(scenario_file), overrides), scenario_file)
        if chunk_runs is not None:  # the chunk a Monte Carlo holds: at most the runs
            check_chunk_memory(scenario, min(chunk_runs, runs or scenario.compare.runs))
        target = out if out is not None else Path("results") / scenario.name
        check_writable(target)
        check_replaceable(target, "compare", scenario.name, force)
    except InputError as exc:
        fail(exc.line())

    from radar_ekf.experiments.compare import run_compare
    from radar_ekf.experiments.scoring import compare_table, figure
    from radar_ekf.reports.common import fmt_seconds
    from radar_ekf.reports.compare import write_compare_results
    from radar_ekf.reports.compare_summary import turn_start_drawn

    command = command_line()
    workers = jobs if jobs is not None else len(os.sched_getaffinity(0))
    from radar_ekf.experiments.executors import ClusterError

    progress = TerminalProgress.on_terminal(f"{scenario.name}: run-filter passes (trade-off included)", quiet)
    try:
        try:
            result = run_compare(
                scenario,
                runs,
                engine,
                tradeoff=not no_tradeoff,
                jobs=workers,
                cluster=cluster,
                progress=progress,
                chunk_runs=chunk_runs,
                compile_in_workers=True,
            )
        finally:
            if progress is not None:
                progress.close()  # the bar's line ends before any message
    except InputError as exc:  # an unreachable scheduler
        fail(exc.line())
    except ClusterError as exc:
        fail_run(str(exc))
    if cluster is not None and result.executor == "1 process":
        click.echo("note: no filter runs on the reference engine here; --cluster was not used", err=True)
    try:
        write_compare_results(result, target, scenario_file, command, started)
    except OSError as exc:
        cannot_write(f"{target}: cannot write results", exc)
    if quiet:
        return
    table = compare_table(result)
    click.echo(
        f"{scenario.name}: {len(result.filters)} filters x {result.runs} runs in "
        f"{time.perf_counter() - started:.1f} s; wrote {target / 'compare.md'} and {target / 'compare.csv'}"
    )
    width = max(len(n) for n in result.filters)
    drawn_start = turn_start_drawn(result)  # times after a drawn turn: from each run's own start
    maneuvers = result.maneuvering
    click.echo(
        f"  {'filter':<{width}}  pos RMSE {'after turn' if maneuvers else 'settled'}  "
        f"{'solution from turn' if drawn_start else 'solution after turn':>19}  "
        "detection delay  false alarms"
    )
    for name in result.filters:
        rmse = figure(table, name, "position_rmse", "after" if maneuvers else "before")
        # with a drawn turn, from each run's own turn start (else the start's spread dominates)
        since = "convergence_time_from_turn_start" if drawn_start else "convergence_time"
        sol = figure(table, name, since, "after_maneuver", "solution", "median")
        delay = figure(table, name, "detection_delay", "turn_start", statistic="median")
        alarms = figure(table, name, "false_alarm_rate", "before")
        click.echo(
            f"  {name:<{width}}  {rmse:>10,.0f} m  "
            f"{('n.c.' if not math.isfinite(sol) else f'{fmt_seconds(sol)} s') if maneuvers else '-':>19}  "
            f"{(f'{fmt_seconds(delay)} s' if math.isfinite(delay) else '-'):>15}  "
            f"{(f'{100 * alarms:.2f} %' if math.isfinite(alarms) else '-'):>12}"
        )


def compare_picture(path: Path, runs: int | None, out: Path | None, overrides: tuple[str, ...], engine: str,
                    chunk_runs: int | None, force: bool, quiet: bool, started: float) -> None:  # fmt: skip
    """``compare`` of a picture of many targets: its trackers on the same runs, scored as a
    picture (experiments/picture_compare.py); bad input raises before any work."""
    from radar_ekf.experiments.picture_simulation import checked_truth, with_aircraft
    from radar_ekf.scenario.picture import load_picture

    if runs is not None:
        check_runs(runs, "--runs")
    check_chunk_runs(chunk_runs, "--chunk-runs")
    picture = with_aircraft(load_picture(path, overrides), str(path))  # an air picture's aircraft as targets
    truth = checked_truth(picture, str(path))
    target = out if out is not None else Path("results") / picture.name
    check_writable(target)
    check_replaceable(target, "compare", picture.name, force)
    from radar_ekf.experiments.picture_compare import run_picture_compare
    from radar_ekf.reports.picture import summary_lines, write_picture_results

    total = runs if runs is not None else picture.compare.runs
    progress = TerminalProgress.on_terminal(f"{picture.name}: runs", quiet)
    try:
        result = run_picture_compare(picture, truth, total, engine, chunk_runs,
                                     progress)  # fmt: skip
    finally:
        if progress is not None:
            progress.close()
    try:
        write_picture_results(result, target, str(path), command_line(), started)
    except OSError as exc:
        cannot_write(f"{target}: cannot write results", exc)
    if quiet:
        return
    from radar_ekf.reports.picture import picture_table

    click.echo(f"{picture.name}: {len(result.trackers)} trackers x {result.runs} runs of {len(picture.targets)} "
               f"targets in {time.perf_counter() - started:.1f} s; wrote {target / 'compare.md'}")  # fmt: skip
    for line in summary_lines(result, picture_table(result)):
        click.echo(line)
