"""The ``radar-ekf`` console script: the CLI, with Ctrl-C turned into exit code 130 and one
line even while the program is still starting (importing numpy, matplotlib, ...)."""

from __future__ import annotations

import sys

from radar_ekf.errors import EXIT_INTERRUPTED, INTERRUPTED


def main() -> None:
    try:
        from radar_ekf.cli import main as cli

        cli()
    except KeyboardInterrupt:
        sys.stderr.write(INTERRUPTED + "\n")
        sys.exit(EXIT_INTERRUPTED)
