"""Who is told when a fast-engine kernel compiles: numba compiles a kernel on its first call on
a machine (then loads it from its disk cache), which takes 10-25 s a kernel with nothing else
to show for it. ``filters/fast`` announces each kernel's compilation here; a face (the CLI on a
terminal) listens. No numba here, so a listener costs nothing to install."""

from __future__ import annotations

from collections.abc import Callable

# listener(kernel, seconds): seconds is None when the compilation starts, its duration when done
CompileListener = Callable[[str, float | None], None]
_listeners: list[CompileListener] = []


def listen(listener: CompileListener) -> Callable[[], None]:
    """Tell ``listener`` of every kernel compilation from now on; returns the call that stops it."""
    _listeners.append(listener)

    def stop() -> None:
        if listener in _listeners:
            _listeners.remove(listener)

    return stop


def announce(kernel: str, seconds: float | None) -> None:
    """A kernel starts compiling (``seconds`` None) or has compiled in ``seconds``. A listener
    that fails (a closed terminal) is left out: a notice must never stop a compilation."""
    for listener in list(_listeners):
        try:
            listener(kernel, seconds)
        except Exception:  # noqa: S112 - the notice is a courtesy; the compilation goes on
            continue
