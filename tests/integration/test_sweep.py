"""radar-ekf sweep: outputs, determinism across worker counts, resume, kill-and-resume."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import DATA, ROOT, SCENARIOS

TINY = DATA / "sweeps" / "tiny.yaml"
SLOW = DATA / "sweeps" / "slow_filterpy.yaml"


def invoke(*args: str) -> object:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def outputs(folder: Path) -> dict[str, bytes]:
    """Every output but run.json (which records the wall time and the command)."""
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "run.json"
    }


@pytest.fixture(scope="module")
def tiny_one_job(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "one"
    result = invoke("sweep", str(TINY), "--out", str(out))
    assert result.exit_code == 0, result.output
    assert "tiny: 6 cells (0 reused) x 4 runs" in result.stdout
    return out


def test_sweep_writes_its_tables_and_plots(tiny_one_job: Path) -> None:
    names = {p.name for p in tiny_one_job.iterdir()}
    assert names == {
        "cells",
        "sweep.csv",
        "sweep.md",
        "run.json",
        "sweep_convergence.png",
        "sweep_rmse.png",
        "sweep_consistency.png",
    }
    frame = pd.read_csv(tiny_one_job / "sweep.csv")
    assert len(frame) == 6 * 2 * 2 * 4  # cells x filters x phases x (3 parameters + solution)
    assert {
        "radar.sigma_range_m",
        "detector.alpha",
        "duration_s",
        "median_s",
        "p10_s",
        "p90_s",
        "converged_fraction",
        "position_rmse_m",
        "anees_inside_fraction",
        "false_alarm_rate",
        "detection_rate",
    } <= set(frame.columns)
    assert sorted(frame["cell"].unique()) == list(range(6))
    assert len(list((tiny_one_job / "cells").glob("cell-*.json"))) == 6
    assert "| radar.sigma_range_m | detector.alpha | duration_s | Filter |" in (tiny_one_job / "sweep.md").read_text()


@pytest.mark.slow  # a process pool of 2 workers
def test_jobs_do_not_change_the_numbers(tiny_one_job: Path, tmp_path: Path) -> None:
    result = invoke("sweep", str(TINY), "--out", str(tmp_path / "two"), "--jobs", "2", "-q")
    assert result.exit_code == 0, result.output
    assert outputs(tmp_path / "two") == outputs(tiny_one_job)


def test_resume_reuses_matching_cells_and_recomputes_the_rest(tiny_one_job: Path, tmp_path: Path) -> None:
    out = tmp_path / "resumed"
    assert invoke("sweep", str(TINY), "--out", str(out), "-q").exit_code == 0
    victims = sorted((out / "cells").glob("cell-000[24]-*.json"))
    assert len(victims) == 2
    for victim in victims:
        victim.unlink()
    result = invoke("sweep", str(TINY), "--out", str(out), "--resume")
    assert "6 cells (4 reused)" in result.stdout
    assert outputs(out) == outputs(tiny_one_job)
    # Changing the runs per cell changes every cell's hash: none can be reused...
    changed = invoke("sweep", str(TINY), "--out", str(out), "--resume", "--runs", "3")
    assert changed.exit_code == 2 and "different sweep" in changed.stderr
    # ...and without --resume the folder is simply recomputed.
    again = invoke("sweep", str(TINY), "--out", str(out), "--runs", "3")
    assert again.exit_code == 0 and "6 cells (0 reused) x 3 runs" in again.stdout


def test_resume_into_another_sweep_is_refused(tiny_one_job: Path) -> None:
    before = outputs(tiny_one_job)
    result = invoke("sweep", str(SLOW), "--out", str(tiny_one_job), "--resume")
    assert result.exit_code == 2
    assert "holds cells of a different sweep ('tiny', 6 cells, 4 runs)" in result.stderr
    assert outputs(tiny_one_job) == before


@pytest.mark.parametrize(
    ("grid", "needle"),
    [
        ("  radar.sigma_rang_m: [1, 2]\n", "grid.radar.sigma_rang_m: unknown key (did you mean 'sigma_range_m'?)"),
        ("  radar.sigma_range_m: [1, -2]\n", "(cell 1: radar.sigma_range_m=-2) radar.sigma_range_m: expected > 0"),
        ("  radar.sigma_range_m: [1, 2]\n  radar.dt_s: [1]\n", "expected lists of one length in zip mode"),
        ("  target.maneuvers[3].start_s: [1]\n", "no list item [3]"),
    ],
)
def test_bad_sweeps_give_one_line(grid: str, needle: str, tmp_path: Path) -> None:
    sweep = tmp_path / "bad.yaml"
    sweep.write_text(f"base: {SCENARIOS / 's2.yaml'}\nmode: zip\nseed: 1\ngrid:\n{grid}", encoding="utf-8")
    result = invoke("sweep", str(sweep), "--out", str(tmp_path / "out"))
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], lines
    assert not (tmp_path / "out").exists()


def test_missing_base_and_unknown_sweep_key(tmp_path: Path) -> None:
    sweep = tmp_path / "s.yaml"
    sweep.write_text("base: nowhere.yaml\nseed: 1\ngrid: {radar.dt_s: [1]}\n", encoding="utf-8")
    result = invoke("sweep", str(sweep))
    assert result.exit_code == 2 and "nowhere.yaml: no such file" in result.stderr
    sweep.write_text("base: x.yaml\nseed: 1\ngrid: {radar.dt_s: [1]}\nrun: 3\n", encoding="utf-8")
    result = invoke("sweep", str(sweep))
    assert result.exit_code == 2 and "run: unknown key (did you mean 'runs'?)" in result.stderr


def test_resume_clears_what_a_killed_writer_leaves(tiny_one_job: Path, tmp_path: Path) -> None:
    """What SIGKILL can leave at any instant, planted by hand (a real kill lands there only by
    chance): cells missing, the temporary files of atomic writes cut short, no sweep.csv. A
    resumed folder must hold exactly what a clean one does; a stranger's file stays."""
    out = tmp_path / "killed"
    shutil.copytree(tiny_one_job, out)
    cells = sorted((out / "cells").glob("cell-*.json"))
    half_written = cells[3].read_bytes()[:100]
    for cell in cells[3:]:
        cell.unlink()
    (out / "cells" / f".{cells[3].name}.k2x_9qab.tmp").write_bytes(half_written)
    (out / "cells" / ".sweep.json.abcdefgh.tmp").write_text("{")
    (out / ".sweep.csv.0a1b2c3d.tmp").write_text("cell,filter\n0,")
    (out / ".sweep_rmse.png.zzzzzzzz.tmp").write_bytes((out / "sweep_rmse.png").read_bytes()[:500])
    (out / "sweep.csv").unlink()
    stranger = out / ".notes.txt.abcdefgh.tmp"
    stranger.write_text("not the sweep's")
    result = invoke("sweep", str(TINY), "--out", str(out), "--resume")
    assert "6 cells (3 reused)" in result.stdout, result.output
    stranger.unlink()  # left alone, as it should be; out of the comparison
    assert outputs(out) == outputs(tiny_one_job)


@pytest.mark.slow  # a real sweep killed and resumed
def test_killed_sweep_resumes_to_identical_outputs(tmp_path: Path) -> None:
    """SIGKILL a real sweep process once a few of its eight cells are on disk, resume it, and
    compare every output byte for byte with an uninterrupted sweep."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    command = [sys.executable, "-m", "radar_ekf", "sweep", str(SLOW), "-q"]
    killed = tmp_path / "killed"
    process = subprocess.Popen(
        [*command, "--out", str(killed)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if len(list((killed / "cells").glob("cell-*.json"))) >= 3:
            break
        time.sleep(0.01)
    assert process.poll() is None, "the sweep finished before it could be killed: make it slower"
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    kept = len(list((killed / "cells").glob("cell-*.json")))
    assert 3 <= kept < 8
    assert not (killed / "sweep.csv").exists()
    subprocess.run([*command, "--out", str(killed), "--resume"], env=env, check=True, timeout=300)
    clean = tmp_path / "clean"
    subprocess.run([*command, "--out", str(clean)], env=env, check=True, timeout=300)
    assert outputs(killed) == outputs(clean)


@pytest.mark.parametrize("name", ["s2-noise-sweep", "s2-sigma-w-sweep"])
def test_bundled_sweeps_smoke(name: str, tmp_path: Path) -> None:
    """The bundled sweeps at three runs per cell (CI smoke test)."""
    result = invoke("sweep", str(SCENARIOS / f"{name}.yaml"), "--out", str(tmp_path / name), "--runs", "3")
    assert result.exit_code == 0, result.output
    assert f"{name}: 5 cells (0 reused) x 3 runs" in result.stdout
    frame = pd.read_csv(tmp_path / name / "sweep.csv")
    assert len(frame) == 5 * 2 * 2 * 4


def test_sweep_over_named_compare_filters(tmp_path: Path) -> None:
    """A sweep may name the base scenario's `filters:` entries (here an EKF policy and an IMM,
    both on the fast engine) and sweep their parameters by dotted path."""
    sweep = DATA / "sweeps" / "compare_filters.yaml"
    result = invoke("sweep", str(sweep), "--out", str(tmp_path / "out"), "-q")
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(tmp_path / "out" / "sweep.csv")
    assert list(dict.fromkeys(frame["filter"])) == ["ekf-chi2", "imm-turn"]
    assert sorted(frame["filters[5].models[1].sigma_w_mps2"].unique()) == [3, 10]
    assert len(frame) == 2 * 2 * 2 * 4  # cells x filters x phases x (3 parameters + solution)


def test_sweep_with_an_unknown_filter_name_is_one_line(tmp_path: Path) -> None:
    text = (DATA / "sweeps" / "compare_filters.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        text.replace("filters: [ekf-chi2, imm-turn]", "filters: [ekf-chi2, imm-trun]").replace(
            "../../../scenarios", str(SCENARIOS)
        ),
        encoding="utf-8",
    )
    result = CliRunner().invoke(main, ["sweep", str(bad), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "filters[1]: unknown filter 'imm-trun'" in lines[0], result.stderr
    assert not (tmp_path / "out").exists()


def test_validate_checks_sweep_files_as_sweeps(tmp_path: Path) -> None:
    """`radar-ekf validate scenarios/*.yaml` checks the sweep files as sweeps (grid paths and
    every cell's scenario), not as scenarios with unknown keys."""
    good = CliRunner().invoke(main, ["validate", str(SCENARIOS / "s2-noise-sweep.yaml"), str(SCENARIOS / "s2.yaml")])
    assert good.exit_code == 0 and good.stdout.count("ok: ") == 2, good.output
    bad = tmp_path / "bad_sweep.yaml"
    bad.write_text(f"base: {SCENARIOS / 's2.yaml'}\ngrid: {{radar.sigma_rang_m: [1]}}\nseed: 1\n", encoding="utf-8")
    result = CliRunner().invoke(main, ["validate", str(bad)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "grid.radar.sigma_rang_m: unknown key (did you mean 'sigma_range_m'?)" in lines[0]
