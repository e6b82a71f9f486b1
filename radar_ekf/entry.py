"""The ``radar-ekf`` console script: the CLI, with Ctrl-C turned into exit code 130 and one
line even while the program is still starting (importing numpy, matplotlib, ...)."""

from __future__ import annotations

import os
import signal
import sys

from radar_ekf.errors import EXIT_INTERRUPTED, INTERRUPTED


def main() -> None:
    try:
        from radar_ekf.cli import main as cli

        cli()
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the one line, then exit 130: nothing can cut in
        sys.stderr.write(INTERRUPTED + "\n")
        sys.exit(EXIT_INTERRUPTED)
    finally:
        # The command is over, its results whole or absent. Python restores the default SIGINT
        # while it shuts down, so a Ctrl-C then would kill the process (-2) after complete
        # results; ignored (CPython leaves an ignored SIGINT ignored), the exit code stands.
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_as_module() -> None:
    """``python -m radar_ekf``: :func:`main`, but an interrupted command leaves by
    ``os._exit(130)`` (streams flushed, its results already whole or removed while unwinding).

    Under ``-m`` CPython (3.8 to 3.12 at least) kills the process with SIGINT at exit, exit code
    -2, whenever a KeyboardInterrupt once ended code run by string ``exec`` (dataclass and
    namedtuple creation, at import), even though it was caught: ``Py_RunMain`` checks a flag
    that ``run_eval_code_obj`` set. The console script, a file, takes another path."""
    try:
        main()
    except SystemExit as exc:
        if exc.code != EXIT_INTERRUPTED:
            raise
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)
