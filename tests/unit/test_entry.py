"""The console script: ``python -m radar_ekf`` is ``radar-ekf``, and Ctrl-C is one line and
exit code 130 even while the program is still starting."""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Iterator

import pytest

import radar_ekf
import radar_ekf.cli
import radar_ekf.cli.common
from radar_ekf import entry
from radar_ekf.errors import EXIT_INTERRUPTED, INTERRUPTED


def test_python_m_radar_ekf_is_the_command() -> None:
    done = subprocess.run([sys.executable, "-m", "radar_ekf", "--version"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"radar-ekf, version {radar_ekf.__version__}"


@pytest.fixture
def sigint_restored(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """entry.main() marks the process as the CLI's own and leaves SIGINT ignored (the process is
    about to exit); the test runner is neither, afterwards."""
    monkeypatch.setattr(radar_ekf.cli.common, "OWN_PROCESS", False)  # restored to it on teardown
    before = signal.getsignal(signal.SIGINT)
    yield
    signal.signal(signal.SIGINT, before)


def test_ctrl_c_while_starting_is_one_line_and_exit_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], sigint_restored: None
) -> None:
    def interrupted() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(radar_ekf.cli, "main", interrupted)
    with pytest.raises(SystemExit) as exited:
        entry.main()
    assert exited.value.code == EXIT_INTERRUPTED
    assert capsys.readouterr().err == INTERRUPTED + "\n"
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN, "a second Ctrl-C cannot cut into the exit"


def test_an_interrupted_module_run_exits_130_with_one_line() -> None:
    """``python -m radar_ekf``'s way out of an interrupted command (entry.run_as_module: atexit
    handlers, then os._exit(130)) keeps the exit code and the one line. Why it exists is a
    race under ``-m`` measured by many signals at random moments, not a unit test's business."""
    code = (
        "import radar_ekf.cli, radar_ekf.entry as e\n"
        "def interrupted(): raise KeyboardInterrupt\n"
        "radar_ekf.cli.main = interrupted\n"
        "e.run_as_module()\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == EXIT_INTERRUPTED, done.stderr
    assert done.stderr == INTERRUPTED + "\n"
