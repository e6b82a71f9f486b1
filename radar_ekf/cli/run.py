"""``radar-ekf run``: simulate, filter and report each scenario file (one seeded run, or a
Monte Carlo batch with ``--runs N``)."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import click

from radar_ekf.cli.common import (
    cannot_write,
    check_chunk_memory,
    check_replaceable,
    check_report_options,
    check_writable,
    chunk_runs_option,
    command_line,
    exit_interrupted,
    fail,
    force_option,
    guarded,
    out_folder_option,
    overrides_option,
    quiet_option,
    report_options,
    with_geometry_checked,
    write_report,
)
from radar_ekf.cli.progress import TerminalProgress
from radar_ekf.errors import InputError
from radar_ekf.experiments.arguments import check_chunk_runs, check_runs


@click.command()
@click.argument("scenario_files", nargs=-1, required=True, metavar="FILE...")
@out_folder_option("Results folder (default: results/<scenario name>/). Only with one FILE.")
@overrides_option
@click.option(
    "--runs",
    "runs",
    default=1,
    show_default=True,
    metavar="N",
    help="Monte Carlo runs; N > 1 adds runs.csv, mc_summary.md, consistency.csv and plots.",
)
@click.option(
    "--engine",
    type=click.Choice(["auto", "filterpy", "fast"]),
    default="auto",
    show_default=True,
    help="auto: filterpy for one run, the compiled fast engine for many.",
)
@chunk_runs_option
@report_options("of run 0 (only with one FILE)")
@force_option
@quiet_option()
@guarded
def run(
    scenario_files: tuple[str, ...],
    out: Path | None,
    overrides: tuple[str, ...],
    runs: int,
    engine: str,
    chunk_runs: int | None,
    report: Path | None,
    report_every: float,
    force: bool,
    quiet: bool,
) -> None:
    """Simulate, filter and report each scenario FILE into its results folder."""
    started = time.perf_counter()
    from radar_ekf.scenario.loading import load_scenario

    try:
        if out is not None and len(scenario_files) > 1:
            raise InputError("--out", "", "expected a single FILE when --out is given")
        check_runs(runs, "--runs")
        check_chunk_runs(chunk_runs, "--chunk-runs")
        if report is not None and len(scenario_files) > 1:
            raise InputError("--report", "", "expected a single FILE when --report is given")
        check_report_options(report, report_every)
        scenarios = [(Path(f), with_geometry_checked(load_scenario(Path(f), overrides), f)) for f in scenario_files]
        for _, scenario in scenarios:  # the chunk a Monte Carlo holds: at most --runs
            check_chunk_memory(scenario, None if chunk_runs is None else min(chunk_runs, runs or chunk_runs))
        targets = [out if out is not None else Path("results") / sc.name for _, sc in scenarios]
        if len(set(map(str, targets))) != len(targets):
            raise InputError("run", "name", "two scenarios share a name and would write the same results folder")
        for (_, scenario), target in zip(scenarios, targets, strict=True):
            check_writable(target)
            check_replaceable(target, "run", scenario.name, force)
    except InputError as exc:
        fail(exc.line())

    from radar_ekf.experiments.single import run_single
    from radar_ekf.reports.run import write_run_results

    command = command_line()
    chosen = engine if engine != "auto" else ("filterpy" if runs == 1 else "fast")

    try:
        for (path, scenario), target in zip(scenarios, targets, strict=True):
            file_started = started if len(scenarios) == 1 else time.perf_counter()
            # Run 0's single-run files always come from the reference engine when there are
            # many runs, so they are the same files `run` without --runs writes.
            result = run_single(scenario, engine=chosen if runs == 1 else "filterpy", source=str(path))
            extra = None
            if runs > 1:
                from radar_ekf.experiments.monte_carlo import run_monte_carlo
                from radar_ekf.experiments.single import filters_to_run
                from radar_ekf.reports.monte_carlo import write_monte_carlo

                passes = f"{runs} runs x {len(filters_to_run(scenario))} filters"
                progress = TerminalProgress.on_terminal(f"{scenario.name}: {passes}", quiet)
                try:
                    mc = run_monte_carlo(scenario, runs, chosen, chunk_runs=chunk_runs, progress=progress)
                finally:
                    if progress is not None:
                        progress.close()  # the bar's line ends before any message

                def extra(stage: Path, mc: Any = mc) -> dict[str, Any]:
                    write_monte_carlo(stage, mc)
                    return {
                        "monte_carlo": {
                            "runs": runs,
                            "engine": chosen,
                            "chunk_runs": mc.chunk_runs,
                            "filter_seconds": round(mc.filter_seconds, 3),
                        }
                    }

            try:
                write_run_results(result, target, str(path), command, file_started, extra)
            except OSError as exc:
                cannot_write(f"{target}: cannot write results", exc)
            if report is not None:
                primary = next(iter(result.filters.values()))
                write_report(report, result.sim.t, result.sim.observer_used, primary.track, result.sim.detected,
                              scenario.origin, report_every)  # fmt: skip
            if not quiet:
                _print_convergence(scenario.name, target, result, time.perf_counter() - file_started)
                if runs > 1:
                    _print_monte_carlo(mc)
    except KeyboardInterrupt:
        exit_interrupted("interrupted: results folders already written are complete; none is half-written")


def _print_convergence(name: str, target: Path, result: Any, elapsed: float) -> None:
    from radar_ekf.reports.common import FILTER_LABELS

    click.echo(f"{name}: wrote {target}{os.sep} in {elapsed:.1f} s")
    ref = result.scenario.reference
    for run_ in result.filters.values():
        parts = []
        for row in run_.convergence:
            if row.parameter != "solution":
                continue
            ours = "not converged" if row.converged_at_s is None else f"{row.converged_at_s:g} s"
            paper = ""
            if ref is not None:
                value = getattr(ref, row.phase).solution_s
                paper = f" (paper {value:g} s)" if value is not None else ""
            parts.append(f"{row.phase.replace('_', ' ')} {ours}{paper}")
        click.echo(f"  {FILTER_LABELS.get(run_.name, run_.name)} solution convergence: " + "; ".join(parts))


def _print_monte_carlo(mc: Any) -> None:
    from radar_ekf.reports.common import FILTER_LABELS
    from radar_ekf.reports.monte_carlo import quantiles

    click.echo(f"  Monte Carlo, {mc.runs} runs ({mc.engine} engine, {mc.filter_seconds:.2f} s filtering):")
    for fb in mc.filters.values():
        parts = []
        for (phase, parameter), values in fb.convergence.items():
            if parameter == "solution":
                median, _, _, share = quantiles(values)
                text = "n.c." if median == float("inf") else f"{median:g} s"
                parts.append(f"{phase.replace('_', ' ')} median {text} ({100 * share:.0f} % converged)")
        click.echo(f"    {FILTER_LABELS.get(fb.name, fb.name)} solution: " + "; ".join(parts))
