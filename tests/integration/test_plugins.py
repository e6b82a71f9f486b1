"""Filter plugins end to end: found through the entry-point group ``radar_ekf.filters`` of an
installed distribution (here a distribution's metadata placed on sys.path, as an install
leaves it; the slow test installs examples/plugin with pip), listed by ``radar-ekf plugins``,
run by ``compare`` beside the built-ins, refused by name when missing, and failing one run
at a time."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from radar_ekf.cli import main
from tests.conftest import ROOT, SCENARIOS

PLUGIN_CODE = ROOT / "tests" / "data" / "plugin"
S2_COMPARE = SCENARIOS / "s2-compare.yaml"
ENTRY_POINTS = """[radar_ekf.filters]
cv-test = cv_plugin:make_cv
flaky-test = cv_plugin:make_flaky
"""


@pytest.fixture
def installed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A distribution ``radar-test-plugins`` 0.3 registering two plugins, on sys.path (what
    ``pip install`` leaves in site-packages: the module and its .dist-info)."""
    site = tmp_path / "site"
    info = site / "radar_test_plugins-0.3.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: radar-test-plugins\nVersion: 0.3\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    (site / "cv_plugin.py").write_text((PLUGIN_CODE / "cv_plugin.py").read_text())
    monkeypatch.syspath_prepend(str(site))
    return site


def scenario_with_plugins(tmp_path: Path, *entries: str) -> Path:
    text = S2_COMPARE.read_text()
    head = text[: text.index("filters:")]
    body = "filters:\n  - {name: ekf-fixed, kind: ekf, q_policy: fixed}\n" + "".join(f"  - {e}\n" for e in entries)
    path = tmp_path / "s2-plugins.yaml"
    path.write_text(head + body + "compare: {runs: 6}\n")
    return path


def invoke(*args: str):  # type: ignore[no-untyped-def]
    from click.testing import CliRunner

    return CliRunner().invoke(main, list(args))


def test_plugins_lists_what_is_installed(installed: Path) -> None:
    result = invoke("plugins")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert [line.split()[:3] for line in lines] == [
        ["cv-test", "radar-test-plugins", "0.3"],
        ["flaky-test", "radar-test-plugins", "0.3"],
    ]


def test_compare_runs_a_plugin_beside_the_built_ins(installed: Path, tmp_path: Path) -> None:
    """The plugin is the fixed-Q EKF by another route (tests/data/plugin/cv_plugin.py), so its
    figures equal ekf-fixed's to floating point; it gets every figure the built-ins get."""
    file = scenario_with_plugins(tmp_path, "{name: mine, kind: plugin, plugin: cv-test, params: {sigma_w_mps2: 0.1}}")
    out = tmp_path / "out"
    result = invoke("compare", str(file), "--out", str(out), "--no-tradeoff", "--jobs", "1", "-q")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    assert list(dict.fromkeys(table["filter"])) == ["ekf-fixed", "mine"]
    table["parameter"] = table["parameter"].fillna("")
    keys = ["quantity", "phase", "parameter", "statistic"]
    mine, fixed = (table[table["filter"] == n].set_index(keys) for n in ("mine", "ekf-fixed"))
    for key in [("position_rmse", "after", "", "value"), ("position_rmse_over_bound", "during", "truth", "value"),
                ("anees_inside_95", "all", "", "fraction")]:  # fmt: skip
        assert mine.loc[key, "value"] == pytest.approx(fixed.loc[key, "value"], rel=1e-7), key
    md = (out / "compare.md").read_text()
    assert "plugin 'cv-test' (sigma_w_mps2=0.1), on the reference engine" in md


def test_a_plugin_that_fails_some_runs_does_not_stop_the_comparison(installed: Path, tmp_path: Path) -> None:
    file = scenario_with_plugins(tmp_path, "{name: flaky, kind: plugin, plugin: flaky-test}")
    out = tmp_path / "out"
    result = invoke("compare", str(file), "--out", str(out), "--no-tradeoff", "--jobs", "1", "-q")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    diverged = table[(table["quantity"] == "diverged_runs")].set_index("filter")["value"]
    assert diverged["ekf-fixed"] == 0 and 0 < diverged["flaky"] < 6, diverged


def test_a_missing_plugin_is_one_line_naming_the_installed_ones(installed: Path, tmp_path: Path) -> None:
    file = scenario_with_plugins(tmp_path, "{name: mine, kind: plugin, plugin: not-there}")
    out = tmp_path / "out"
    result = invoke("compare", str(file), "--out", str(out))
    assert result.exit_code == 2 and not out.exists()
    lines = result.stderr.strip().splitlines()
    assert lines == [
        f"error: {file}: filters[1].plugin: expected an installed plugin (cv-test, flaky-test), got 'not-there'"
    ]


def test_the_api_takes_factories(installed: Path) -> None:
    import cv_plugin

    import radar_ekf as rk

    scenario = rk.load_scenario(str(S2_COMPARE))
    comparison = rk.compare_filters(scenario, runs=3, tradeoff=False, extra_filters={"direct": cv_plugin.make_cv})
    rmse = comparison.wide("position_rmse")
    assert list(rmse.index)[-1] == "direct"
    assert rmse.loc["direct", "after"] == pytest.approx(rmse.loc["ekf-fixed", "after"], rel=1e-7)
    with pytest.raises(rk.InputError, match="extra_filters"):
        rk.compare_filters(scenario, runs=3, extra_filters={"ekf-fixed": cv_plugin.make_cv})


@pytest.mark.slow
def test_the_example_plugin_installs_and_runs(tmp_path: Path) -> None:
    """examples/plugin as a user installs it (pip, here into a folder of its own so that this
    environment is left as it was), then listed and compared in a fresh process."""
    site = tmp_path / "site"
    package = str(ROOT / "examples" / "plugin")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), package], check=True
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    listed = subprocess.run([sys.executable, "-m", "radar_ekf", "plugins"], env=env, capture_output=True, text=True)
    assert listed.returncode == 0 and listed.stdout.split()[:3] == ["singer", "radar-ekf-singer", "0.1.0"]
    out = tmp_path / "out"
    command = [sys.executable, "-m", "radar_ekf", "compare", str(ROOT / "examples" / "plugin" / "s2-plugin.yaml"),
               "--runs", "4", "--no-tradeoff", "--jobs", "1", "--out", str(out), "-q"]  # fmt: skip
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    assert "singer" in set(table["filter"])
    singer = table[(table["filter"] == "singer") & (table["quantity"] == "diverged_runs")]["value"]
    assert singer.iloc[0] == 0


def test_the_filterpy_adapter_of_docs_plugins_works_as_written() -> None:
    """docs/plugins.md's last code block, executed: the fixed-Q EKF again, through filterpy;
    floating point only (the same library, the same order), 1e-9 m."""
    import re

    import numpy as np

    from radar_ekf.experiments.simulation import simulate_batch
    from radar_ekf.experiments.single import filter_setups
    from radar_ekf.filters.plugin import run_plugin_filter
    from radar_ekf.filters.reference.ekf import run_filterpy_ekf
    from radar_ekf.scenario.loading import load_scenario

    code = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "plugins.md").read_text(), re.S)[-1]
    namespace: dict = {}
    exec(compile(code, "docs/plugins.md", "exec"), namespace)
    scenario = load_scenario(SCENARIOS / "s2.yaml", ["radar.p_detect=0.9"])
    batch = simulate_batch(scenario, [0])
    setup = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=False)[0]
    mine = run_plugin_filter(batch.t, batch.z[0], batch.observer_used[0], setup, namespace["make_filter"], "fp", {})
    ref = run_filterpy_ekf(batch.t, batch.z[0], batch.observer_used[0], setup)
    assert mine.failed_at == -1
    np.testing.assert_allclose(mine.x, ref.x, rtol=0, atol=1e-9, equal_nan=True)
