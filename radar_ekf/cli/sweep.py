"""``radar-ekf sweep``: a grid of scenario overrides, each cell a Monte Carlo batch, with a
progress bar on a terminal."""

from __future__ import annotations

import os
import time
import typing
from pathlib import Path

import click

from radar_ekf.cli.common import (
    cannot_write,
    check_writable,
    cluster_option,
    command_line,
    disk_full,
    exit_interrupted,
    fail,
    fail_run,
    guarded,
    out_folder_option,
    quiet_option,
)
from radar_ekf.cli.progress import TerminalProgress
from radar_ekf.errors import InputError
from radar_ekf.experiments.arguments import check_runs, check_workers


@click.command()
@click.argument("sweep_file", metavar="SWEEP.yaml")
@click.option("--runs", "runs", type=int, default=None, help="Runs per cell (default: the file's `runs`).")
@click.option("--jobs", "jobs", type=int, default=1, show_default=True, help="Worker processes for the cells.")
@cluster_option(
    "Run the cells on a Dask cluster: a scheduler address (tcp://host:8786) or local:N "
    '(N local worker processes). Needs pip install "radar-ekf[dask]".'
)
@out_folder_option("Results folder (default: results/<sweep name>/).")
@click.option("--resume", is_flag=True, help="Keep the finished cells in DIR/cells whose configuration matches.")
@quiet_option("No progress bar and no summary line.")
@guarded
def sweep(
    sweep_file: str, runs: int | None, jobs: int, cluster: str | None, out: Path | None, resume: bool, quiet: bool
) -> None:
    """Run a grid of scenario overrides, each cell a Monte Carlo batch, into DIR."""
    started = time.perf_counter()
    from radar_ekf.experiments.sweep_plan import load_sweep

    try:
        if runs is not None:
            check_runs(runs, "--runs")
        check_workers(jobs, cluster, 1, "--jobs", "--cluster")
        from radar_ekf.experiments.picture_sweep import is_picture_base

        picture, base_data, base_path, spec = is_picture_base(Path(sweep_file))
        if picture:
            picture_sweep(Path(sweep_file), spec, base_data, base_path, runs, (jobs, cluster, resume), out, quiet)
            return
        plan = load_sweep(Path(sweep_file), runs)
        target = out if out is not None else Path("results") / plan.name
        check_writable(target)
    except InputError as exc:
        fail(exc.line())

    from radar_ekf.experiments.executors import ClusterError
    from radar_ekf.experiments.sweep import run_sweep
    from radar_ekf.reports.sweep import write_sweep_outputs

    command = command_line()
    progress = TerminalProgress.on_terminal(
        f"{plan.name}: cells", quiet, lambda done, total: f"runs {done * plan.runs:,}/{total * plan.runs:,}"
    )
    try:
        try:
            records, reused = run_sweep(plan, target, jobs, resume, progress, cluster)
        finally:
            if progress is not None:
                progress.close()  # the bar's line ends before any message
        write_sweep_outputs(plan, records, target, command, time.perf_counter() - started, reused, jobs, cluster)
    except InputError as exc:
        fail(exc.line())
    except ClusterError as exc:
        fail_run(f"{exc}; {kept_cells(target, len(plan.cells))} for --resume")
    except MemoryError as exc:
        fail_run(f"out of memory ({exc or 'an allocation failed'}); {kept_cells(target, len(plan.cells))} for --resume")
    except OSError as exc:
        if disk_full(exc):
            fail_run(f"{target}: the disk is full ({exc.strerror}); {kept_cells(target, len(plan.cells))} for --resume")
        cannot_write(f"{target}: cannot write results", exc)
    except KeyboardInterrupt:
        exit_interrupted(f"interrupted: {kept_cells(target, len(plan.cells))}; run again with --resume to finish")
    if not quiet:
        click.echo(
            f"{plan.name}: {len(plan.cells)} cells ({reused} reused) x {plan.runs} runs in "
            f"{time.perf_counter() - started:.1f} s; wrote {target}{os.sep}"
        )


def picture_sweep(path: Path, spec: typing.Any, base_data: dict[str, typing.Any], base_path: Path, runs: int | None,
                  workers: tuple[int, str | None, bool], out: Path | None, quiet: bool) -> None:  # fmt: skip
    """A sweep whose base is a picture (experiments/picture_sweep.py), in this process."""
    started = time.perf_counter()
    from radar_ekf.experiments.picture_sweep import load_picture_sweep, run_picture_sweep
    from radar_ekf.reports.picture_sweep import write_picture_sweep

    jobs, cluster, resume = workers
    for flag, used in (("--jobs", jobs != 1), ("--cluster", cluster is not None), ("--resume", resume)):
        if used:
            raise InputError(flag, "", f"not read for a sweep of a picture ({path}): its cells run one after the "
                             "other in this process")  # fmt: skip
    sweep = load_picture_sweep(path, spec, base_data, base_path, runs)
    target = out if out is not None else Path("results") / sweep.name
    check_writable(target)
    if target.is_dir() and any(target.iterdir()):  # replaced whole: only this sweep's earlier folder
        from radar_ekf.experiments.results_folder import held_results, held_results_line

        held = held_results(target)
        if held != ("sweep", sweep.name):
            raise InputError(str(target), "", f"holds {held_results_line(held, 'this sweep')}; use another --out")
    progress = TerminalProgress.on_terminal(f"{sweep.name}: cells", quiet)
    try:
        rows = run_picture_sweep(sweep, progress)
    finally:
        if progress is not None:
            progress.close()
    try:
        write_picture_sweep(sweep, rows, target, command_line(), time.perf_counter() - started)
    except OSError as exc:
        cannot_write(f"{target}: cannot write results", exc)
    if not quiet:
        click.echo(f"{sweep.name}: {len(sweep.cells)} cells x {sweep.runs} runs of a picture in "
                   f"{time.perf_counter() - started:.1f} s; wrote {target}{os.sep}")  # fmt: skip


def kept_cells(target: Path, total: int) -> str:
    """How many finished cells stay in ``target/cells`` (each written whole as it finished)."""
    kept = len(list((target / "cells").glob("cell-*.json")))
    return f"{kept} of {total} finished cells are kept in {target / 'cells'}"
