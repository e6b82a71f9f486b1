"""``radar-ekf simulate`` (a scenario's measurements and truth as CSV) and ``radar-ekf track``
(recorded measurements filtered with a track config): the two ends of the recorded-data path."""

from __future__ import annotations

import os
import time
import typing
from pathlib import Path

import click

from radar_ekf.cli.common import (
    cannot_write,
    check_replaceable,
    check_report_options,
    check_writable,
    command_line,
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
from radar_ekf.errors import InputError
from radar_ekf.experiments.arguments import check_run_index

if typing.TYPE_CHECKING:
    from radar_ekf.sensor.measurement_files import Measurements


@click.command()
@click.argument("scenario_file", metavar="FILE")
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Measurement CSV (default: results/<name>/measurements.csv).",
)
@click.option(
    "--truth",
    "truth",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Truth CSV (default: beside --out, <stem>_truth.csv).",
)
@click.option("--geodetic", is_flag=True, help="Write the observer in WGS-84 (needs `origin` in the scenario).")
@click.option("--run-index", "run_index", type=int, default=0, show_default=True, help="Which seeded run.")
@overrides_option
@quiet_option()
@guarded
def simulate(
    scenario_file: str,
    out: Path | None,
    truth: Path | None,
    geodetic: bool,
    run_index: int,
    overrides: tuple[str, ...],
    quiet: bool,
) -> None:
    """Write a scenario's measurements (and, separately, its truth) as CSV for `radar-ekf track`;
    a picture of many targets (`targets:`) as its unlabelled plots and their truth."""
    from radar_ekf.scenario.loading import load_scenario
    from radar_ekf.scenario.picture import is_picture
    from radar_ekf.scenario.yaml_safe import read_yaml

    try:
        if is_picture(read_yaml(Path(scenario_file))):
            if geodetic:
                raise InputError(scenario_file, "targets", "expected one target: for --geodetic (a picture's "
                                 "plots are written in the local frame)")  # fmt: skip
            check_run_index(run_index, "--run-index")
            simulate_picture_files(Path(scenario_file), out, truth, run_index, overrides, quiet)
            return
    except InputError as exc:
        fail(exc.line())
    try:
        scenario = with_geometry_checked(load_scenario(Path(scenario_file), overrides), scenario_file)
        if geodetic and scenario.origin is None:
            raise InputError(scenario_file, "origin", "required for --geodetic: give origin: {lat_deg, lon_deg, alt_m}")
        check_run_index(run_index, "--run-index")
        meas_path, truth_path = output_paths(out, truth, Path("results") / scenario.name / "measurements.csv")
    except InputError as exc:
        fail(exc.line())

    from radar_ekf.experiments.simulation import simulate as simulate_run
    from radar_ekf.sensor.measurement_files import measurements_csv, truth_csv, write_simulation

    sim = simulate_run(scenario, run_index)
    texts = (
        measurements_csv(sim.t, sim.z, sim.observer_used, scenario.origin, geodetic, sim.clutter, sim.clutter_count),
        truth_csv(sim.t, sim.target_position, sim.target_velocity, sim.observer_position, scenario.origin),
    )
    try:
        write_simulation(meas_path, truth_path, texts)
    except OSError as exc:
        cannot_write(f"{meas_path}: cannot write", exc)
    if not quiet:
        missed = int(sim.t.size - sim.detected.sum())
        false = "" if sim.clutter_count is None else f", {int(sim.clutter_count.sum())} false alarms"
        click.echo(f"{scenario.name}: wrote {meas_path} ({sim.t.size} scans, {missed} missed{false}) and {truth_path}")


def output_paths(out: Path | None, truth: Path | None, default: Path) -> tuple[Path, Path]:
    """``simulate``'s two files: ``--out`` (else ``default``) and ``--truth`` (else
    ``<stem>_truth.csv`` beside it), each in a writable folder and not a folder itself."""
    main_path = out if out is not None else default
    truth_path = truth if truth is not None else main_path.with_name(f"{main_path.stem}_truth.csv")
    for target in (main_path, truth_path):
        check_writable(target.parent)
        if target.exists() and target.is_dir():
            raise InputError(str(target), "", "is a folder, expected a file name")
    return main_path, truth_path


def simulate_picture_files(path: Path, out: Path | None, truth: Path | None, run_index: int,
                           overrides: tuple[str, ...], quiet: bool) -> None:  # fmt: skip
    """``simulate`` of a picture of many targets: run ``run_index``'s plots (sensor/plot_files.py)
    and the targets' truth, each written atomically; bad input raises before anything is written."""
    from radar_ekf.experiments.picture_simulation import checked_truth, simulate_picture, with_aircraft
    from radar_ekf.scenario.picture import load_picture

    picture = with_aircraft(load_picture(path, overrides), str(path))  # an air picture's aircraft as targets
    picture_truth = checked_truth(picture, str(path))
    plots_path, truth_path = output_paths(out, truth, Path("results") / picture.name / "plots.csv")
    from radar_ekf.sensor.measurement_files import write_simulation
    from radar_ekf.sensor.plot_files import picture_truth_csv, plots_csv

    batch = simulate_picture(picture, picture_truth, [run_index])
    names = picture.target_names()
    tr = batch.run_truth(0)  # its own targets, if the picture draws them
    texts = (
        plots_csv(tr.t, batch.scans[0], batch.labels[0], batch.counts[0], batch.observer_used[0], names),
        picture_truth_csv(tr.t, tr.target_position, tr.target_velocity, tr.alive, tr.seen, tr.observer_position, names),
    )
    try:
        write_simulation(plots_path, truth_path, texts)
    except OSError as exc:
        cannot_write(f"{plots_path}: cannot write", exc)
    if not quiet:
        detections = int((batch.labels[0] >= 0).sum())
        false = int((batch.labels[0] == -1).sum())
        click.echo(
            f"{picture.name}: wrote {plots_path} ({tr.t.size} scans of {len(names)} targets: {detections} "
            f"target detections, {false} false alarms, no labels for the tracker) and {truth_path}"
        )


def tracked(meas: Measurements) -> str:
    """``rows (721 detections)``, or for scans of several ``scans (2 with a known target
    detection, 23929 other detections)``."""
    if meas.clutter_count is None:
        return f"rows ({int(meas.detected.sum())} detections)"
    return (f"scans ({int(meas.detected.sum())} with a known target detection, {int(meas.clutter_count.sum())} "
            "other detections)")  # fmt: skip


@click.command()
@click.argument("measurement_file", metavar="MEAS.csv")
@click.option(
    "--config",
    "config_file",
    required=True,
    metavar="FILTER.yaml",
    help="Radar sigmas, filter, detector (and origin); a full scenario file also works.",
)
@out_folder_option("Results folder (default: results/<measurement file stem>-track/).")
@click.option("--engine", type=click.Choice(["filterpy", "fast"]), default="filterpy", show_default=True)
@click.option("--tracker", "tracker", default=None, metavar="NAME",
              help="A plot file: which of the config's trackers (default: its first gnn).")  # fmt: skip
@click.option("--truth", "truth", type=click.Path(dir_okay=False, path_type=Path), default=None, metavar="TRUTH.csv",
              help="A plot file: score the tracks against the truth `simulate` wrote (GOSPA, per target).")  # fmt: skip
@report_options("of the configured filter")
@force_option
@quiet_option()
@guarded
def track(
    measurement_file: str,
    config_file: str,
    out: Path | None,
    engine: str,
    tracker: str | None,
    truth: Path | None,
    report: Path | None,
    report_every: float,
    force: bool,
    quiet: bool,
) -> None:
    """Filter recorded measurements (the CSV format in docs/commands.md) with the configured
    filter; with a config of `trackers:` (a picture's), track a plot file of many targets'
    unlabelled scans, starting, confirming and deleting tracks (docs/many-targets.md)."""
    started = time.perf_counter()
    from radar_ekf.scenario.loading import load_track_config
    from radar_ekf.scenario.picture import is_plot_track_config
    from radar_ekf.scenario.yaml_safe import read_yaml
    from radar_ekf.sensor.measurement_files import read_measurements

    try:
        if is_plot_track_config(read_yaml(Path(config_file))):
            if report is not None:
                raise InputError(config_file, "trackers", "expected one target's filter for --report (a plot file's "
                                 "tracks are in tracks.csv)")  # fmt: skip
            track_plot_file(Path(measurement_file), Path(config_file), out, engine, tracker, truth, force, quiet)
            return
        for option, value in (("--tracker", tracker), ("--truth", truth)):
            if value is not None:
                raise InputError(config_file, "trackers", f"expected for {option}: a plot file is tracked with a "
                                 "config of trackers: (a picture's)")  # fmt: skip
    except InputError as exc:
        fail(exc.line())
    try:
        config = load_track_config(Path(config_file))
        meas = read_measurements(Path(measurement_file), config.origin, config_file)
        if meas.clutter is not None and config.association is None:
            raise InputError(config_file, "association", f"required: the scans of {measurement_file} hold several "
                             f"detections (from row {meas.first_crowded_row}); give association: {{method: nn or "
                             "pda}")  # fmt: skip
        target = out if out is not None else Path("results") / f"{Path(measurement_file).stem}-track"
        check_writable(target)
        check_replaceable(target, "track", config.name, force)
        check_report_options(report, report_every)
    except InputError as exc:
        fail(exc.line())

    from radar_ekf.experiments.single import track_measurements
    from radar_ekf.reports.track import write_track_results

    command = command_line()
    result = track_measurements(config, meas, engine)
    try:
        write_track_results(result, target, measurement_file, config_file, command, started)
    except OSError as exc:
        cannot_write(f"{target}: cannot write results", exc)
    if report is not None:
        primary = next(iter(result.filters.values()))
        write_report(report, meas.t, meas.observer, primary.track, meas.detected, config.origin, report_every)
    if not quiet:
        click.echo(
            f"{config.name}: tracked {meas.t.size} {tracked(meas)} of "
            f"{measurement_file}; wrote {target}{os.sep} in {time.perf_counter() - started:.1f} s"
        )


def track_plot_file(plots_path: Path, config_path: Path, out: Path | None, engine: str, tracker_name: str | None,
                    truth_path: Path | None, force: bool, quiet: bool) -> None:  # fmt: skip
    """``track`` of a plot file (experiments/plot_tracking.py): every input checked before
    anything is tracked or written; the results folder staged and renamed into place."""
    started = time.perf_counter()
    from radar_ekf.experiments.plot_tracking import chosen_tracker, score_plots, track_lives, track_plots
    from radar_ekf.reports.plot_tracks import write_plot_track_results
    from radar_ekf.scenario.picture import load_plot_track_config
    from radar_ekf.sensor.plot_files import read_picture_truth, read_plots

    config = load_plot_track_config(config_path)
    entry = chosen_tracker(config, tracker_name, str(config_path))
    plots = read_plots(plots_path, config.origin, str(config_path))
    truth = read_picture_truth(truth_path, plots.t) if truth_path is not None else None
    from radar_ekf.experiments.memory import plot_memory_problems

    memory = plot_memory_problems(plots.t.size, plots.scans.shape[1], len(truth.names) if truth is not None else 0)
    if memory:
        raise InputError(str(plots_path), *memory[0])
    target = out if out is not None else Path("results") / f"{plots_path.stem}-track"
    check_writable(target)
    check_replaceable(target, "track", config.name, force)
    tracked = track_plots(config, plots, entry, "fast" if engine == "fast" else "filterpy")
    score = score_plots(tracked, truth) if truth is not None else None
    sources = {"plots": str(plots_path), "config": str(config_path)}
    if truth_path is not None:
        sources["truth"] = str(truth_path)
    try:
        write_plot_track_results(tracked, score, target, sources, command_line(), started)
    except OSError as exc:
        cannot_write(f"{target}: cannot write results", exc)
    if not quiet:
        lives = track_lives(tracked)
        confirmed = sum(1 for life in lives.values() if life[1] >= 0)
        scored = ""
        if score is not None:
            scored = (f"; mean GOSPA {score.table[:, 0].mean():,.0f} m, {score.false_tracks.size} false confirmed "
                      f"tracks against {truth_path}")  # fmt: skip
        click.echo(f"{config.name}: tracker {entry.name} tracked {plots.t.size} scans ({int(plots.counts.sum())} "
                   f"detections) of {plots_path}: {len(lives)} tracks started, {confirmed} confirmed{scored}; wrote "
                   f"{target}{os.sep} in {time.perf_counter() - started:.1f} s")  # fmt: skip
