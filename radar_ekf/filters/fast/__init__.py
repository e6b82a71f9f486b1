"""The fast engine: numba kernels, one module per filter family (``ekf``, ``imm``), over the
shared compiled step (``steps``), small-matrix operations (``linalg``) and the marshalling of
setups into arrays (``marshal``). Imported only when the fast engine is used, so numba's
start-up is paid only then.

Every kernel is compiled with ``error_model="numpy"``: a division by zero gives inf or NaN, as
in NumPy, instead of raising inside the parallel loop (which would take the whole batch down);
the finite and determinant checks then stop only the run concerned. ``cache=True`` keeps the
compiled kernels on disk, so only the first call on a machine pays the compile time.

numba's on-disk cache (``cache=True``, in ``__pycache__`` beside these files) is invalidated
only when a kernel's *own* file changes, but each kernel compiles in the helpers of its sibling
modules, the constants of ``filters/base.py`` and ``filters/detector.py``, and ``filters/models.py``'s
``turn_coefficients`` and state sizes. So, on import, a cached kernel older than any of those
files is removed and compiled again: an edit to ``steps.py`` can never run with the old
compiled code.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

# With Intel's SVML installed (the icc_rt package), numba would compute the kernels' sin, cos
# and atan2 with it instead of libm, whose results the rest of the package shares
# (docs/numerical-contract.md). Read when numba is first imported, which is here.
os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")

from numba.core import event

from radar_ekf.filters import compile_notice

_HERE = Path(__file__).resolve().parent
KERNEL_SOURCES = (
    *sorted(_HERE.glob("*.py")),
    _HERE.parent / "base.py",
    _HERE.parent / "detector.py",
    _HERE.parent / "models.py",  # turn_coefficients and the state sizes are compiled in
    # a track's logic and GNN's costs; not the MHT's hypotheses, plain Python that no kernel compiles
    *sorted(p for p in (_HERE.parent.parent / "tracking").glob("*.py") if p.name != "mht.py"),
)


def drop_stale_kernels(cache_dir: Path, sources: Iterable[Path]) -> list[Path]:
    """Remove the numba cache files (``*.nbi`` index, ``*.nbc`` code) in ``cache_dir`` that are
    older than the newest of ``sources``; return those removed. Unwritable caches are left."""
    stamps = [p.stat().st_mtime for p in sources if p.is_file()]
    if not stamps or not cache_dir.is_dir():
        return []
    newest = max(stamps)
    removed = []
    for cached in sorted(cache_dir.glob("*.nb[ic]")):
        with contextlib.suppress(OSError):  # a read-only install, or another process removed it first
            if cached.stat().st_mtime < newest:
                cached.unlink()
                removed.append(cached)
    return removed


drop_stale_kernels(_HERE / "__pycache__", KERNEL_SOURCES)


KERNEL_NAMES = {"ekf": "EKF", "imm": "IMM", "ukf": "UKF"}


class _CompileAnnouncer(event.Listener):
    """numba's ``numba:compile`` events (a cache miss: a real compilation) of the batch kernels,
    forwarded to :mod:`radar_ekf.filters.compile_notice` with the kernel's name and state size.
    Only the outermost compilation of a thread is announced: the helpers it compiles are part
    of it."""

    def __init__(self) -> None:
        self.local = threading.local()

    def _depth(self) -> list[float]:
        if not hasattr(self.local, "started"):
            self.local.started = []
        started: list[float] = self.local.started
        return started

    @staticmethod
    def _name(data: dict[str, Any]) -> str:
        module = getattr(data["dispatcher"].py_func, "__module__", "").rsplit(".", 1)[-1]
        states = [len(arg) for arg in data.get("args", ()) if type(arg).__name__ == "UniTuple"]
        size = f" ({states[0]} states)" if states else ""
        return f"{KERNEL_NAMES.get(module, module)} kernel{size}"

    @staticmethod
    def _ours(data: dict[str, Any]) -> bool:
        """A kernel of this engine (not a plugin's or a user's own numba function)."""
        return str(getattr(data["dispatcher"].py_func, "__module__", "")).startswith(__name__ + ".")

    def on_start(self, ev: event.Event) -> None:
        started = self._depth()
        if not started and self._ours(ev.data):
            compile_notice.announce(self._name(ev.data), None)
        started.append(time.perf_counter())

    def on_end(self, ev: event.Event) -> None:
        started = self._depth()
        if started:
            began = started.pop()
            if not started and self._ours(ev.data) and not ev.is_failed:
                compile_notice.announce(self._name(ev.data), time.perf_counter() - began)


event.register("numba:compile", _CompileAnnouncer())  # type: ignore[no-untyped-call]


def kernel_cached(family: str, state_size: int) -> bool:
    """Whether numba's disk cache holds the batch kernel of ``family`` (``ekf``, ``imm``,
    ``ukf``) for a state of ``state_size``, compiled for this machine (its CPU name and
    features) from the code as it is now: numba's own index key (signature, CPU, code hash)
    recomputed for each signature the index holds. False when the cache cannot be read."""
    import importlib

    from numba.core import types

    try:
        module = importlib.import_module(f"{__name__}.{family}")
        dispatcher = module.BATCH_KERNEL
        cache = dispatcher._cache
        codegen = dispatcher.targetctx.codegen()
        marker = types.UniTuple(types.int64, state_size)  # type: ignore[no-untyped-call]
        for key in cache._cache_file._load_index():
            signature = key[0]
            sized = marker in signature or family == "ukf"
            if sized and cache._index_key(signature, codegen) == key:
                return True
    except Exception:  # a numba whose cache internals differ: then the kernel is compiled where it is used
        return False
    return False
