"""``radar-ekf compare`` of a picture of many targets: the folder it writes, numbers that do
not depend on the chunking, and the two engines' figures equal to floating point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import SCENARIOS

CROSSING = SCENARIOS / "crossing.yaml"


def compare(out: Path, *extra: str) -> pd.DataFrame:
    result = CliRunner().invoke(main, ["compare", str(CROSSING), "--runs", "4", "--out", str(out), *extra])
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / "compare.csv")


def test_compare_writes_the_picture_and_its_figures(tmp_path: Path) -> None:
    table = compare(tmp_path / "a")
    names = {"east-1", "south-1", "shallow", "pair-a", "pair-b", "turner", "passer"}
    assert set(table["tracker"]) == {"gnn", "gnn-score", "gnn-ct", "gnn-imm", "jpda", "jpda-imm", "mht", "mht-imm",
                                     "true-association"}  # fmt: skip
    assert set(table["target"]) - {"all"} == names
    for quantity in ("gospa", "gospa_localisation", "gospa_missed", "gospa_false", "false_tracks", "completeness",
                     "time_to_first_track", "held_within_5_scans", "breaks", "swaps", "position_rmse",
                     "position_bound", "velocity_rmse_over_bound"):  # fmt: skip
        assert quantity in set(table["quantity"]), quantity
    ratios = table[table["quantity"].str.endswith("_rmse_over_bound")]["value"]
    assert len(ratios) == 9 * 7 * 2 and (ratios > 0).all() and np.isfinite(ratios).all()
    for name in ("compare.md", "compare.json", "gospa.csv", "gospa.png", "map.png", "tracks.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0
    steps = pd.read_csv(tmp_path / "a" / "gospa.csv")
    # the parts add up to GOSPA^2 scan by scan for one run; for the mean over runs, they add up
    # to the mean of GOSPA^2, which is at least the square of the mean GOSPA (Jensen)
    # (floating point: gospa.csv keeps 7 significant digits, 5e-7 relative, 1e-6 once squared)
    parts = steps[["localisation", "missed", "false"]].sum(axis=1)
    assert (parts >= steps["gospa"] ** 2 * (1 - 2e-6)).all()


def test_the_numbers_do_not_depend_on_the_chunking(tmp_path: Path) -> None:
    whole = compare(tmp_path / "a")
    chunked = compare(tmp_path / "b", "--chunk-runs", "1")
    pd.testing.assert_frame_equal(whole, chunked)


@pytest.mark.slow
def test_both_engines_give_the_same_figures(tmp_path: Path) -> None:
    """Floating point: the engines' states agree to 1e-10 m, so every figure to 1e-9 relative."""
    fast = compare(tmp_path / "fast")
    reference = compare(tmp_path / "reference", "--engine", "filterpy")
    assert (fast[["tracker", "quantity", "target", "statistic"]] == reference[["tracker", "quantity", "target",
                                                                               "statistic"]]).all().all()  # fmt: skip
    np.testing.assert_allclose(fast["value"], reference["value"], rtol=1e-9, atol=1e-9)
