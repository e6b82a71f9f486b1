"""The ``radar-ekf`` group: one subcommand per module of this package. Each command parses
and checks its arguments (one line and exit 2 on bad input, before any work), calls the
library, and prints; no maths lives in the CLI."""

from __future__ import annotations

import click

from radar_ekf.cli.compare import compare
from radar_ekf.cli.data import simulate, track
from radar_ekf.cli.run import run
from radar_ekf.cli.sweep import sweep
from radar_ekf.cli.validate import schema, validate
from radar_ekf.version import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="radar-ekf")
def main() -> None:
    """Track a manoeuvring target from a moving radar with an EKF and a chi-square
    manoeuvre detector (Jahan et al.), and report convergence, consistency and plots."""


for command in (run, sweep, compare, simulate, track, validate, schema):
    main.add_command(command)
