"""The ``radar-ekf`` command line, one module per command: ``run``, ``sweep``, ``compare``,
``data`` (``simulate`` and ``track``), ``validate`` (``validate`` and ``schema``), over
``common`` (exit codes, checks before work, shared options); ``app`` assembles the group.
The only package that imports click."""

from radar_ekf.cli.app import main

__all__ = ["main"]
