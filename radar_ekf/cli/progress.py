"""Progress of long commands on stderr: click's progress bar (position, ETA, what runs now),
shown only when stderr is a terminal and the command is not ``--quiet``. The experiments
report ``(done, total, what)`` through a plain callback and know nothing of terminals."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TextIO

import click


class TerminalProgress:
    """The experiments' progress callback, drawn as a bar. Units already done at the first call
    (sweep cells kept by ``--resume``) are left out of the bar, so the ETA counts fresh work."""

    def __init__(
        self, label: str, detail: Callable[[int, int], str] | None = None, stream: TextIO | None = None
    ) -> None:
        self.label = label
        self.detail = detail
        self.stream = stream if stream is not None else sys.stderr
        self.bar: Any = None
        self.first_done = 0

    @classmethod
    def on_terminal(
        cls, label: str, quiet: bool, detail: Callable[[int, int], str] | None = None, stream: TextIO | None = None
    ) -> TerminalProgress | None:
        """A bar on ``stream`` (stderr) if it is a terminal and the command is not quiet, else None."""
        stream = stream if stream is not None else sys.stderr
        return cls(label, detail, stream) if not quiet and stream.isatty() else None

    def __call__(self, done: int, total: int, now: str = "") -> None:
        if self.bar is None:
            if done >= total:
                return  # nothing left to do (every sweep cell reused): no bar
            self.first_done = done
            label = f"{self.label} ({done} reused)" if done else self.label
            self.bar = click.progressbar(
                length=max(total - done, 1), label=label, file=self.stream, show_pos=True, show_eta=True,
                item_show_func=lambda item: item, width=30,
            )  # fmt: skip
            self.bar.__enter__()
        shown = self.detail(done, total) if self.detail is not None else ""
        current = " ".join(part for part in (shown, now) if part) or None
        steps = done - self.first_done - self.bar.pos
        if steps:
            self.bar.update(steps, current)
        else:  # a new unit starts: click redraws only on a step, so show its name now
            self.bar.current_item = current
            self.bar.render_progress()

    def close(self) -> None:
        """End the bar's line (and show the cursor again): on success, failure or Ctrl-C."""
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None


def announce_compilation(quiet: bool, stream: TextIO | None = None) -> Callable[[], None]:
    """On a terminal (and not ``--quiet``), one line when a fast-engine kernel starts compiling
    and one when it is done: the first run on a machine compiles each kernel once (10-25 s
    each), later runs load them from numba's cache. Returns the call that stops it."""
    from radar_ekf.filters import compile_notice

    stream = stream if stream is not None else sys.stderr
    if quiet or not stream.isatty():
        return lambda: None

    def show(kernel: str, seconds: float | None) -> None:
        if seconds is None:
            message = (f"compiling the fast engine's {kernel} for this machine "
                       "(once: later runs load the compiled code from numba's cache)")  # fmt: skip
        else:
            message = f"compiled the fast engine's {kernel} in {seconds:.1f} s"
        click.echo(f"\r\033[K{message}", file=stream)

    return compile_notice.listen(show)
