"""Interruption: Ctrl-C (SIGINT) and SIGKILL sent to real processes at random moments (a
fixed seed, a bounded count). Results are whole or absent; sweeps resume to the same bytes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import DATA, ROOT, SCENARIOS

pytestmark = pytest.mark.slow  # real processes signalled at random moments: ~50 s

SLOW = DATA / "sweeps" / "slow_filterpy.yaml"
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
KILL_TIMES = np.random.default_rng(20261212)  # where in a command's life the signals land


def folder_bytes(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != "run.json"}  # fmt: skip


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "radar_ekf", *args]


def default_sigint() -> None:
    """In the child: Ctrl-C as a terminal delivers it. A test runner started in the background
    by a non-interactive shell inherits SIGINT ignored, and Python keeps an ignored SIGINT."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def signal_after(command: list[str], delay: float, sig: int) -> subprocess.CompletedProcess[str]:
    process = subprocess.Popen(
        command, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint
    )
    time.sleep(delay)
    if process.poll() is None:
        process.send_signal(sig)
    stdout, stderr = process.communicate(timeout=120)
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def test_sigint_on_run_keeps_the_previous_results(tmp_path: Path) -> None:
    out = tmp_path / "s2"
    subprocess.run(cli("run", str(SCENARIOS / "s2.yaml"), "--out", str(out), "-q"), env=ENV, check=True)
    before = folder_bytes(out)
    interrupted = 0
    for delay in KILL_TIMES.uniform(0.3, 3.0, size=3):
        done = signal_after(cli("run", str(SCENARIOS / "s2.yaml"), "--out", str(out), "-q"), float(delay),
                            signal.SIGINT)  # fmt: skip
        assert done.returncode in (0, 130), done.stderr
        if done.returncode == 130:
            interrupted += 1
            lines = done.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("interrupted:"), done.stderr
        assert folder_bytes(out) == before, "the results folder is the old one or the new one, whole"
        assert not list(tmp_path.glob(".*.tmp")), "no staging folder is left behind"
    assert interrupted >= 1, "at least one signal landed while the run was working"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupted_sweeps_resume_to_identical_outputs(sig: int, tmp_path: Path) -> None:
    clean = tmp_path / "clean"
    subprocess.run(cli("sweep", str(SLOW), "--out", str(clean), "-q"), env=ENV, check=True, timeout=300)
    expected = folder_bytes(clean)
    for attempt, delay in enumerate(KILL_TIMES.uniform(0.8, 4.0, size=3)):
        out = tmp_path / f"cut-{attempt}"
        done = signal_after(cli("sweep", str(SLOW), "--out", str(out), "-q"), float(delay), sig)
        if sig == signal.SIGINT and done.returncode == 130:
            lines = done.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("interrupted:"), done.stderr
            if list((out / "cells").glob("cell-*.json")):  # a cell was kept: --resume is the way on
                assert "run again with --resume" in lines[0], done.stderr
            # else the signal came during start-up (a loaded machine), before any cell: nothing to resume
        assert done.returncode in (0, 130, -signal.SIGKILL), done.stderr
        if done.returncode != 0:
            assert not (out / "sweep.csv").exists() or folder_bytes(out)["sweep.csv"] == expected["sweep.csv"]
        subprocess.run(cli("sweep", str(SLOW), "--out", str(out), "--resume", "-q"), env=ENV, check=True, timeout=300)
        assert folder_bytes(out) == expected, f"attempt {attempt} (signal after {delay:.2f} s)"
