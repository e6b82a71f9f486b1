"""The streaming Monte Carlo: the chunk size changes memory, never a number. With chunks of 7
runs and of the default size, run --runs, compare and their tables are byte for byte equal."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import SCENARIOS


def invoke(args: list[str]) -> None:
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output


def test_run_tables_do_not_depend_on_the_chunk_size(tmp_path: Path) -> None:
    """30 runs: in one chunk (the default holds about 230 runs of s2), in 5 chunks of 7 (the
    last one short), and run by run."""
    base = ["run", str(SCENARIOS / "s2.yaml"), "--runs", "30", "-q"]
    invoke([*base, "--out", str(tmp_path / "default")])
    for chunk in ("7", "1"):
        invoke([*base, "--out", str(tmp_path / chunk), "--chunk-runs", chunk])
        for name in ("runs.csv", "consistency.csv", "rmse.png", "nees.png", "convergence_hist.png"):
            assert (tmp_path / "default" / name).read_bytes() == (tmp_path / chunk / name).read_bytes(), (chunk, name)


GAPS = ["radar.p_detect=0.7", "target.process_noise_mps2=0.05", "observer.gps_sigma_m=10", "radar.time_jitter_s=0.2"]


@pytest.mark.slow  # four more whole runs of the command
def test_runs_that_start_apart_and_the_reference_engine_do_not_depend_on_the_chunk_size(tmp_path: Path) -> None:
    """Missed detections (runs start at different samples), a wandering target, GPS error and
    jittered samples on the fast engine (12 runs), and the filterpy engine (6 runs): chunks of
    5 and of the default size write the same tables."""
    for engine, runs in (("fast", "12"), ("filterpy", "6")):
        base = ["run", str(SCENARIOS / "s2.yaml"), "--runs", runs, "--engine", engine, "-q"]
        for change in GAPS:
            base += ["--set", change]
        invoke([*base, "--out", str(tmp_path / f"{engine}-default")])
        invoke([*base, "--out", str(tmp_path / f"{engine}-5"), "--chunk-runs", "5"])
        for name in ("runs.csv", "consistency.csv"):
            default = (tmp_path / f"{engine}-default" / name).read_bytes()
            assert default == (tmp_path / f"{engine}-5" / name).read_bytes(), (engine, name)


def test_compare_tables_do_not_depend_on_the_chunk_size(tmp_path: Path) -> None:
    """Every filter of s2-compare (the EKFs, the IMMs with their mode histograms, the UKF)
    and the detector trade-off, over 16 runs in chunks of 7 and in one."""
    base = ["compare", str(SCENARIOS / "s2-compare.yaml"), "--runs", "16", "-q"]
    invoke([*base, "--out", str(tmp_path / "default")])
    invoke([*base, "--out", str(tmp_path / "chunked"), "--chunk-runs", "7"])
    tables = ("compare_steps.csv", "imm_modes.csv", "detection_delays.csv", "tradeoff.csv")
    for name in tables:
        assert (tmp_path / "default" / name).read_bytes() == (tmp_path / "chunked" / name).read_bytes(), name
    # compare.csv holds the CPU time per step: every other figure must be equal.
    default = (tmp_path / "default" / "compare.csv").read_text().splitlines()
    chunked = (tmp_path / "chunked" / "compare.csv").read_text().splitlines()
    assert len(default) == len(chunked)
    differ = [a for a, b in zip(default, chunked, strict=True) if a != b]
    assert all(",cpu_per_step," in line for line in differ), differ[:3]


def test_bad_chunk_size_is_one_line(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["run", str(SCENARIOS / "s2.yaml"), "--runs", "3", "--chunk-runs", "0",
                                       "--out", str(tmp_path / "x")])  # fmt: skip
    assert result.exit_code == 2
    assert result.stderr.strip().count("\n") == 0 and "--chunk-runs" in result.stderr
    assert not (tmp_path / "x").exists()


def test_a_malformed_number_is_one_line_too(tmp_path: Path) -> None:
    """click's own usage errors (not a whole number, an unknown option) are one line as well."""
    for args in (["--chunk-runs", "abc"], ["--runs", "1.5"], ["--no-such-option"]):
        result = CliRunner().invoke(main, ["run", str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "x"), *args])
        assert result.exit_code == 2, (args, result.output)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and " run: " in lines[0], (args, result.stderr)
        assert not (tmp_path / "x").exists()
