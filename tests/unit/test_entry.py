"""The console script: ``python -m radar_ekf`` is ``radar-ekf``, and Ctrl-C is one line and
exit code 130 even while the program is still starting."""

from __future__ import annotations

import subprocess
import sys

import pytest

import radar_ekf
import radar_ekf.cli
from radar_ekf import entry
from radar_ekf.errors import EXIT_INTERRUPTED, INTERRUPTED


def test_python_m_radar_ekf_is_the_command() -> None:
    done = subprocess.run([sys.executable, "-m", "radar_ekf", "--version"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"radar-ekf, version {radar_ekf.__version__}"


def test_ctrl_c_while_starting_is_one_line_and_exit_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(radar_ekf.cli, "main", interrupted)
    with pytest.raises(SystemExit) as exited:
        entry.main()
    assert exited.value.code == EXIT_INTERRUPTED
    assert capsys.readouterr().err == INTERRUPTED + "\n"
