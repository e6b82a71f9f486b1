"""The fast engine's kernels compiled side by side, in worker processes, before a comparison
first needs them.

numba compiles a kernel on its first call on a machine (then loads it from its disk cache) and
one process compiles one kernel at a time: a first ``compare`` of nine filters, whose five
kernels take 10-25 s each, spends most of its time compiling. Each family of kernels (EKF,
IMM, UKF) compiles in a worker process of its own that filters one run with each (numba writes
the results to the shared cache), as many at once as there are cores and ``--jobs`` allow, the
longest first; the comparison then loads them all. The sizes of one family (the CV and the CT
EKF, say) share numba's index file, which numba rewrites without a lock: they compile one
after the other in one worker, so two processes never write one index.
Nothing changes a number: a worker only fills the cache, and a kernel loaded from the cache is
the one the process would have compiled. When the cache already holds them all (the usual
case), this costs the reading of three small index files."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Sequence

from radar_ekf.experiments.executors import executor_for
from radar_ekf.experiments.filter_choice import ResolvedFilter, engine_for
from radar_ekf.filters import compile_notice
from radar_ekf.filters.models import DIM_CT, DIM_X
from radar_ekf.scenario.schema import Scenario

# Relative compile times (measured: the IMM's kernel takes twice an EKF's), longest first.
COMPILE_WEIGHT = {"imm": 2.0, "ekf": 1.0, "ukf": 0.9}


def kernel_key(resolved: ResolvedFilter) -> tuple[str, int] | None:
    """The compiled kernel a filter runs on the fast engine: its family and state size (each
    size is a kernel of its own, marshal.size_marker); None for a plugin (no fast engine)."""
    if resolved.kind == "plugin":
        return None
    if resolved.imm is not None:
        return ("imm", resolved.imm.state_dim)
    if resolved.kind == "ukf":
        return ("ukf", DIM_X)
    return ("ekf", DIM_X if resolved.turn is None else DIM_CT)


def _fill_cache(scenario: Scenario, family: Sequence[ResolvedFilter]) -> None:
    """In a worker: one run filtered with each filter of ``family`` on the fast engine, one
    after the other (their kernels compiled and written to numba's cache)."""
    from radar_ekf.experiments.filter_runs import run_filter
    from radar_ekf.experiments.simulation import simulate_batch

    batch = simulate_batch(scenario, [0])
    for resolved in family:
        run_filter(scenario, batch, resolved, "fast", warm_up=False)


def compile_kernels(scenario: Scenario, filters: Sequence[ResolvedFilter], engine: str, jobs: int) -> None:
    """Compile, in up to ``jobs`` worker processes at once, the kernels of ``filters`` (on
    ``engine``) that numba's cache lacks for this machine; nothing when fewer than two are
    missing or only one process may run (a worker would only add its start-up). A worker that
    fails leaves its kernel to be compiled here, as without this step."""
    chosen: dict[tuple[str, int], ResolvedFilter] = {}
    for resolved in filters:
        key = kernel_key(resolved)
        if key is not None and engine_for(resolved, engine) == "fast":
            chosen.setdefault(key, resolved)
    if len(chosen) < 2:
        return
    from radar_ekf.filters.fast import kernel_cached

    missing = [key for key in chosen if not kernel_cached(*key)]
    families: dict[str, list[ResolvedFilter]] = {}
    for family, size in sorted(missing, key=lambda k: k[1]):
        families.setdefault(family, []).append(chosen[(family, size)])
    order = sorted(families, key=lambda f: -COMPILE_WEIGHT[f] * len(families[f]))  # the longest first
    processes = min(jobs, len(os.sched_getaffinity(0)), len(order))
    if processes < 2:
        return
    what = f"{len(missing)} kernels (in {processes} worker processes)"
    compile_notice.announce(what, None)
    started = time.perf_counter()
    with executor_for(processes) as pool:
        assert pool is not None
        parts = [pool.submit(_fill_cache, scenario, families[family]) for family in order]
        for part in parts:
            # A worker's failure leaves its kernel to this process, which reports a real error itself.
            with contextlib.suppress(Exception):
                part.result()
    compile_notice.announce(what, time.perf_counter() - started)
