"""What every command shares: exit codes, the one-line failure, the checks made before any
work (an output folder that can be written and may be replaced), the command line recorded in
run.json, Ctrl-C as exit 130, and the option declarations used by more than one command.

Bad input of any kind ends in one line on stderr (``error: FILE: field.path: expected ...``)
and exit code 2, before anything is written.
"""

from __future__ import annotations

import errno
import functools
import io
import math
import os
import signal
import sys
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from radar_ekf.errors import EXIT_INTERRUPTED, INTERRUPTED, InputError
from radar_ekf.experiments.results_folder import held_results, held_results_line
from radar_ekf.files.atomic import write_text_atomic

F = TypeVar("F", bound=Callable[..., Any])
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


def fail(message: str) -> typing.NoReturn:
    """Bad input: one line on stderr, exit code 2."""
    click.echo(f"error: {message}", err=True)
    sys.exit(EXIT_BAD_INPUT)


def fail_run(message: str) -> typing.NoReturn:
    """A failure that is not the input's (a cluster's unit failed): one line, exit code 1."""
    click.echo(f"error: {message}", err=True)
    sys.exit(EXIT_FAILED)


def check_writable(out: Path) -> None:
    """Refuse an output folder that cannot be created or written, before any work is done."""
    probe = out.resolve()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(str(out), "", f"cannot create the results folder: {probe} is not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(str(out), "", f"cannot create the results folder: {probe} is not writable")
    if out.exists() and not out.is_dir():
        raise InputError(str(out), "", "exists and is not a folder")


def with_geometry_checked(scenario: Any, source: str) -> Any:
    """The scenario, once its truth is known to stay clear of the observer (experiments/geometry_check.py) and
    its largest allocation to fit in memory (experiments/memory.py)."""
    from radar_ekf.experiments.geometry_check import geometry_problems
    from radar_ekf.experiments.memory import memory_problems

    for path, message in geometry_problems(scenario) + memory_problems(scenario):
        raise InputError(source, path, message)
    return scenario


def check_chunk_memory(scenario: Any, chunk_runs: int | None) -> None:
    """``--chunk-runs`` refused, before any work, when its chunk would not fit in memory here."""
    from radar_ekf.experiments.memory import memory_problems

    for path, message in memory_problems(scenario, chunk_runs):
        raise InputError(path, "", message)


def command_line() -> list[str]:
    """The command being run, rebuilt from what click parsed: the arguments, then every option
    that differs from its default, in declaration order. run.json records it the same way
    whether the command came from a shell or from a test runner."""
    ctx = click.get_current_context()
    args = ["radar-ekf", ctx.info_name or ""]
    for param in ctx.command.params:
        value = ctx.params.get(param.name or "")
        if isinstance(param, click.Argument):
            args += [str(v) for v in (value if isinstance(value, tuple) else (value,))]
            continue
        if value == param.default or value in (None, False, ()):
            continue
        flag = max(param.opts, key=len)
        if isinstance(param, click.Option) and param.is_flag:
            args.append(flag)
        else:
            for item in value if param.multiple else (value,):
                args += [flag, f"{item:g}" if isinstance(item, float) else str(item)]
    return args


def check_replaceable(out: Path, kind: str, name: str, force: bool) -> None:
    """Refuse to replace a folder that is not this run's earlier results, unless --force.

    ``run`` and ``track`` replace their results folder whole: a folder holding anything else
    (another scenario's results, or files that are not radar-ekf results at all) could be lost.
    """
    if force or not out.is_dir() or not any(out.iterdir()):
        return
    held = held_results(out)
    if held == (kind, name):
        return
    raise InputError(str(out), "", f"holds {held_results_line(held, 'this run')}; use --force to replace the folder, "
                     "or another --out")  # fmt: skip


def disk_full(exc: OSError) -> bool:
    return exc.errno in (errno.ENOSPC, errno.EDQUOT)


def cannot_write(what: str, exc: OSError) -> typing.NoReturn:
    """A failed write: the disk running full is the machine's (exit 1), anything else (a
    read-only or vanished folder) the user's path (exit 2); one line either way."""
    if disk_full(exc):
        fail_run(f"{what}: the disk is full ({exc.strerror}); nothing half-written was kept")
    fail(f"{what} ({exc.strerror or exc})")


OWN_PROCESS = False  # set by entry.main: the command is the whole process, about to exit


def exit_interrupted(message: str = INTERRUPTED) -> typing.NoReturn:
    """Ctrl-C: one line, exit code 130. When the command is the whole process, a second Ctrl-C
    cannot cut in before the exit (an in-process caller, a test or a notebook, keeps its own)."""
    if OWN_PROCESS:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    click.echo(message, err=True)
    sys.exit(EXIT_INTERRUPTED)


def guarded(command: F) -> F:
    """Bad input found during the work is one line and exit code 2, as before it; Ctrl-C ends
    the command with exit code 130 and one line, not click's "Aborted!"; running
    out of memory or disk anywhere in it ends in one line naming what ran out and exit code 1
    (results folders are staged, so none is left half-written)."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from radar_ekf.cli.progress import announce_compilation

        stop_announcing = announce_compilation(bool(kwargs.get("quiet", False)))
        try:
            return command(*args, **kwargs)
        except InputError as exc:  # found only once the work began (a run that cannot start): still one line
            fail(str(exc))
        except KeyboardInterrupt:
            exit_interrupted()
        except MemoryError as exc:
            detail = str(exc) or "an allocation failed"
            fail_run(f"out of memory ({detail}); nothing half-written was kept")
        except OSError as exc:
            if not disk_full(exc):
                raise
            where = f" writing {exc.filename}" if exc.filename else ""
            fail_run(f"the disk is full{where} ({exc.strerror}); nothing half-written was kept")
        finally:
            stop_announcing()

    return typing.cast(F, wrapper)


def report_options(whose: str) -> Callable[[F], F]:
    """--report and --report-every, shared by run and track."""

    def decorate(command: F) -> F:
        command = click.option(
            "--report-every", "report_every", type=float, default=0.0, show_default=True, metavar="S",
            help="At most one report line every S seconds (0: every update).",
        )(command)  # fmt: skip
        return click.option(
            "--report", "report", type=click.Path(dir_okay=False, path_type=Path), default=None,
            help=f"Also write the track report (JSON lines) {whose} to this file.",
        )(command)  # fmt: skip

    return decorate


def check_report_options(report: Path | None, every: float) -> None:
    if not (math.isfinite(every) and every >= 0.0):
        raise InputError("--report-every", "", f"expected seconds >= 0, got {every:g}")
    if report is not None:
        check_writable(report.parent if str(report.parent) else Path("."))
        if report.exists() and report.is_dir():
            raise InputError(str(report), "", "is a folder, expected a file name for the report")


def write_report(path: Path, t: Any, observer: Any, track: Any, updated: Any, origin: Any, every: float) -> None:
    from radar_ekf.reports.track import write_track_report

    lines = io.StringIO()
    write_track_report(lines, t, observer, track, updated, origin, every)
    try:
        write_text_atomic(path, lines.getvalue())  # whole or not at all, like the results folders
    except OSError as exc:
        cannot_write(f"{path}: cannot write the report", exc)


# ----------------------------------------------------------------------------- shared options

force_option = click.option("--force", is_flag=True, help="Replace an output folder that holds other results or files.")
overrides_option = click.option(
    "--set", "overrides", multiple=True, metavar="PATH=VALUE",
    help="Override a scenario field, e.g. --set radar.sigma_range_m=20 (repeatable).",
)  # fmt: skip


def quiet_option(help: str = "Print nothing on success.") -> Callable[[F], F]:
    return click.option("--quiet", "-q", is_flag=True, help=help)


def out_folder_option(help: str) -> Callable[[F], F]:
    """--out DIR: a results folder."""
    return click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path), default=None, help=help)


chunk_runs_option = click.option(
    "--chunk-runs", "chunk_runs", type=int, default=None, metavar="N",
    help="Runs simulated and filtered at a time (memory; the results do not depend on it). "
    "Default: as many as fit in about 100 MB.",
)  # fmt: skip


def cluster_option(help: str) -> Callable[[F], F]:
    return click.option("--cluster", "cluster", default=None, metavar="ADDRESS", help=help)
