"""A compiled kernel cached before an edit to any file it is built from is compiled again
(numba alone checks only the kernel's own file; radar_ekf/filters/fast/__init__.py)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from radar_ekf.filters.fast import KERNEL_SOURCES, drop_stale_kernels


def _file(path: Path, mtime: float) -> Path:
    path.write_text("x", encoding="utf-8")
    os.utime(path, (mtime, mtime))
    return path


def test_caches_older_than_any_source_are_removed(tmp_path: Path) -> None:
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    kernel_file = _file(tmp_path / "ekf.py", 1000.0)
    helper_file = _file(tmp_path / "steps.py", 3000.0)  # edited after the kernel was cached
    stale = [
        _file(cache / "ekf._filter_runs-163.py311.nbi", 2000.0),
        _file(cache / "ekf._filter_runs-163.py311.1.nbc", 2000.0),
    ]
    fresh = _file(cache / "imm._imm_runs-192.py311.nbi", 4000.0)
    other = _file(cache / "ekf.cpython-311.pyc", 10.0)  # Python's own bytecode is not ours to touch

    removed = drop_stale_kernels(cache, [kernel_file, helper_file])

    assert removed == sorted(stale)
    assert not any(p.exists() for p in stale)
    assert fresh.exists() and other.exists()


def test_nothing_to_do_without_a_cache(tmp_path: Path) -> None:
    assert drop_stale_kernels(tmp_path / "no-cache", [_file(tmp_path / "a.py", 1.0)]) == []


def test_the_kernels_sources_include_their_helpers_and_constants() -> None:
    names = {p.name for p in KERNEL_SOURCES}
    assert {"ekf.py", "imm.py", "steps.py", "linalg.py", "marshal.py", "base.py", "detector.py"} <= names
    assert all(p.is_file() for p in KERNEL_SOURCES)


def test_kernels_are_known_cached_or_not(tmp_path: Path) -> None:
    """kernel_cached reads numba's own index: true for a kernel that has run here (the EKF's,
    run first), false in an empty cache (a fresh process with NUMBA_CACHE_DIR pointing there)."""
    import subprocess
    import sys

    from radar_ekf.experiments.filter_runs import run_filter, scenario_filter
    from radar_ekf.experiments.simulation import simulate_batch
    from radar_ekf.filters.fast import kernel_cached
    from radar_ekf.scenario.loading import load_scenario
    from tests.conftest import ROOT, SCENARIOS

    scenario = load_scenario(SCENARIOS / "s2.yaml")
    run_filter(scenario, simulate_batch(scenario, [0]), scenario_filter(scenario, "adaptive_q"), "fast")
    assert kernel_cached("ekf", 6)
    code = "from radar_ekf.filters.fast import kernel_cached; print(kernel_cached('ekf', 6), kernel_cached('imm', 7))"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "empty"), PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["False", "False"]


def test_nothing_is_compiled_in_workers_when_the_kernels_are_cached(monkeypatch: pytest.MonkeyPatch) -> None:
    from radar_ekf.experiments import kernel_warmup
    from radar_ekf.experiments.filter_choice import resolved_filters
    from radar_ekf.scenario.loading import load_scenario
    from tests.conftest import SCENARIOS

    scenario = load_scenario(SCENARIOS / "s2-compare.yaml")
    chosen = resolved_filters(scenario)
    keys = {kernel_warmup.kernel_key(r) for r in chosen}
    assert keys == {("ekf", 6), ("ekf", 7), ("imm", 6), ("imm", 7), ("ukf", 6)}

    def no_pool(*args: object) -> None:
        raise AssertionError("a worker pool was started")

    monkeypatch.setattr(kernel_warmup, "executor_for", no_pool)
    monkeypatch.setattr("radar_ekf.filters.fast.kernel_cached", lambda family, size: True)
    kernel_warmup.compile_kernels(scenario, chosen, "fast", 2)  # all cached: no pool
    monkeypatch.setattr("radar_ekf.filters.fast.kernel_cached", lambda family, size: family == "imm")
    kernel_warmup.compile_kernels(scenario, chosen, "filterpy", 2)  # the reference engine needs no kernel
    kernel_warmup.compile_kernels(scenario, [r for r in chosen if r.kind == "imm"], "fast", 2)  # IMMs cached
    monkeypatch.setattr("radar_ekf.filters.fast.kernel_cached", lambda family, size: False)
    kernel_warmup.compile_kernels(scenario, chosen, "fast", 1)  # --jobs 1: one process, this one
