"""``radar-ekf tune``: a filter entry's settings searched against the bound (experiments/tuning.py)."""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from pathlib import Path

import click

from radar_ekf.cli.common import (
    cannot_write,
    check_writable,
    cluster_option,
    exit_interrupted,
    fail,
    fail_run,
    force_option,
    guarded,
    out_folder_option,
    quiet_option,
    with_geometry_checked,
)
from radar_ekf.cli.progress import TerminalProgress
from radar_ekf.errors import InputError
from radar_ekf.experiments.arguments import check_workers
from radar_ekf.experiments.results_folder import held_results, held_results_line
from radar_ekf.experiments.study_storage import META_FILE, STUDY_FILE, check_results, check_storage, meta_text
from radar_ekf.files.atomic import staged_directory, write_text_atomic


@click.command()
@click.argument("study_file", metavar="STUDY")
@out_folder_option("Results folder (default: results/<study name>/), which holds the study (study.db).")
@click.option("--trials", type=int, default=None, metavar="N", help="Finished trials to reach (default: the file's).")
@click.option("--resume", is_flag=True, help="Go on with the study in the results folder (its finished trials kept).")
@click.option("--jobs", "jobs", type=int, default=1, show_default=True,
              help="Worker processes: trials in rounds of this many (the same trials for the same N).")  # fmt: skip
@cluster_option(
    "Run the trials on a Dask cluster: a scheduler address (tcp://host:8786) or local:N "
    '(N local worker processes), in rounds as wide as its workers. Needs pip install "radar-ekf[dask]".'
)
@force_option
@quiet_option("No progress bar, no line per trial and no summary line.")
@guarded
def tune(
    study_file: str, out: Path | None, trials: int | None, resume: bool, jobs: int, cluster: str | None,
    force: bool, quiet: bool,
) -> None:  # fmt: skip
    """Search STUDY's filter entry's settings (Optuna) against the bound on common tuning runs,
    validate the best on runs the search never saw; write trials.csv, best.yaml and tune.md."""
    started = time.perf_counter()
    from radar_ekf.experiments.filter_choice import default_filters
    from radar_ekf.scenario.study_loading import load_study

    try:
        if trials is not None and not 1 <= trials <= 100_000:
            raise InputError("--trials", "", f"expected 1 to 100000, got {trials}")
        check_workers(jobs, cluster, 1, "--jobs", "--cluster")
        study, scenario, entry = load_study(Path(study_file), default_filters)
        scenario = with_geometry_checked(scenario, study.scenario)
        from radar_ekf.experiments.memory import kept_runs_problems

        # Every worker process keeps its own copy of the tuning runs (a cluster's workers are elsewhere).
        for where, message in kept_runs_problems(scenario, study.runs, jobs if cluster is None else 1):
            raise InputError(study_file, where, message)
        target = out if out is not None else Path("results") / study.name
        check_writable(target)
        if resume and force:
            raise InputError("--force", "", "starts the study again in the folder replaced whole and --resume goes "
                             "on with the folder's study: not both")  # fmt: skip
        from radar_ekf.experiments.tuning_study import definition

        defined = definition(study, scenario, entry)
        storage = target / STUDY_FILE
        if not force:
            check_study_folder(target, study.name, defined, resume)
    except InputError as exc:
        fail(exc.line())

    from radar_ekf.experiments.executors import ClusterError
    from radar_ekf.experiments.study_storage import finished_trials
    from radar_ekf.experiments.tuning_study import StudyInterrupted, run_study
    from radar_ekf.reports.tune import write_tune_results

    take_folder(target, study.name, defined, force)
    wanted = study.trials if trials is None else trials
    best = [math.inf]
    progress = TerminalProgress.on_terminal(f"{study.name}: trials", quiet, lambda done, total: f"best {best[0]:.4g}")
    heard_trials = [0]

    def heard(number: int, value: float | None, params: dict[str, float | int | str]) -> None:
        # On a terminal a bar (trials done, best so far); in a log a line per trial.
        if value is not None:
            best[0] = min(best[0], value)
        heard_trials[0] += 1
        if progress is not None:
            progress(min(heard_trials[0] + already, wanted), wanted)
        elif not quiet:
            what = "pruned" if value is None else f"{value:.4g}"
            click.echo(f"  trial {number}: {what} (best {best[0]:.4g})", err=True)

    try:
        already, best[0] = finished_trials(storage, study.name) if resume else (0, math.inf)  # the bar goes on
    except InputError as exc:
        fail(exc.line())
    if progress is not None:
        progress(min(already, wanted), wanted)
    # Ctrl-C ends the study at the end of the running round of trials (Optuna's bookkeeping is not safe
    # against an interrupt inside it); a second one stops at once.
    stop = threading.Event()

    def on_interrupt(signum: int, frame: object) -> None:
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # (nohup, a background job): kept so
    previous = signal.getsignal(signal.SIGINT) if ignored else signal.signal(signal.SIGINT, on_interrupt)
    try:
        try:
            result = run_study(study, scenario, entry, storage, trials, resume, heard, stop.is_set, jobs, cluster)
        finally:
            if progress is not None:
                progress.close()  # the bar's line ends before any message
    except StudyInterrupted as exc:
        exit_interrupted(f"interrupted: the {exc.finished} finished trials are kept in {storage}; --resume goes on")
    except KeyboardInterrupt:
        exit_interrupted(f"interrupted: the finished trials are kept in {storage}; --resume goes on")
    except InputError as exc:
        fail(exc.line())
    except ClusterError as exc:
        fail_run(f"{exc}; the finished trials are kept in {storage}; --resume goes on")
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        write_tune_results(result, target)
    except OSError as exc:
        cannot_write(f"{target}: cannot write results", exc)
    except KeyboardInterrupt:  # each file is whole or absent; the study is complete in study.db
        exit_interrupted(f"interrupted while writing the results: the study is kept in {storage}; --resume "
                         "writes them")  # fmt: skip
    if not quiet:
        tuned, untuned = result.best.validation_values[0], result.untuned.validation_values[0]
        pareto = len(study.objectives) > 1
        front = f"a Pareto front of {result.front_size}, {len(result.chosen)} validated; first" if pareto else "best"
        click.echo(
            f"{study.name}: {len(result.trials)} trials in {time.perf_counter() - started:.1f} s; {front} "
            f"{result.best.tuning_values[0]:.4g} on the tuning runs, {tuned:.4g} on the validation runs "
            f"(untuned {untuned:.4g}); wrote {target / 'tune.md'}"
        )


def check_study_folder(target: Path, name: str, defined: str, resume: bool) -> None:
    """Refuse, touching nothing, a folder that is not the study ``name``'s (of the digest
    ``defined``): another command's results, another study's results (tune.json, tune.md,
    best.yaml), a study.db that is not this study's storage (read without writing), and without
    ``resume`` a study.db at all; with ``resume``, a folder without one."""
    held = held_results(target)
    if held is not None and held[0] != "tune":
        raise InputError(str(target), "", f"holds {held_results_line(held, 'this study')}; use --force to replace "
                         "the folder, or another --out")  # fmt: skip
    check_results(target, name, defined)
    storage = target / STUDY_FILE
    if not os.path.lexists(storage):
        if resume:
            raise InputError(str(target), "", f"holds no study to resume ({STUDY_FILE})")
        return
    check_storage(storage, name, defined)
    if not resume:
        raise InputError(str(target), "", f"holds a study ({STUDY_FILE}); use --resume to go on with it, "
                         "or --force to start again")  # fmt: skip


def take_folder(target: Path, name: str, defined: str, force: bool) -> None:
    """The folder made the study's: tune.json names it (so its results stay its own once
    study.db is gone). ``force``: the folder replaced whole by one holding only that (its old
    contents set aside and removed once the new one is in place; a folder that cannot be
    replaced is one line, exit 2, and is left as it was)."""
    meta = meta_text(name, defined)
    try:
        if force and target.is_dir() and any(target.iterdir()):
            with staged_directory(target) as stage:
                write_text_atomic(stage / META_FILE, meta)
            return
        target.mkdir(parents=True, exist_ok=True)
        path = target / META_FILE
        if not (path.is_file() and path.read_text(encoding="utf-8", errors="replace") == meta):
            write_text_atomic(path, meta)
    except OSError as exc:
        cannot_write(f"{target}: cannot {'replace' if force else 'write'} the results folder", exc)
