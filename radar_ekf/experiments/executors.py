"""Where independent units of work run (sweep cells, the UKF's chunks of runs in compare): in
this process, in a local pool of worker processes (``--jobs J``), or on a Dask cluster
(``--cluster ADDRESS`` or ``--cluster local:N``).

Every path is a ``concurrent.futures.Executor`` (Dask's ``Client.get_executor()`` is one), so
the callers have a single loop: submit, then collect results as they complete. A unit's numbers
depend only on its inputs (seeds come from the root seed and the cell's index), never on where
or in which order it ran.

What travels per sweep cell: the cell out (its index, overrides, resolved scenario and hash, a
few kB) and the cell's summary record back (its rows of sweep.csv, a few kB); never per-step
arrays. Dask workers need the same radar-ekf version installed: every unit checks it.

Dask (``dask`` and ``distributed``) is an optional extra, ``pip install "radar-ekf[dask]"``;
only this module imports it, and only when ``--cluster`` is given.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

from radar_ekf.errors import InputError
from radar_ekf.experiments.arguments import DASK_EXTRA, LOCAL, check_cluster
from radar_ekf.version import __version__


def _limit_numba_threads() -> None:
    # One numba thread per worker: the workers already share out the cores. Set before numba is
    # imported in this process (a spawned pool worker), or at once if it already is (Dask).
    os.environ["NUMBA_NUM_THREADS"] = "1"


def _pool_worker_init() -> None:
    _limit_numba_threads()
    # Ctrl-C reaches the whole process group: the parent alone handles it (and stops us).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ClusterError(RuntimeError):
    """A unit failed on the cluster (a worker with other versions, a task Dask gave up on after
    its workers died repeatedly): reported in one line."""


# Versions that change the numbers: a worker with another of any of them is refused.
NUMERIC_PACKAGES = ("numpy", "scipy", "numba", "filterpy")


def numeric_versions() -> dict[str, str]:
    """radar-ekf's version and those of the packages that compute its numbers, here."""
    from importlib import metadata

    versions = {"radar-ekf": __version__}
    for name in NUMERIC_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def on_worker(function: Callable[..., Any], client_versions: dict[str, str], *args: Any) -> Any:
    """Run ``function(*args)`` on a Dask worker with the client's versions of radar-ekf and the
    numeric packages (else the numbers could differ), and one numba thread (several workers
    share a host's cores)."""
    mine = numeric_versions()
    different = [f"{k} {mine.get(k)} (client {v})" for k, v in client_versions.items() if mine.get(k) != v]
    if different:
        raise ClusterError("a worker has other versions than the client: " + ", ".join(different))
    import sys

    if "numba" in sys.modules:
        import numba

        numba.set_num_threads(1)
    else:
        _limit_numba_threads()
    return function(*args)


class DaskExecutor(Executor):
    """``Client.get_executor()`` with the version check and thread limit of :func:`on_worker`
    on every unit, and the client (and a ``local:N`` cluster) closed on shutdown."""

    def __init__(self, client: Any, cluster: Any = None) -> None:
        self.client = client
        self.cluster = cluster
        # pure=False: a retried or repeated submission is computed again, never served from the
        # scheduler's memory of an earlier identical task.
        self._inner = client.get_executor(pure=False)
        self._versions = numeric_versions()

    @property
    def workers(self) -> int:
        """Worker processes the scheduler knows now (at least 1)."""
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        if kwargs:
            raise TypeError("keyword arguments are not passed to Dask workers here")
        return self._inner.submit(on_worker, fn, self._versions, *args)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with contextlib.suppress(Exception):
            self._inner.shutdown(wait=wait)
        with contextlib.suppress(Exception):
            self.client.close()
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close()


def dask_executor(spec: str) -> DaskExecutor:
    """Connect to the scheduler at ``spec``, or start ``local:N``: a ``LocalCluster`` of N
    single-threaded worker processes (restarted by their nannies if they die)."""
    check_cluster(spec, "--cluster")
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # installed (check_cluster found it) but broken
        raise InputError("--cluster", "", f"Dask does not import here ({exc}); reinstall it: {DASK_EXTRA}") from None

    local = LOCAL.match(spec)
    if local is None:
        try:
            return DaskExecutor(Client(spec, timeout=30))  # type: ignore[no-untyped-call,unused-ignore]
        except OSError as exc:
            raise InputError("--cluster", "", f"cannot reach the Dask scheduler at {spec}: {exc}") from None
    cluster = LocalCluster(  # type: ignore[no-untyped-call,unused-ignore]
        n_workers=int(local["workers"]),
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.CRITICAL,  # a unit's failure is reported once, by the client
        env={"NUMBA_NUM_THREADS": "1"},
    )
    return DaskExecutor(Client(cluster), cluster)  # type: ignore[no-untyped-call,unused-ignore]


@contextlib.contextmanager
def executor_for(jobs: int = 1, cluster: str | None = None) -> Iterator[Executor | None]:
    """The executor of ``--jobs``/``--cluster``: None (run in this process) for one job and no
    cluster, a spawned process pool for ``jobs`` > 1, Dask for a cluster. Shut down on exit;
    an interrupted pool's workers are stopped at once rather than after their current unit."""
    if cluster is not None:
        executor: Executor = dask_executor(cluster)
    elif jobs > 1:
        # spawn: no fork of a process that may hold numba's threads
        executor = ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=_pool_worker_init)
    else:
        yield None
        return
    try:
        yield executor
    except BaseException:
        if isinstance(executor, ProcessPoolExecutor):
            for process in list(getattr(executor, "_processes", {}).values()):
                process.terminate()
        executor.shutdown(wait=False, cancel_futures=True)
        raise
    executor.shutdown(wait=True)


def result_of(future: Future[Any], cluster: str | None) -> Any:
    """``future.result()``; on a cluster any failure of the unit becomes a :class:`ClusterError`
    (one line for the user) rather than a worker-side traceback."""
    try:
        return future.result()
    except ClusterError:
        raise
    except Exception as exc:
        if cluster is None:
            raise
        raise ClusterError(f"a unit failed on the Dask cluster {cluster}: {type(exc).__name__}: {exc}") from exc


def worker_count(executor: Executor | None, jobs: int) -> int:
    """How many units can run at once: the Dask cluster's workers, or ``jobs``."""
    if isinstance(executor, DaskExecutor):
        return executor.workers
    return jobs if executor is not None else 1


def describe(jobs: int, cluster: str | None) -> str:
    """For run.json and messages: ``"1 process"``, ``"4 processes"``, ``"dask local:2"``."""
    if cluster is not None:
        return f"dask {cluster}"
    return "1 process" if jobs <= 1 else f"{jobs} processes"
