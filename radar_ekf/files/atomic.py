"""Atomic writes: a crash or Ctrl-C never leaves a half-written table that looks complete.

A results folder is built in a hidden sibling temporary folder and renamed into place; the
previous folder, if any, is moved aside first and removed only after the rename succeeded.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, an fsync and a
    rename: a reader (or a crash) sees the old file or the new one, never part of one. A process
    killed outright (SIGKILL) can leave the temporary ``.NAME.XXXXXXXX.tmp`` behind; a folder
    written in place clears those with :func:`remove_stale_temporaries`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), 0o666 & ~_umask())  # mkstemp makes 0600; use the usual mode
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically (:func:`write_bytes_atomic`)."""
    write_bytes_atomic(path, text.encode("utf-8"))


def remove_stale_temporaries(folder: Path, names: re.Pattern[str]) -> int:
    """Remove the temporary files :func:`write_bytes_atomic` left in ``folder`` for files whose
    name ``names`` matches fully (a process SIGKILLed while writing them); return how many.

    Only for a folder that one process writes at a time (a sweep's, which ``--resume`` reopens):
    another writer's temporary file would be taken from under it."""
    removed = 0
    if not folder.is_dir():
        return removed
    for entry in folder.iterdir():
        match = _TEMPORARY.fullmatch(entry.name)
        if match and names.fullmatch(match.group(1)) and entry.is_file():
            with contextlib.suppress(FileNotFoundError):
                entry.unlink()
                removed += 1
    return removed


_TEMPORARY = re.compile(r"\.(.+)\.[A-Za-z0-9_]{8}\.tmp")  # mkstemp's prefix .NAME. + 8 characters + suffix


@contextlib.contextmanager
def staged_directory(final: Path) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``final``; on success it replaces ``final``.

    On any exception the temporary folder is removed and ``final`` is left as it was. The swap
    (old folder aside, new one in, old one removed) runs with Ctrl-C held until it is over: an
    interrupt between its two renames would otherwise leave neither folder in place.
    """
    final = final.resolve()
    final.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
    try:
        staging.chmod(0o777 & ~_umask())  # mkdtemp makes 0700; the results folder is an ordinary one
        yield staging
        with interrupts_held():
            _swap_in(staging, final)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _swap_in(staging: Path, final: Path) -> None:
    """Rename ``staging`` onto ``final``; a failed rename puts the old ``final`` back. The old
    folder goes aside under a fresh name (an empty folder a rename may replace), so a backup
    left by an earlier killed process never blocks this one."""
    backup = None
    if final.exists():
        backup = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".old", dir=final.parent))
        try:
            os.replace(final, backup)
        except BaseException:
            backup.rmdir()
            raise
    try:
        os.replace(staging, final)
    except BaseException:
        if backup is not None:
            os.replace(backup, final)
        raise
    if backup is not None:
        shutil.rmtree(backup, ignore_errors=True)


HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)  # Ctrl-C, and a polite kill


@contextlib.contextmanager
def interrupts_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM for the body and deliver them once it is over (main thread
    only, where Python runs signal handlers; elsewhere the body runs as it is)."""
    if threading.current_thread() is not threading.main_thread() or any(
        signal.getsignal(s) is None for s in HELD_SIGNALS
    ):
        yield  # None: a handler not installed from Python, which cannot be put back
        return
    received: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _frame: received.append(signum)) for s in HELD_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for signum in dict.fromkeys(received):
            held = previous[signal.Signals(signum)]
            if callable(held):
                held(signum, None)  # Python's default SIGINT handler: KeyboardInterrupt, now
            elif held == signal.SIG_DFL:
                os.kill(os.getpid(), signum)
