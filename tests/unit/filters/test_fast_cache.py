"""A compiled kernel cached before an edit to any file it is built from is compiled again
(numba alone checks only the kernel's own file; radar_ekf/filters/fast/__init__.py)."""

from __future__ import annotations

import os
from pathlib import Path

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
