"""The ``radar-ekf`` group: one subcommand per module of this package. Each command parses
and checks its arguments (one line and exit 2 on bad input, before any work), calls the
library, and prints; no maths lives in the CLI."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import click

from radar_ekf.cli.compare import compare
from radar_ekf.cli.data import simulate, track
from radar_ekf.cli.plugins import plugins
from radar_ekf.cli.run import run
from radar_ekf.cli.sweep import sweep
from radar_ekf.cli.tune import tune
from radar_ekf.cli.validate import schema, validate
from radar_ekf.version import __version__


class OneLineErrors(click.Group):
    """click's group, but a usage error (an unknown option, ``--runs abc``, a missing FILE) is
    one line on stderr and exit code 2, as every other bad input is, not click's three."""

    def main(  # one signature where click declares two overloads
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except click.UsageError as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # no command at all: the help, as click shows it
                exc.show()
                sys.exit(exc.exit_code)
            where = exc.ctx.command_path if exc.ctx is not None else "radar-ekf"
            click.echo(f"error: {where}: {exc.format_message()} (see --help)", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("Aborted!", err=True)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


@click.group(cls=OneLineErrors, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="radar-ekf")
def main() -> None:
    """Track a manoeuvring target from a moving radar with an EKF and a chi-square
    manoeuvre detector (Jahan et al.), and report convergence, consistency and plots."""


for command in (run, sweep, compare, tune, simulate, track, validate, schema, plugins):
    main.add_command(command)
