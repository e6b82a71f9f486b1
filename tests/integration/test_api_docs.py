"""docs/api.md's worked example runs as written (so the documentation cannot rot), and the
public names are exported from radar_ekf."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

import radar_ekf
from tests.conftest import ROOT

pytestmark = pytest.mark.slow  # the whole docs/api.md walk-through, compare included: ~30 s

DOC = ROOT / "docs" / "api.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)


def test_worked_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every ```python block, in order, in one namespace, from a folder with a copy of scenarios/."""
    blocks = python_blocks(DOC.read_text(encoding="utf-8"))
    assert len(blocks) >= 6
    shutil.copytree(ROOT / "scenarios", tmp_path / "scenarios")
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), namespace)  # our own documentation
    assert (tmp_path / "rmse.png").stat().st_size > 10_000
    assert (tmp_path / "noise-sweep" / "cells").is_dir()


def test_public_names_are_exported_and_documented() -> None:
    text = DOC.read_text(encoding="utf-8")
    for name in radar_ekf.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(radar_ekf, name)
        assert obj.__doc__, name
        if name not in ("InputError", "Scenario", "Run", "MonteCarlo", "Comparison"):
            assert f"`{name}(" in text, f"{name} is not in docs/api.md's table"
    with pytest.raises(AttributeError):
        radar_ekf.no_such_name  # noqa: B018
