"""Every ``radar-ekf`` command shown in a code block of the README or the user guide (docs/)
runs as written and exits 0, so the guide cannot rot. docs/api.md's Python is executed by
test_api_docs.py. Each command runs in a fresh process from a folder holding a copy of
``scenarios/``, ``examples/``, ``data/`` and ``studies/``, as a user's clone would, with the example plugin installed
(into a folder of its own) for the commands that use it."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.slow  # about a minute: two comparisons, a sweep, the paper's two runs

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# A command naming a machine of the user's own cannot run here as written: the Dask tests
# (tests/integration/test_dask.py) run the same sweep on a LocalCluster's address.
PLACEHOLDER = re.compile(r"\bHOST\b")


def shown_commands() -> list[tuple[str, str]]:
    """(page, command) for each line of a fenced code block that starts with ``radar-ekf ``,
    its trailing ``# comment`` dropped."""
    found = []
    for page in PAGES:
        inside = False
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.startswith("```"):
                inside = not inside
                continue
            command = line.split("  #", 1)[0].strip()
            if inside and command.startswith("radar-ekf ") and not re.search(r"\b[A-Z]+\.\.\.|\[", command):
                found.append((page.relative_to(ROOT).as_posix(), command))
    return sorted(set(found))


def test_the_guide_shows_commands() -> None:
    commands = [command for _, command in shown_commands()]
    assert "radar-ekf run scenarios/s1.yaml scenarios/s2.yaml" in commands
    assert any(command.startswith("radar-ekf compare") for command in commands)


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    folder = tmp_path_factory.mktemp("clone")
    for name in ("scenarios", "examples", "data", "studies"):
        shutil.copytree(ROOT / name, folder / name)
    site = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site),
                    str(ROOT / "examples" / "plugin")], check=True)  # fmt: skip
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    return folder, env


@pytest.mark.parametrize(("page", "command"), shown_commands(), ids=lambda value: value)
def test_a_shown_command_runs_as_written(user_folder: tuple[Path, dict[str, str]], page: str, command: str) -> None:
    if PLACEHOLDER.search(command):
        pytest.skip("names the user's own cluster (tests/integration/test_dask.py runs it on a LocalCluster)")
    folder, env = user_folder
    words = shlex.split(command)
    if words[1] == "track" and not (folder / words[2]).exists():  # the file a simulate shown before it writes
        makes = [c for p, c in shown_commands() if p == page and c.startswith("radar-ekf simulate") and words[2] in c]
        assert makes, f"{page}: {command} reads {words[2]}, which no command shown on the page writes"
        subprocess.run([sys.executable, "-m", "radar_ekf", *shlex.split(makes[0])[1:]], cwd=folder, env=env,
                       check=True, capture_output=True, timeout=600)  # fmt: skip
    done = subprocess.run([sys.executable, "-m", "radar_ekf", *words[1:]], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, f"{page}: {command}\n{done.stderr[-2000:]}"
