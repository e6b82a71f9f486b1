"""``radar-ekf tune``: a filter entry's settings searched against the bound (experiments/tuning.py)."""

from __future__ import annotations

import math
import signal
import threading
import time
from pathlib import Path

import click

from radar_ekf.cli.common import (
    cannot_write,
    check_writable,
    exit_interrupted,
    fail,
    force_option,
    guarded,
    out_folder_option,
    quiet_option,
    with_geometry_checked,
)
from radar_ekf.errors import InputError

STUDY_FILE = "study.db"


@click.command()
@click.argument("study_file", metavar="STUDY")
@out_folder_option("Results folder (default: results/<study name>/), which holds the study (study.db).")
@click.option("--trials", type=int, default=None, metavar="N", help="Finished trials to reach (default: the file's).")
@click.option("--resume", is_flag=True, help="Go on with the study in the results folder (its finished trials kept).")
@force_option
@quiet_option()
@guarded
def tune(study_file: str, out: Path | None, trials: int | None, resume: bool, force: bool, quiet: bool) -> None:
    """Search STUDY's filter entry's settings (Optuna) against the bound on common tuning runs,
    validate the best on runs the search never saw; write trials.csv, best.yaml and tune.md."""
    started = time.perf_counter()
    from radar_ekf.scenario.study_loading import load_study

    try:
        if trials is not None and not 1 <= trials <= 100_000:
            raise InputError("--trials", "", f"expected 1 to 100000, got {trials}")
        study, scenario, entry = load_study(Path(study_file))
        scenario = with_geometry_checked(scenario, study.scenario)
        target = out if out is not None else Path("results") / study.name
        check_writable(target)
        storage = target / STUDY_FILE
        if storage.exists() and not resume and not force:
            raise InputError(str(target), "", f"holds a study ({STUDY_FILE}); use --resume to go on with it, "
                             "or --force to start again")  # fmt: skip
        if resume and not storage.exists():
            raise InputError(str(target), "", f"holds no study to resume ({STUDY_FILE})")
    except InputError as exc:
        fail(exc.line())

    from radar_ekf.experiments.tuning import StudyInterrupted, run_study
    from radar_ekf.reports.tune import write_tune_results

    target.mkdir(parents=True, exist_ok=True)
    if force and not resume:
        storage.unlink(missing_ok=True)
    best = [math.inf]

    def heard(number: int, value: float, params: dict[str, float | int | str]) -> None:
        if not math.isnan(value):
            best[0] = min(best[0], value)
        if not quiet:
            what = "pruned" if math.isnan(value) else f"{value:.4g}"
            click.echo(f"  trial {number}: {what} (best {best[0]:.4g})", err=True)

    # Ctrl-C ends the study at the end of the running trial (Optuna's bookkeeping is not safe
    # against an interrupt inside it); a second one stops at once.
    stop = threading.Event()

    def on_interrupt(signum: int, frame: object) -> None:
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # (nohup, a background job): kept so
    previous = signal.getsignal(signal.SIGINT) if ignored else signal.signal(signal.SIGINT, on_interrupt)
    try:
        result = run_study(study, scenario, entry, storage, trials, resume, heard, stop.is_set)
    except StudyInterrupted as exc:
        exit_interrupted(f"interrupted: the {exc.finished} finished trials are kept in {storage}; --resume goes on")
    except KeyboardInterrupt:
        exit_interrupted(f"interrupted: the finished trials are kept in {storage}; --resume goes on")
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        write_tune_results(result, target)
    except OSError as exc:
        cannot_write(f"{target}: cannot write results", exc)
    if not quiet:
        click.echo(
            f"{study.name}: {len(result.trials)} trials in {time.perf_counter() - started:.1f} s; best "
            f"{result.best_value:.4g} on the tuning runs, {result.validation_objective['tuned']:.4g} on the "
            f"validation runs (untuned {result.validation_objective['untuned']:.4g}); wrote {target / 'tune.md'}"
        )
