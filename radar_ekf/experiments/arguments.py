"""The bounds of the arguments that every face takes (run counts, worker counts, run indices,
the cluster address, engine names), checked in one place before anything is computed, so the
CLI and the Python API refuse the same values with the same one-line message (an
:class:`InputError` whose source is the flag, ``--runs``, or the keyword argument, ``runs``).
The CLI's engine names and integer types are click's to check; the API checks them here."""

from __future__ import annotations

import importlib.util
import numbers
import re
import typing
from typing import Any

from radar_ekf.errors import InputError

MAX_RUNS = 1_000_000
MAX_JOBS = 256
MAX_RUN_INDEX = 999_999
ENGINES = ("fast", "filterpy")
LOCAL = re.compile(r"^local:(?P<workers>\d+)$")
ADDRESS = re.compile(r"^(?:(?:tcp|tls|inproc|ucx|ws|wss)://)?[A-Za-z0-9_.\-\[\]:]+:\d+$")
DASK_EXTRA = 'pip install "radar-ekf[dask]"'


def check_cluster(spec: str, where: str = "cluster") -> None:
    """Refuse a malformed ``--cluster`` value, or one given without the Dask extra, in one line."""
    if not isinstance(spec, str):
        raise InputError(where, "", f"expected a scheduler address (tcp://host:8786) or local:N, got {spec!r}")
    local = LOCAL.match(spec)
    if local is not None and not 1 <= int(local["workers"]) <= 1024:
        raise InputError(where, "", f"expected local:N with 1 <= N <= 1024 workers, got {spec!r}")
    if local is None and not ADDRESS.match(spec):
        raise InputError(where, "", f"expected a scheduler address (tcp://host:8786) or local:N, got {spec!r}")
    # Looked up, not imported: only experiments/executors.py imports Dask, and only when used.
    if importlib.util.find_spec("distributed") is None:
        raise InputError(where, "", f"needs Dask, which is not installed: {DASK_EXTRA}")


def _whole_number(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def check_runs(runs: Any, where: str = "runs") -> int:
    """A number of Monte Carlo runs, 1 to :data:`MAX_RUNS`."""
    if not _whole_number(runs) or not 1 <= runs <= MAX_RUNS:
        raise InputError(where, "", f"expected a number of runs from 1 to {MAX_RUNS}, got {runs!r}")
    return int(runs)


def check_chunk_runs(chunk: Any, where: str = "chunk_runs") -> int | None:
    """Runs a Monte Carlo holds in memory at a time: 1 to :data:`MAX_RUNS`, or None (by memory)."""
    if chunk is None:
        return None
    if not _whole_number(chunk) or not 1 <= chunk <= MAX_RUNS:
        raise InputError(where, "", f"expected a number of runs per chunk from 1 to {MAX_RUNS}, got {chunk!r}")
    return int(chunk)


def check_jobs(jobs: Any, where: str = "jobs") -> int:
    """A number of worker processes, 1 to :data:`MAX_JOBS`."""
    if not _whole_number(jobs) or not 1 <= jobs <= MAX_JOBS:
        raise InputError(where, "", f"expected 1 to {MAX_JOBS} worker processes, got {jobs!r}")
    return int(jobs)


def check_run_index(run: Any, where: str = "run") -> int:
    """Which seeded run (run i draws from ``SeedSequence(seed)`` child i): 0 to :data:`MAX_RUN_INDEX`."""
    if not _whole_number(run) or not 0 <= run <= MAX_RUN_INDEX:
        raise InputError(where, "", f"expected 0 to {MAX_RUN_INDEX}, got {run!r}")
    return int(run)


def check_engine(engine: Any, where: str = "engine", choices: typing.Sequence[str] = ENGINES) -> str:
    """An engine name: the reference (``filterpy``) or the compiled one (``fast``)."""
    if not isinstance(engine, str) or engine not in choices:
        raise InputError(where, "", f"expected one of: {', '.join(choices)}; got {engine!r}")
    return engine


def check_workers(
    jobs: int | None,
    cluster: str | None,
    unset_jobs: int | None,
    jobs_where: str = "jobs",
    cluster_where: str = "cluster",
) -> None:
    """Where the work runs: ``jobs`` local processes or the Dask cluster ``cluster``, not both
    (``jobs`` left at ``unset_jobs``, its default where it is given, when ``cluster`` is)."""
    if jobs is not None or unset_jobs is not None:  # None is "not given" only where that is the default
        check_jobs(jobs, jobs_where)
    if cluster is not None:
        if jobs != unset_jobs:
            raise InputError(cluster_where, "", f"expected either {jobs_where} or {cluster_where}, not both")
        check_cluster(cluster, cluster_where)
