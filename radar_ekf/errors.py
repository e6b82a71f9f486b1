"""The one error type the CLI turns into a one-line message and exit code 2."""

from __future__ import annotations

from pathlib import Path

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


def read_input_text(path: Path, what: str, encoding: str = "utf-8") -> str:
    """The text of a user's input file; a missing, unreadable or non-UTF-8 file is an
    :class:`InputError` naming it (``what``: "a YAML file", "a CSV file")."""
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(source, "", "no such file") from None
    except IsADirectoryError:
        raise InputError(source, "", f"is a directory, expected {what}") from None
    except OSError as exc:
        raise InputError(source, "", f"cannot read file ({exc.strerror})") from None
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise InputError(source, "", f"not UTF-8 text (bad byte at offset {exc.start})") from None
