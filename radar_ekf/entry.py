"""The ``radar-ekf`` console script: the CLI, with Ctrl-C turned into exit code 130 and one
line even while the program is still starting (importing numpy, matplotlib, ...)."""

from __future__ import annotations

import atexit
import os
import signal
import sys

from radar_ekf.errors import EXIT_INTERRUPTED, INTERRUPTED


def main() -> None:
    try:
        from radar_ekf.cli import common
        from radar_ekf.cli import main as cli

        common.OWN_PROCESS = True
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
    ``os._exit(130)`` after the atexit handlers (its results are already whole or removed: the
    staged folders and executors are cleaned up while the exception unwinds).

    Under ``-m``, CPython's ``Py_RunMain`` ends the process by SIGINT (exit code -2) when its
    "unhandled KeyboardInterrupt" flag is set, and the flag was set at times although our
    handler had caught the interrupt and printed its line: 8 of 160 SIGINTs sent at random
    moments of a sweep ended so (1 of 30 in the code before this layout); 0 of 100 since. The
    console script, a file, takes another path and never showed it."""
    try:
        main()
    except SystemExit as exc:
        if exc.code != EXIT_INTERRUPTED:
            raise
        # What os._exit would skip and matters: the atexit handlers (multiprocessing's release
        # of a stopped pool's semaphores, Dask's client close) and buffered output.
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)
