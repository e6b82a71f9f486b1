"""Running out of memory or disk ends in one line naming what ran out, exit code 1, no
traceback, and no half-written results folder. Both are real: an address-space limit the
Monte Carlo cannot fit in, and a tmpfs too small for a run's figures, mounted in a private
mount namespace (``unshare -m``) so it vanishes with the command."""

from __future__ import annotations

import errno
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import ROOT, SCENARIOS

pytestmark = pytest.mark.slow  # real processes under resource limits
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
ADDRESS_SPACE = 3 << 30  # 3 GiB: the program starts; one chunk of 20 000 runs (~8 GiB) does not fit


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def test_a_chunk_past_the_address_space_is_refused_before_any_work(tmp_path: Path) -> None:
    """Memory known before it is spent (experiments/memory.py): the chunk is refused, exit 2."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    out = tmp_path / "s2"
    command = [sys.executable, "-m", "radar_ekf", "run", str(SCENARIOS / "s2.yaml"), "--runs", "20000"]
    command += ["--chunk-runs", "20000", "--out", str(out)]  # memory by chunk: ask for a chunk too large
    done = subprocess.run(command, env=ENV, preexec_fn=limit, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 2, done.stderr
    line = one_line(done.stderr)
    assert line.startswith("error: --chunk-runs: expected at most ") and "ulimit -v" in line, line
    assert not out.exists() and list(tmp_path.iterdir()) == [], "nothing was written"


def test_out_of_memory_reached_anyway_is_one_line_and_exit_1(tmp_path: Path) -> None:
    """With the check told of no limit (as where the machine's memory cannot be read), the
    address space is really exhausted: one line, exit 1, nothing written."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    out = tmp_path / "s2"
    blind = ("import math, sys, radar_ekf.experiments.memory as m; m.memory_available = lambda: (math.inf, 'none'); "
             "from radar_ekf.entry import main; sys.argv[0] = 'radar-ekf'; main()")  # fmt: skip
    command = [sys.executable, "-c", blind, "run", str(SCENARIOS / "s2.yaml"), "--runs", "20000"]
    command += ["--chunk-runs", "20000", "--out", str(out)]
    done = subprocess.run(command, env=ENV, preexec_fn=limit, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 1, done.stderr
    line = one_line(done.stderr)
    assert line.startswith("error: out of memory (") and "nothing half-written was kept" in line, line
    assert not out.exists() and list(tmp_path.iterdir()) == [], "nothing was written"


def peak_rss_mib(*args: str) -> float:
    """Peak resident memory (MiB) of one ``radar-ekf`` process, measured by a parent of its own
    (RUSAGE_CHILDREN holds the largest child so far, so each measurement needs a fresh parent)."""
    probe = (
        "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    done = subprocess.run([sys.executable, "-c", probe, sys.executable, "-m", "radar_ekf", *args], env=ENV,
                          capture_output=True, text=True, timeout=300, check=True)  # fmt: skip
    return int(done.stdout.split()[-1]) / 1024


def test_monte_carlo_memory_does_not_grow_with_the_runs(tmp_path: Path) -> None:
    """Ten times the runs, the same peak memory up to the per-run summaries (a few hundred
    bytes a run): 3000 runs of s2 kept whole would need ~1.2 GB more than 300 do."""
    base = ["run", str(SCENARIOS / "s2.yaml"), "-q", "--force"]
    few = peak_rss_mib(*base, "--runs", "300", "--out", str(tmp_path / "few"))
    many = peak_rss_mib(*base, "--runs", "3000", "--out", str(tmp_path / "many"))
    assert many - few < 60, f"peak RSS {few:.0f} MiB at 300 runs, {many:.0f} MiB at 3000"


def private_mounts() -> str | None:
    """Why a private tmpfs cannot be had here (no unshare, or no right to a mount namespace)."""
    if shutil.which("unshare") is None:
        return "needs unshare (util-linux)"
    done = subprocess.run(["unshare", "-m", "true"], capture_output=True, text=True, check=False)
    return None if done.returncode == 0 else f"unshare -m refused: {done.stderr.strip()}"


def test_disk_full_is_one_line_exit_1_and_leaves_nothing(tmp_path: Path) -> None:
    refused = private_mounts()
    if refused is not None:
        pytest.skip(refused)
    mount = tmp_path / "tiny"
    mount.mkdir()
    script = (
        'mount -t tmpfs -o size=256k tmpfs "$1" || exit 97; '
        '"$2" -m radar_ekf run "$3" --out "$1/s2"; code=$?; ls -A "$1"; exit $code'
    )
    command = ["unshare", "-m", "sh", "-c", script, "sh", str(mount), sys.executable, str(SCENARIOS / "s2.yaml")]
    done = subprocess.run(command, env=ENV, capture_output=True, text=True, timeout=300, check=False)
    if done.returncode == 97:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    assert done.returncode == 1, done.stderr
    line = one_line(done.stderr)
    assert "the disk is full" in line and "nothing half-written was kept" in line, line
    assert done.stdout.strip() == "", f"left on the full disk: {done.stdout}"


def test_disk_full_during_a_sweep_keeps_the_finished_cells(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The sweep writes each finished cell; the disk filling up on the third is one line."""
    import radar_ekf.experiments.sweep as sweep_module

    real = sweep_module.write_text_atomic
    calls = []

    def fills_up(path: Path, text: str) -> None:
        calls.append(path)
        if len(calls) > 3:  # the marker, then two cells
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        real(path, text)

    monkeypatch.setattr(sweep_module, "write_text_atomic", fills_up)
    out = tmp_path / "sweep"
    arguments = ["sweep", str(SCENARIOS / "s2-noise-sweep.yaml"), "--runs", "2", "--out", str(out)]
    result = CliRunner().invoke(main, arguments)
    assert result.exit_code == 1, result.output
    line = one_line(result.stderr)
    assert "the disk is full" in line and "2 of 5 finished cells are kept" in line and "--resume" in line, line
    assert len(list((out / "cells").glob("cell-*.json"))) == 2, "the cells finished before stay for --resume"
    assert not (out / "sweep.csv").exists()
