"""The one error type the CLI turns into a one-line message and exit code 2."""

from __future__ import annotations

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report it
INTERRUPTED = "interrupted: nothing half-written was kept (results are written whole or not at all)"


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

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str, str]]:
        """Pickled by its three parts: an error raised in a worker process (a sweep cell's run)
        reaches the CLI whole, to be printed as its one line."""
        return (InputError, (self.source, self.path, self.message))

    def line(self) -> str:
        where = f"{self.source}: {self.path}" if self.path else self.source
        return printable(f"{where}: {self.message}")


def printable(text: str) -> str:
    """``text`` with every non-printable character (newlines, NEL, line separators, controls)
    escaped, so a hostile key or value cannot break the one-line message into several."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)


def shown(value: object, width: int = 40) -> str:
    """``repr(value)`` cut to ``width`` characters: a hostile cell of a megabyte is named, not
    printed whole in the one line."""
    text = repr(value)
    return text if len(text) <= width else f"{text[: width - 3]}... ({len(text)} characters)"
