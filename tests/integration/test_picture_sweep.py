"""``radar-ekf sweep`` of a picture (experiments/picture_sweep.py): one row per cell, tracker and
quantity; a cell is the picture's ``compare`` with the sweep's seed and the cell's overrides,
figure for figure; what a single target's sweep has and a picture's has not is one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import SCENARIOS


def sweep_file(folder: Path, **changes: object) -> Path:
    data = {"schema_version": 1, "name": "small", "base": str(SCENARIOS / "crossing.yaml"),
            "grid": {"radar.p_detect": [0.9, 0.8]}, "runs": 2, "seed": 7, "filters": ["gnn", "jpda"],
            **changes}  # fmt: skip
    path = folder / "small.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def test_a_cell_is_the_pictures_compare_with_the_sweeps_seed(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    result = CliRunner().invoke(main, ["sweep", str(sweep_file(tmp_path)), "--out", str(out)])
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "sweep.csv")
    assert len(frame) == 2 * 2 * 9 and set(frame["tracker"]) == {"gnn", "jpda"}
    for name in ("sweep.md", "sweep.png", "run.json"):
        assert (out / name).stat().st_size > 0
    result = CliRunner().invoke(main, ["compare", str(SCENARIOS / "crossing.yaml"), "--runs", "2", "--set", "seed=7",
                                       "--set", "radar.p_detect=0.8", "--out", str(tmp_path / "c")])  # fmt: skip
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "c" / "compare.csv")
    for tracker in ("gnn", "jpda"):
        cell = frame[(frame["cell"] == 1) & (frame["tracker"] == tracker)].set_index("quantity")["value"]
        mine = table[table["tracker"] == tracker]
        gospa = mine[(mine["quantity"] == "gospa") & (mine["statistic"] == "mean")]["value"].iloc[0]
        swaps = mine[mine["quantity"] == "swaps"]["value"].sum()
        per_hour = mine[(mine["quantity"] == "false_tracks") & (mine["statistic"] == "per_hour")]["value"].iloc[0]
        # floating point: the same sums in another order
        np.testing.assert_allclose([cell["gospa"], cell["swaps"], cell["false_tracks_per_hour"]],
                                   [gospa, swaps, per_hour], rtol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    ("args", "changes", "words"),
    [
        (["--jobs", "2"], {}, "--jobs: not read for a sweep of a picture"),
        ([], {"filters": ["gnn", "nope"]}, "filters[1]: unknown tracker 'nope'"),
        ([], {"grid": {"radar.p_detcet": [0.9]}}, "grid.radar.p_detcet: unknown key"),
        ([], {"grid": {"radar.p_detect": [1.5]}}, "grid (cell 0: radar.p_detect=1.5) radar.p_detect"),
    ],
    ids=["jobs", "tracker", "key", "value"],
)
def test_what_a_picture_sweep_cannot_take_is_one_line(tmp_path: Path, args: list[str], changes: dict[str, object],
                                                      words: str) -> None:  # fmt: skip
    out = tmp_path / "sweep"
    result = CliRunner().invoke(main, ["sweep", str(sweep_file(tmp_path, **changes)), "--out", str(out), *args])
    assert result.exit_code == 2 and words in result.stderr and result.stderr.count("\n") == 1, result.stderr
    assert not out.exists()


def test_a_text_value_on_the_grid(tmp_path: Path) -> None:
    """A grid of a tracker's logic (text, not a number) runs and is tabled and drawn."""
    out = tmp_path / "sweep"
    path = sweep_file(tmp_path, grid={"trackers[0].logic": ["history", "score"]}, runs=1, filters=["gnn"])
    result = CliRunner().invoke(main, ["sweep", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "| score |" in (out / "sweep.md").read_text(encoding="utf-8")


def test_validate_checks_a_picture_sweep_as_one(tmp_path: Path) -> None:
    """`radar-ekf validate` reads a sweep of a picture through the picture's schema: the bundled
    ones pass, and a tracker the picture lacks or a cell that breaks it is one line, exit 2."""
    good = CliRunner().invoke(main, ["validate", str(SCENARIOS / "crossing-sweep.yaml"), str(sweep_file(tmp_path))])
    assert good.exit_code == 0, good.output
    cases = (({"filters": ["gnn", "nope"]}, "filters[1]: unknown tracker 'nope'"),
             ({"grid": {"radar.p_detect": [0.9, 1.5]}}, "grid (cell 1: radar.p_detect=1.5)"))
    for changes, words in cases:
        result = CliRunner().invoke(main, ["validate", str(sweep_file(tmp_path, **changes))])
        assert result.exit_code == 2 and result.output.count("\n") == 1 and words in result.output, result.output
