"""Sweeps and comparisons on a Dask cluster: byte-identical to one process, a worker killed
mid-sweep loses nothing, and --cluster without Dask (or malformed) is a one-line error."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import DATA, SCENARIOS

pytestmark = pytest.mark.slow  # a LocalCluster per test: ~35 s

distributed = pytest.importorskip("distributed", reason='the dask extra: pip install "radar-ekf[dask]"')

NOISE_SWEEP = SCENARIOS / "s2-noise-sweep.yaml"
SLOW = DATA / "sweeps" / "slow_filterpy.yaml"
ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}


def outputs(folder: Path) -> dict[str, bytes]:
    """Every output but run.json (which records the wall time, the command and the executor)."""
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "run.json"
    }


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "radar_ekf", *args]


@pytest.fixture(scope="module")
def noise_sweep_one_process(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dask") / "one"
    subprocess.run(cli("sweep", str(NOISE_SWEEP), "--runs", "4", "--out", str(out), "-q"), env=ENV, check=True)
    return out


def test_local_cluster_equals_one_process(noise_sweep_one_process: Path, tmp_path: Path) -> None:
    """The bundled noise sweep, 4 runs per cell, on a LocalCluster of 2 worker processes:
    sweep.csv, sweep.md, the plots and every cell file, byte for byte."""
    out = tmp_path / "cluster"
    done = subprocess.run(
        cli("sweep", str(NOISE_SWEEP), "--runs", "4", "--out", str(out), "--cluster", "local:2"),
        env=ENV, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "5 cells (0 reused) x 4 runs" in done.stdout
    assert outputs(out) == outputs(noise_sweep_one_process)
    assert '"cluster": "local:2"' in (out / "run.json").read_text(encoding="utf-8")


def test_a_worker_killed_mid_sweep_loses_nothing(tmp_path: Path) -> None:
    """A cluster of 2 worker processes started here; the sweep runs against its scheduler in a
    subprocess; once the first cell is on disk, a worker process that is computing a cell is
    SIGKILLed. Dask reschedules that cell (the nanny restarts the worker) and the sweep ends as
    it does in one process."""
    clean = tmp_path / "clean"
    subprocess.run(cli("sweep", str(SLOW), "--out", str(clean), "-q"), env=ENV, check=True, timeout=300)
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
    )
    client = distributed.Client(cluster)
    try:
        pids: dict[str, int] = client.run(os.getpid)
        assert len(pids) == 2
        out = tmp_path / "killed"
        process = subprocess.Popen(
            cli("sweep", str(SLOW), "--out", str(out), "-q", "--cluster", cluster.scheduler_address),
            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not list((out / "cells").glob("cell-*.json")):
            time.sleep(0.02)
        # Kill a worker that holds a cell right now (one that is idle would test nothing).
        busy: list[str] = []
        while time.monotonic() < deadline and not busy and process.poll() is None:
            busy = [address for address, keys in client.processing().items() if keys]
            time.sleep(0.01)
        kept = len(list((out / "cells").glob("cell-*.json")))
        assert process.poll() is None and busy and kept < 8, "the sweep finished before a worker could be killed"
        os.kill(pids[busy[0]], signal.SIGKILL)
        _, stderr = process.communicate(timeout=300)
        assert process.returncode == 0, stderr
        assert outputs(out) == outputs(clean)
    finally:
        client.close()
        cluster.close()


def test_comparison_on_a_cluster_equals_one_process(tmp_path: Path) -> None:
    """compare on the reference engine sends its runs to the cluster's workers; every figure but
    the CPU times is the same as in one process."""
    args = ["compare", str(SCENARIOS / "s2-compare.yaml"), "--runs", "4", "--no-tradeoff", "--engine", "filterpy", "-q"]
    local = subprocess.run(cli(*args, "--out", str(tmp_path / "one"), "--jobs", "1"), env=ENV, check=True)
    assert local.returncode == 0
    done = subprocess.run(
        cli(*args, "--out", str(tmp_path / "dask"), "--cluster", "local:2"), env=ENV, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    a = pd.read_csv(tmp_path / "one" / "compare.csv")
    b = pd.read_csv(tmp_path / "dask" / "compare.csv")
    keep = a["quantity"] != "cpu_per_step"
    assert a[keep].reset_index(drop=True).equals(b[keep].reset_index(drop=True))


def test_a_study_on_a_cluster_of_two_makes_the_trials_of_two_jobs(tmp_path: Path) -> None:
    """tune on a LocalCluster of 2 workers asks rounds of 2, as --jobs 2 does: the same trials."""
    import yaml

    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump({
        "scenario": str(SCENARIOS / "s2-compare.yaml"), "filter": "ekf-chi2", "trials": 4, "runs": 8,
        "validation_runs": 4, "seed": 3,
        "space": {"sigma_w_mps2": {"log_uniform": [0.03, 3]}, "q_factor": {"log_uniform": [2, 1000]}},
    }), encoding="utf-8")  # fmt: skip
    for name, where in (("jobs", ["--jobs", "2"]), ("dask", ["--cluster", "local:2"])):
        done = subprocess.run(cli("tune", str(study), "--out", str(tmp_path / name), "-q", *where), env=ENV,
                              capture_output=True, text=True)  # fmt: skip
        assert done.returncode == 0, done.stderr
    a, b = (pd.read_csv(tmp_path / name / "trials.csv").drop(columns="seconds") for name in ("jobs", "dask"))
    assert a.equals(b) and len(a) == 4


def test_cluster_without_dask_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    result = CliRunner().invoke(main, ["sweep", str(NOISE_SWEEP), "--out", str(tmp_path / "x"), "--cluster", "local:2"])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'pip install "radar-ekf[dask]"' in lines[0], result.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--cluster", "local:0"], "expected local:N with 1 <= N <= 1024"),
        (["--cluster", "my laptop"], "expected a scheduler address (tcp://host:8786) or local:N"),
        (["--cluster", "local:2", "--jobs", "2"], "either --jobs or --cluster"),
    ],
)
def test_bad_cluster_options_are_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    result = CliRunner().invoke(main, ["sweep", str(NOISE_SWEEP), "--out", str(tmp_path / "x"), *args])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], result.stderr
    assert not (tmp_path / "x").exists()


def test_a_worker_with_other_versions_is_refused_in_one_line(tmp_path: Path) -> None:
    """The client sends its versions of radar-ekf and the numeric packages with every unit; a
    worker with another (here: the client pretends to have numpy 0.0) refuses it, and the sweep
    ends in one line, exit code 1, with the finished cells (none) kept for --resume."""
    script = (
        "import sys, radar_ekf.experiments.executors as e\n"
        "real = e.numeric_versions\n"
        "e.DaskExecutor.__init__.__globals__['numeric_versions'] = lambda: {**real(), 'numpy': '0.0'}\n"
        "from radar_ekf.entry import main\n"
        "sys.argv = ['radar-ekf'] + sys.argv[1:]\n"
        "main()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, "sweep", str(NOISE_SWEEP), "--runs", "2", "--out", str(tmp_path / "x"),
         "--cluster", "local:1"],
        env=ENV, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "a worker has other versions than the client: numpy" in lines[0], done.stderr
    assert "for --resume" in lines[0]
