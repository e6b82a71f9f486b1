"""Atomic writes: the old result or the new one, whole, whatever lands mid-write."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import typing
from pathlib import Path

import pytest

from radar_ekf.files import atomic
from tests.conftest import ROOT


@pytest.fixture
def ctrl_c_as_a_terminal_sends_it() -> typing.Iterator[None]:
    """Python's own SIGINT handler for the test: a runner started in the background by a
    non-interactive shell inherits SIGINT ignored, which atomic.interrupts_held rightly keeps
    (nothing would be raised after the swap)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_ctrl_c_between_the_two_renames_is_held_until_the_new_folder_is_in(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ctrl_c_as_a_terminal_sends_it: None
) -> None:
    final = tmp_path / "results"
    final.mkdir()
    (final / "table.csv").write_text("old")
    real_replace = os.replace
    calls: list[str] = []

    def replace_then_ctrl_c(src: str | Path, dst: str | Path) -> None:
        real_replace(src, dst)
        calls.append(Path(dst).name)
        if len(calls) == 1:  # the old folder is aside, the new one not yet in: the worst moment
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(atomic.os, "replace", replace_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt), atomic.staged_directory(final) as stage:
        (stage / "table.csv").write_text("new")
    assert len(calls) == 2 and calls[0].startswith(".results.") and calls[1] == "results", "the swap finished first"
    assert (final / "table.csv").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["results"], "no backup or staging folder is left"


def test_sigterm_during_the_swap_waits_for_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGTERM is held like Ctrl-C. A handler stands in for its default action (ending the
    process, re-sent by os.kill once the swap is over) so the test process survives to look."""
    received: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda signum, _frame: received.append(signum))
    try:
        final = tmp_path / "results"
        final.mkdir()
        real_replace = os.replace

        def replace_then_term(src: str | Path, dst: str | Path) -> None:
            real_replace(src, dst)
            os.kill(os.getpid(), signal.SIGTERM)
            assert not received, "held until the swap is over"

        monkeypatch.setattr(atomic.os, "replace", replace_then_term)
        with atomic.staged_directory(final) as stage:
            (stage / "table.csv").write_text("new")
        assert received == [signal.SIGTERM], "delivered once, after the swap"
        assert (final / "table.csv").read_text() == "new"
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_backup_left_by_a_killed_process_does_not_block_the_next(tmp_path: Path) -> None:
    final = tmp_path / "results"
    final.mkdir()
    stale = tmp_path / f".results.{os.getpid()}.old"  # the old fixed name, from a reused pid
    stale.mkdir()
    (stale / "table.csv").write_text("from a killed process")
    with atomic.staged_directory(final) as stage:
        (stage / "table.csv").write_text("new")
    assert (final / "table.csv").read_text() == "new"


def test_a_failed_rename_puts_the_old_folder_back(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    final = tmp_path / "results"
    final.mkdir()
    (final / "table.csv").write_text("old")
    real_replace = os.replace

    def fail_on_the_new_folder(src: str | Path, dst: str | Path) -> None:
        if Path(src).name.endswith(".tmp"):
            raise OSError(28, "No space left on device")
        real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", fail_on_the_new_folder)
    with pytest.raises(OSError, match="No space"), atomic.staged_directory(final) as stage:
        (stage / "table.csv").write_text("new")
    assert (final / "table.csv").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["results"]


def test_stale_temporaries_of_named_files_only_are_removed(tmp_path: Path) -> None:
    atomic.write_bytes_atomic(tmp_path / "sweep.csv", b"a,b\n")
    planted = [".sweep.csv.k2x_9qab.tmp", ".cell-0001-ab.json.abcdefgh.tmp"]
    kept = [".notes.txt.abcdefgh.tmp", ".sweep.csv.short.tmp", "sweep.csv"]
    for name in planted + kept[:2]:
        (tmp_path / name).write_text("cut short")
    removed = atomic.remove_stale_temporaries(tmp_path, re.compile(r"sweep\.csv|cell-.*\.json"))
    assert removed == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(kept)
    assert (tmp_path / "sweep.csv").read_bytes() == b"a,b\n"


def test_a_default_sigterm_ends_the_process_after_the_swap(tmp_path: Path) -> None:
    """The default action itself, in a child process: it ends by SIGTERM, new folder in place."""
    child = f"""
import os, signal
from pathlib import Path
from radar_ekf.files import atomic
real = os.replace
def replace_then_term(src, dst):
    real(src, dst)
    os.kill(os.getpid(), signal.SIGTERM)
atomic.os.replace = replace_then_term
final = Path({str(tmp_path / "results")!r})
final.mkdir()
with atomic.staged_directory(final) as stage:
    (stage / "table.csv").write_text("new")
print("not reached")
"""
    done = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))  # fmt: skip
    assert done.returncode == -signal.SIGTERM, done.stderr
    assert "not reached" not in done.stdout
    assert (tmp_path / "results" / "table.csv").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["results"]
