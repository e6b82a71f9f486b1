"""The one error type the CLI turns into a one-line message and exit code 2."""

from __future__ import annotations


class InputError(Exception):
    """Bad user input: names the file, the dotted path of the field and what was expected.

    ``str(error)`` is the single line the CLI prints, e.g.
    ``scenarios/s2.yaml: radar.sigma_range_m: expected a number > 0, got -10``.
    """

    def __init__(self, source: str, path: str, message: str) -> None:
        self.source = source
        self.path = path
        self.message = message
        super().__init__(self.line())

    def line(self) -> str:
        where = f"{self.source}: {self.path}" if self.path else self.source
        return f"{where}: {self.message}"
