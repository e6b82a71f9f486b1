"""The Python API keeps docs/api.md's promise: a bad argument raises ``rk.InputError`` with
the CLI's own bound and message (radar_ekf/experiments/arguments.py), before anything is computed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

import radar_ekf as rk
from radar_ekf import api
from radar_ekf.cli import main
from tests.conftest import SCENARIOS

RUNS = "expected a number of runs from 1 to 1000000, got"
JOBS = "expected 1 to 256 worker processes, got"
RUN_INDEX = "expected 0 to 999999, got"
ENGINE = "expected one of: fast, filterpy; got 'x'"
CHUNK = "expected a number of runs per chunk from 1 to 1000000, got"
SWEEP = SCENARIOS / "s2-noise-sweep.yaml"

CASES: list[tuple[str, dict[str, Any], str]] = [
    ("monte_carlo", {"runs": 0}, f"runs: {RUNS} 0"),
    ("monte_carlo", {"runs": 2.5}, f"runs: {RUNS} 2.5"),
    ("monte_carlo", {"runs": 2_000_000}, f"runs: {RUNS} 2000000"),
    ("monte_carlo", {"runs": True}, f"runs: {RUNS} True"),
    ("monte_carlo", {"engine": "x"}, f"engine: {ENGINE}"),
    ("monte_carlo", {"chunk_runs": 0}, f"chunk_runs: {CHUNK} 0"),
    ("compare_filters", {"chunk_runs": 2.5}, f"chunk_runs: {CHUNK} 2.5"),
    ("compare_filters", {"runs": 0}, f"runs: {RUNS} 0"),
    ("compare_filters", {"runs": 2.5}, f"runs: {RUNS} 2.5"),
    ("compare_filters", {"jobs": 0}, f"jobs: {JOBS} 0"),
    ("compare_filters", {"jobs": 257}, f"jobs: {JOBS} 257"),
    ("compare_filters", {"jobs": 1.5}, f"jobs: {JOBS} 1.5"),
    ("compare_filters", {"jobs": None}, f"jobs: {JOBS} None"),
    ("compare_filters", {"engine": "x"}, f"engine: {ENGINE}"),
    ("compare_filters", {"cluster": "no address"}, "cluster: expected a scheduler address"),
    ("compare_filters", {"cluster": 8786}, "cluster: expected a scheduler address"),
    ("compare_filters", {"cluster": "local:2", "jobs": 2}, "cluster: expected either jobs or cluster, not both"),
    ("run_scenario", {"run": -1}, f"run: {RUN_INDEX} -1"),
    ("run_scenario", {"run": 1.5}, f"run: {RUN_INDEX} 1.5"),
    ("run_scenario", {"run": 1_000_000}, f"run: {RUN_INDEX} 1000000"),
    ("run_scenario", {"engine": "x"}, f"engine: {ENGINE}"),
    ("simulate_run", {"run": -1}, f"run: {RUN_INDEX} -1"),
    ("simulate_run", {"run": "0"}, f"run: {RUN_INDEX} '0'"),
]


def _forbid_work(monkeypatch: pytest.MonkeyPatch) -> None:
    def computed(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("work started before the arguments were checked")

    for name in ("run_monte_carlo", "run_compare", "run_single", "_simulate"):
        monkeypatch.setattr(api, name, computed)


@pytest.mark.parametrize(("function", "kwargs", "message"), CASES, ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_bad_argument_raises_input_error_before_any_work(
    function: str, kwargs: dict[str, Any], message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = rk.load_scenario(SCENARIOS / "s2.yaml")
    _forbid_work(monkeypatch)
    with pytest.raises(rk.InputError) as caught:
        getattr(rk, function)(scenario, **kwargs)
    assert caught.value.line().startswith(message)


@pytest.mark.parametrize("function", ["monte_carlo", "compare_filters", "run_scenario", "simulate_run"])
def test_a_scenario_must_be_a_loaded_scenario(function: str, monkeypatch: pytest.MonkeyPatch) -> None:
    _forbid_work(monkeypatch)
    with pytest.raises(rk.InputError, match="scenario: expected a Scenario"):
        getattr(rk, function)({"name": "s2"})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"runs": 0}, f"runs: {RUNS} 0"),
        ({"jobs": 0}, f"jobs: {JOBS} 0"),
        ({"jobs": 2, "cluster": "local:2"}, "cluster: expected either jobs or cluster, not both"),
    ],
)
def test_run_sweep_checks_its_arguments_before_reading(kwargs: dict[str, Any], message: str, tmp_path: Path) -> None:
    with pytest.raises(rk.InputError) as caught:
        rk.run_sweep(SWEEP, tmp_path / "out", **kwargs)
    assert caught.value.line().startswith(message)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("cli", "function", "kwargs"),
    [
        (["run", str(SCENARIOS / "s2.yaml"), "--runs", "0"], "monte_carlo", {"runs": 0}),
        (["compare", str(SCENARIOS / "s2.yaml"), "--runs", "2000000"], "compare_filters", {"runs": 2_000_000}),
        (["compare", str(SCENARIOS / "s2.yaml"), "--jobs", "0"], "compare_filters", {"jobs": 0}),
        (["simulate", str(SCENARIOS / "s2.yaml"), "--run-index", "-1"], "simulate_run", {"run": -1}),
    ],
)
def test_cli_and_api_refuse_with_the_same_message(
    cli: list[str], function: str, kwargs: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, cli, catch_exceptions=False)
    assert result.exit_code == 2
    cli_line = result.stderr.strip().removeprefix("error: ")
    with pytest.raises(rk.InputError) as caught:
        getattr(rk, function)(rk.load_scenario(SCENARIOS / "s2.yaml"), **kwargs)
    # the same expectation; only the name of the argument differs (the flag, the keyword)
    assert cli_line.split(": ", 1)[1] == caught.value.line().split(": ", 1)[1]
    assert not any(tmp_path.iterdir())
