"""``radar-ekf compare`` end to end (click's CliRunner): the files it writes and their
contract, figures recomputed independently from the per-step tables, seeded reproducibility
(same seed, same numbers; whatever --jobs), the default filters, every bad-input case (one line
on stderr naming the file and the field, exit code 2, nothing written), the results-folder
guard, and a manoeuvre-free scenario.

Small run counts keep the file fast: the filterpy UKF (the --jobs test) costs ~0.4 ms a step and s2 has
800 steps, so --runs 3 or 4, --no-tradeoff where the trade-off is not the point, and
--jobs 1 except in the one test about --jobs.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner, Result

from radar_ekf.cli import main
from tests.conftest import DATA, SCENARIOS

COMPARE_DATA = DATA / "compare"
S2_COMPARE = SCENARIOS / "s2-compare.yaml"
S2 = SCENARIOS / "s2.yaml"
RUNS = 4
SETTLE = 20  # the first 20 estimates are left out of RMSE and ANEES (compare.md says so)
TURN_START_S = 300.0
TURN_END_S = 300.0 + 125.0 / 3.0  # s2: 170 -> 295 deg, the shortest way, at 3 deg/s
COLUMNS = ["filter", "kind", "q_policy", "quantity", "phase", "parameter", "statistic", "value", "unit"]
FILES = {
    "bounds.csv",
    "compare.csv",
    "compare.md",
    "compare_steps.csv",
    "detection_delays.csv",
    "run_errors.csv",
    "imm_modes.csv",
    "tradeoff.csv",
    "compare.json",
    "compare_rmse.png",
    "compare_anees.png",
    "imm_modes.png",
    "detection_delay.png",
    "tradeoff.png",
    "track_loss.png",
}
SECTIONS = [
    "## Filters",
    "## Convergence times",
    "## Accuracy and consistency",
    "## Manoeuvre decisions",
    "## Track loss and divergence",
    "## Cost",
    "## Detector trade-off",
    "## Conclusion",
]
DEFAULT_FILTERS = ["ekf-fixed", "ekf-chi2", "ekf-fading", "imm", "ukf"]


def invoke(*args: str | Path) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def compare(scenario: Path, out: Path, *extra: str | Path, runs: int = RUNS) -> Result:
    """``radar-ekf compare`` with a small run count on one worker process (unless ``extra``
    passes --jobs again: click keeps the last)."""
    return invoke("compare", scenario, "--runs", str(runs), "--out", out, "--jobs", "1", *extra)


def assert_ok(result: Result) -> None:
    assert result.exit_code == 0, (result.output, result.stderr)


def assert_one_line_error(result: Result, *needles: str) -> str:
    """Exit code 2 and exactly one line on stderr, starting ``error: `` and holding ``needles``."""
    print(result.stderr)  # what the CLI really says, for the record (pytest -s)
    assert result.exit_code == 2, (result.output, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    line = lines[0]
    assert line.startswith("error: ")
    assert "Traceback" not in result.output
    assert result.stdout == ""
    for needle in needles:
        assert needle in line, (needle, line)
    return line


def yaml_filter_names(path: Path) -> list[str]:
    with open(path, encoding="utf-8") as handle:
        data: dict[str, Any] = yaml.safe_load(handle)
    return [entry["name"] for entry in data["filters"]]


def rows_without_cpu(path: Path) -> list[str]:
    """compare.csv's lines, less the CPU-time rows (the only figure that may vary run to run)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    kept = [line for line in lines if ",cpu_per_step," not in line]
    assert len(kept) < len(lines), "compare.csv has cpu_per_step rows"
    return kept


def value(table: pd.DataFrame, name: str, quantity: str, phase: str, statistic: str = "value") -> float:
    sel = table[
        (table["filter"] == name)
        & (table["quantity"] == quantity)
        & (table["phase"] == phase)
        & (table["statistic"] == statistic)
    ]
    assert len(sel) == 1, (name, quantity, phase, statistic, len(sel))
    return float(sel["value"].iloc[0])


@pytest.fixture(scope="module")
def full_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, Result]]:
    """s2-compare.yaml, 4 runs, with the trade-off: shared by the tests that only read it."""
    out = tmp_path_factory.mktemp("compare") / "s2c"
    result = compare(S2_COMPARE, out)
    assert_ok(result)
    yield out, result


# ----------------------------------------------------------------------------- end to end


def test_compare_writes_the_contract(full_run: tuple[Path, Result]) -> None:
    out, result = full_run
    names = yaml_filter_names(S2_COMPARE)
    assert len(names) == 10
    first = result.stdout.splitlines()[0]
    assert first.startswith(f"s2-compare: 10 filters x {RUNS} runs in "), first
    assert f"wrote {out / 'compare.md'} and {out / 'compare.csv'}" in first, first
    for name in names:
        assert f"  {name} " in result.stdout, name
    assert {p.name for p in out.iterdir()} == FILES

    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    assert list(table.columns) == COLUMNS
    assert list(dict.fromkeys(table["filter"])) == names, "one filter per YAML entry, in order"
    kinds = dict(zip(table["filter"], table["kind"], strict=True))
    assert kinds == {
        "ekf-fixed": "ekf",
        "ekf-chi2": "ekf",
        "ekf-fading": "ekf",
        "ekf-chi2-q1e4": "ekf",
        "imm": "imm",
        "imm-turn": "imm",
        "ukf": "ukf",
        "ekf-ct": "ekf",
        "imm-cv-ct": "imm",
        "imm-cv-lr-tuned": "imm",
    }
    for name in names:
        mine = table[table["filter"] == name]
        quantities = set(mine["quantity"])
        assert {"convergence_time", "position_rmse", "velocity_rmse", "anees_inside_95", "cpu_per_step"} <= quantities
        assert set(mine[mine["quantity"] == "position_rmse"]["phase"]) == {"before", "during", "after"}
        for quantity in ("position_rmse_over_bound", "velocity_rmse_over_bound"):
            ratios = mine[mine["quantity"] == quantity]
            assert set(ratios["phase"]) == {"before", "during", "after"} and set(ratios["parameter"]) == {"truth"}
            assert (ratios["value"] > 0).all() and set(ratios["unit"]) == {"ratio"}
        deciding = name != "ekf-fixed"
        assert ("detection_delay" in quantities) == deciding, name
        assert ("false_alarm_rate" in quantities) == deciding, name
        assert value(table, name, "diverged_runs", "all", "count") == 0
        assert value(table, name, "cpu_per_step", "all") > 0
    assert set(table["unit"].fillna("")) <= {"s", "m", "m/s", "fraction", "", "per step", "us", "runs", "ratio"}
    bounds = pd.read_csv(out / "bounds.csv")
    assert list(bounds.columns) == ["t", "bound", "pos_rmse_bound_m", "vel_rmse_bound_mps"]
    assert list(dict.fromkeys(bounds["bound"])) == ["cv", "truth"]
    steps = pd.read_csv(out / "compare_steps.csv")
    truth = bounds[bounds["bound"] == "truth"].set_index("t")["pos_rmse_bound_m"]
    first = steps[steps["filter"] == names[0]].set_index("t")["position_bound_truth_m"].dropna()
    np.testing.assert_allclose(first.to_numpy(), truth.loc[first.index].to_numpy(), rtol=1e-6)  # %.7g

    md = (out / "compare.md").read_text(encoding="utf-8")
    assert md.startswith("# Filter comparison: s2-compare")
    positions = [md.index(section) for section in SECTIONS]
    assert positions == sorted(positions), "sections in order"
    for name in names:
        assert f"`{name}`" in md, name
    assert f"{RUNS} runs of `{S2_COMPARE}`" in md
    assert "The target's turn runs from 300 s to 341.7 s." in md

    meta = json.loads((out / "compare.json").read_text(encoding="utf-8"))
    assert meta["kind"] == "compare" and meta["runs"] == RUNS and meta["seed"] == 2
    assert meta["scenario"]["name"] == "s2-compare"
    assert list(meta["filters"]) == names
    assert {meta["filters"][n]["engine"] for n in names} == {"fast"}, "every filter has a fast engine"
    assert meta["command"][:2] == ["radar-ekf", "compare"] and "--runs" in meta["command"]

    tradeoff = pd.read_csv(out / "tradeoff.csv")
    # s2-compare's grid: windows 3, 5, 10 and one rho, each over 7 alphas.
    assert len(tradeoff) == (3 + 1) * 7
    assert set(tradeoff["detector"]) == {"chi2_window", "fading_memory"}

    modes = pd.read_csv(out / "imm_modes.csv")
    assert set(modes["filter"]) == {"imm", "imm-turn", "imm-cv-ct", "imm-cv-lr-tuned"}
    total = modes.dropna(subset=["mean"]).groupby(["filter", "t"])["mean"].sum()
    assert np.allclose(total.to_numpy(), 1.0, atol=1e-5), "mode probabilities sum to 1 at every step"


def test_compare_figures_agree_with_the_step_tables(full_run: tuple[Path, Result]) -> None:
    """anees_inside_95, the phase RMSEs and the detection delay recomputed from
    compare_steps.csv and detection_delays.csv, without the library's code."""
    out, _ = full_run
    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    steps = pd.read_csv(out / "compare_steps.csv")
    delays = pd.read_csv(out / "detection_delays.csv")
    for name in yaml_filter_names(S2_COMPARE):
        mine = steps[steps["filter"] == name].reset_index(drop=True)
        assert len(mine) == 801
        estimated = mine[mine["runs"] > 0]
        assert (estimated["runs"] == RUNS).all(), "no run failed or started late"
        settled = estimated.iloc[SETTLE:]
        assert settled["t"].iloc[0] == estimated["t"].iloc[0] + SETTLE

        finite = settled[np.isfinite(settled["anees"])]
        inside = ((finite["anees_low"] <= finite["anees"]) & (finite["anees"] <= finite["anees_high"])).mean()
        assert value(table, name, "anees_inside_95", "all", "fraction") == pytest.approx(inside, abs=1e-12), name

        t = settled["t"]
        phases = {
            "before": t < TURN_START_S,
            "during": (t >= TURN_START_S) & (t <= TURN_END_S),
            "after": t > TURN_END_S,
        }
        for phase, mask in phases.items():
            part = settled[mask]
            # compare_steps.csv holds 7 significant digits (5e-8 relative per value): 1e-5 is
            # rounding with a wide margin, and far below any real difference of definition.
            for column, quantity in (("position_rmse_m", "position_rmse"), ("velocity_rmse_mps", "velocity_rmse")):
                pooled = math.sqrt(float((part["runs"] * part[column] ** 2).sum() / part["runs"].sum()))
                assert value(table, name, quantity, phase) == pytest.approx(pooled, rel=1e-5), (name, quantity, phase)
            # The ratio to the truth bound: the bound pooled over the same runs and steps.
            for column, bound, quantity in (
                ("position_rmse_m", "position_bound_truth_m", "position_rmse_over_bound"),
                ("velocity_rmse_mps", "velocity_bound_truth_mps", "velocity_rmse_over_bound"),
            ):
                pooled = math.sqrt(float((part["runs"] * part[column] ** 2).sum() / part["runs"].sum()))
                pooled_bound = math.sqrt(float((part["runs"] * part[bound] ** 2).sum() / part["runs"].sum()))
                ratio = value(table, name, quantity, phase)
                assert ratio == pytest.approx(pooled / pooled_bound, rel=1e-5), (name, quantity, phase)

        if name == "ekf-fixed":
            assert name not in set(delays["filter"])
            continue
        all_runs = delays[delays["filter"] == name]
        assert list(all_runs["run"]) == list(range(RUNS))
        already = float(all_runs["flagged_at_start"].mean())
        assert value(table, name, "detection_delay", "turn_start", "flagged_at_start_fraction") == pytest.approx(
            already, abs=1e-12
        )
        mine_delays = all_runs[~all_runs["flagged_at_start"]]  # a false alarm up at the start is no detection
        ranked = sorted(np.where(mine_delays["detection_delay_s"].isna(), np.inf, mine_delays["detection_delay_s"]))
        median = ranked[math.ceil(0.5 * len(ranked)) - 1]  # inverted_cdf: an observed delay, "never" ranking last
        expected = float("nan") if math.isinf(median) else median
        got = value(table, name, "detection_delay", "turn_start", "median")
        assert (math.isnan(got) and math.isnan(expected)) or got == expected, (name, got, expected)
        detected = float(mine_delays["detection_delay_s"].notna().mean())
        assert value(table, name, "detection_delay", "turn_start", "detected_fraction") == detected


IMM_ONLY = (
    "filters=[{name: imm, kind: imm, models: [{name: q, sigma_w_mps2: 0.1}, {name: m, sigma_w_mps2: 1}], "
    "transition: [[0.95, 0.05], [0.05, 0.95]], initial_probabilities: [0.9, 0.1]}]"
)


def test_imm_modes_table_raises_no_deprecation_warning(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert_ok(compare(S2_COMPARE, tmp_path / "imm", "--set", IMM_ONLY, "--no-tradeoff", "-q", runs=1))
    assert (tmp_path / "imm" / "imm_modes.csv").is_file()


def test_detection_delay_figure_raises_no_deprecation_warning(tmp_path: Path) -> None:
    chi2 = "filters=[{name: ekf-chi2, kind: ekf, q_policy: chi2_window}]"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert_ok(compare(S2_COMPARE, tmp_path / "chi2", "--set", chi2, "--no-tradeoff", "-q", runs=1))
    assert (tmp_path / "chi2" / "detection_delay.png").is_file()


# ----------------------------------------------------------------------------- same seed, same numbers


@pytest.mark.slow  # process pools of 1 and 2 workers
def test_same_seed_same_numbers_whatever_the_jobs(full_run: tuple[Path, Result], tmp_path: Path) -> None:
    """Again with the same --runs (and no trade-off, which compare.csv does not hold), then on
    two worker processes: compare.csv equal line for line apart from cpu_per_step, and the
    per-step and per-run tables byte for byte."""
    out, _ = full_run
    again = tmp_path / "again"
    assert_ok(compare(S2_COMPARE, again, "--no-tradeoff", "-q"))
    assert rows_without_cpu(again / "compare.csv") == rows_without_cpu(out / "compare.csv")
    # The reference engine's runs go to the worker processes: the UKF alone keeps it short.
    reference = ["--no-tradeoff", "--engine", "filterpy", "--set", UKF_ONLY, "-q"]
    one_job, two_jobs = tmp_path / "jobs1", tmp_path / "jobs2"
    assert_ok(compare(S2_COMPARE, one_job, *reference))
    result = compare(S2_COMPARE, two_jobs, *reference, "--jobs", "2")
    assert_ok(result)
    assert result.stdout == "", "-q prints nothing"
    command = json.loads((two_jobs / "compare.json").read_text())["command"]
    assert command[command.index("--jobs") + 1] == "2"
    assert json.loads((two_jobs / "compare.json").read_text())["reference_engine_executor"] != "1 process"
    assert rows_without_cpu(two_jobs / "compare.csv") == rows_without_cpu(one_job / "compare.csv")
    for name in ("compare_steps.csv", "detection_delays.csv"):
        assert (two_jobs / name).read_bytes() == (one_job / name).read_bytes(), name
    for name in ("compare_steps.csv", "detection_delays.csv", "imm_modes.csv"):
        assert (again / name).read_bytes() == (out / name).read_bytes(), name
    assert not (again / "tradeoff.csv").exists() and not (again / "tradeoff.png").exists()
    assert "## Detector trade-off" not in (again / "compare.md").read_text(encoding="utf-8")


UKF_ONLY = "filters=[{name: ukf, kind: ukf, q_policy: chi2_window}]"
TWINS = (
    "filters=["
    "{name: ekf-a, kind: ekf, q_policy: chi2_window}, {name: ekf-b, kind: ekf, q_policy: chi2_window}, "
    "{name: imm-a, kind: imm, models: [{name: q, sigma_w_mps2: 0.1}, {name: m, sigma_w_mps2: 3}], "
    "transition: [[0.9, 0.1], [0.1, 0.9]], initial_probabilities: [0.5, 0.5]}, "
    "{name: imm-b, kind: imm, models: [{name: q, sigma_w_mps2: 0.1}, {name: m, sigma_w_mps2: 3}], "
    "transition: [[0.9, 0.1], [0.1, 0.9]], initial_probabilities: [0.5, 0.5]}, "
    "{name: ukf-a, kind: ukf, q_policy: fixed}, {name: ukf-b, kind: ukf, q_policy: fixed}, "
    "{name: ekf-fixed, kind: ekf, q_policy: fixed}]"
)


def test_every_filter_sees_the_same_measurements(tmp_path: Path) -> None:
    """Two identically configured entries under different names filter run i's same
    measurements, so every figure but the CPU time is equal between them."""
    out = tmp_path / "twins"
    assert_ok(compare(S2_COMPARE, out, "--set", TWINS, "--no-tradeoff", "-q", runs=3))

    def without_name(path: Path, name: str, drop_cpu: bool = False) -> list[str]:
        lines = [line for line in path.read_text(encoding="utf-8").splitlines() if line.startswith(f"{name},")]
        assert lines, (path.name, name)
        return [line.split(",", 1)[1] for line in lines if not (drop_cpu and ",cpu_per_step," in line)]

    for a, b in (("ekf-a", "ekf-b"), ("imm-a", "imm-b"), ("ukf-a", "ukf-b")):
        assert without_name(out / "compare.csv", a, True) == without_name(out / "compare.csv", b, True), (a, b)
        assert without_name(out / "compare_steps.csv", a) == without_name(out / "compare_steps.csv", b), (a, b)
    for a, b in (("ekf-a", "ekf-b"), ("imm-a", "imm-b")):
        assert without_name(out / "detection_delays.csv", a) == without_name(out / "detection_delays.csv", b)
    assert without_name(out / "imm_modes.csv", "imm-a") == without_name(out / "imm_modes.csv", "imm-b")
    # The comparison is not vacuous: a differently configured filter has other figures.
    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    assert value(table, "ekf-a", "position_rmse", "after") != value(table, "ekf-fixed", "position_rmse", "after")
    # The same policy on the UKF and on the EKF: close (the same measurements), not equal.
    # Before the turn the UKF and the EKF agree to 1e-5 relative on s2 (100 runs: 0.002 %, and
    # tests/unit/filters/test_ukf.py bounds the per-step difference at 5e-3 sigma); 1 % is compare's own
    # "the same tracker" threshold (reports/compare_conclusion.py: UKF_SAME), far above that and far below the
    # 46 % by which another Q level differs (results/s2-compare: ekf-chi2-q1e4 85.8 m, 58.8 m).
    ukf, ekf = value(table, "ukf-a", "position_rmse", "before"), value(table, "ekf-fixed", "position_rmse", "before")
    assert ukf == pytest.approx(ekf, rel=0.01)


# ----------------------------------------------------------------------------- default filters


def test_scenario_without_filters_runs_the_five_defaults(tmp_path: Path) -> None:
    out = tmp_path / "s2"
    result = compare(S2, out, "--no-tradeoff", runs=3)
    assert_ok(result)
    assert result.stdout.startswith("s2: 5 filters x 3 runs in ")
    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    assert list(dict.fromkeys(table["filter"])) == DEFAULT_FILTERS
    meta = json.loads((out / "compare.json").read_text(encoding="utf-8"))
    assert list(meta["filters"]) == DEFAULT_FILTERS
    assert [meta["filters"][n]["kind"] for n in DEFAULT_FILTERS] == ["ekf", "ekf", "ekf", "imm", "ukf"]
    assert [meta["filters"][n]["q_policy"] for n in DEFAULT_FILTERS] == [
        "fixed",
        "chi2_window",
        "fading_memory",
        "imm",
        "chi2_window",
    ]
    # s2's filter and detector sections: sigma_w 0.1, L = 5, alpha = 0.01, Q x 10; IMM between 0.1 and 0.1 sqrt(10).
    assert "rho=0.8" in meta["filters"]["ekf-fading"]["description"]
    assert "0.316228" in meta["filters"]["imm"]["description"]
    md = (out / "compare.md").read_text(encoding="utf-8")
    for name in DEFAULT_FILTERS:
        assert f"`{name}`" in md


# ----------------------------------------------------------------------------- bad input

BAD_FILES = [
    ("unknown_filter_kind", "filters[1].kind", ["expected one of ekf, imm, plugin, ukf, got 'kalman'"]),
    ("unknown_key_in_filter", "filters[1]", ["q_facter", "unknown key"]),
    ("duplicate_filter_names", "filters[2].name", ["not used by another filter", "'ekf-a'"]),
    ("imm_rows_not_summing_to_one", "filters[1].transition[1]", ["summing to 1", "got 0.9"]),
    ("imm_transition_wrong_size", "filters[0].transition", ["expected 2 rows", "got 3"]),
    ("imm_initial_probabilities_not_summing_to_one", "filters[0].initial_probabilities", ["summing to 1", "0.8"]),
    ("rho_with_chi2_window", "filters[0].rho", ["fading_memory", "chi2_window"]),
    ("window_with_fading_memory", "filters[1].window", ["chi2_window", "fading_memory"]),
    ("q_factor_with_fixed", "filters[0].q_factor", ["fixed"]),
    ("rho_out_of_range", "filters[1]", ["rho", "expected <= 0.99, got 1.2"]),
    ("turn_noise_on_cv_ekf", "filters[0].turn_rate_noise_dps2", ["only used with motion ct", "cv"]),
    ("motion_on_ukf", "filters[0].motion", ["unknown key for kind ukf", "sigma_points"]),
    ("imm_model_unknown_motion", "filters[0].models[1].motion", ["expected 'cv', 'ct' or 'fixed_turn', got 'singer'"]),
    ("ct_turn_noise_negative", "filters[0].turn_rate_noise_dps2", ["expected > 0, got -0.3"]),
]


@pytest.mark.parametrize(("name", "path", "needles"), BAD_FILES, ids=[case[0] for case in BAD_FILES])
def test_bad_filter_entry_gives_one_line_and_writes_nothing(
    name: str, path: str, needles: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    file = COMPARE_DATA / f"{name}.yaml"
    out = tmp_path / "out"
    assert_one_line_error(compare(file, out), f"error: {file}: {path}", *needles)
    assert not out.exists(), "the --out folder is not created"
    assert list(tmp_path.iterdir()) == [], "nothing is written anywhere"
    checked = invoke("validate", file)
    assert checked.exit_code == 2 and f"{file}: {path}" in checked.stderr


@pytest.mark.parametrize(
    ("file", "extra", "expected"),
    [
        (COMPARE_DATA / "rho_out_of_range.yaml", (), "filters[1].rho: expected <= 0.99, got 1.2"),
        (
            COMPARE_DATA / "unknown_key_in_filter.yaml",
            (),
            "filters[1].q_facter: unknown key for kind ekf (did you mean 'q_factor'?)",
        ),
        (S2_COMPARE, ("--set", "filters[6].sigma_points.alpha=0"), "filters[6].sigma_points.alpha: expected > 0"),
    ],
    ids=["rho_out_of_range", "unknown_key_in_filter", "ukf_sigma_points_alpha"],
)
def test_field_errors_inside_a_filter_entry_name_the_field(
    file: Path, extra: tuple[str, ...], expected: str, tmp_path: Path
) -> None:
    assert_one_line_error(compare(file, tmp_path / "out", *extra), f"{file}: {expected}")


BAD_SETS = [
    ("filters[0].kind=kalman", "filters[0]", ["'kalman'"]),
    ("filters[1].name=ekf-fixed", "filters[1].name", ["not used by another filter", "'ekf-fixed'"]),
    ("filters[1].rho=0.5", "filters[1].rho", ["fading_memory"]),
    ("filters[2].window=4", "filters[2].window", ["chi2_window"]),
    ("filters[0].q_factor=5", "filters[0].q_factor", ["fixed"]),
    ("filters[2].rho=1.5", "filters[2]", ["rho", "expected <= 0.99, got 1.5"]),
    ("filters[0].colour=red", "--set filters[0].colour", ["unknown key"]),
    ("filters[10].kind=ekf", "--set filters[10].kind", ["no list item [10]", "has 10"]),
]


@pytest.mark.parametrize(("override", "path", "needles"), BAD_SETS, ids=[case[0] for case in BAD_SETS])
def test_bad_filter_override_gives_one_line_and_writes_nothing(
    override: str, path: str, needles: list[str], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    result = compare(S2_COMPARE, out, "--set", override)
    assert_one_line_error(result, f"error: {S2_COMPARE}: {path}", *needles)
    assert not out.exists()


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("filters[4].transition=[[0.9, 0.05], [0.05, 0.95]]", "filters[4].transition[0]: expected probabilities"),
        ("filters[4].initial_probabilities=[0.8, 0.1]", "filters[4].initial_probabilities: expected probabilities"),
    ],
)
def test_override_of_imm_fields_is_checked_like_the_file(override: str, expected: str, tmp_path: Path) -> None:
    """--set reaches the keys only IMM entries have, and the result is checked like the file."""
    out = tmp_path / "out"
    assert_one_line_error(compare(S2_COMPARE, out, "--set", override), f"{S2_COMPARE}: {expected}")
    assert not out.exists()


@pytest.mark.parametrize(
    ("option", "needle"),
    [
        (("--runs", "0"), "error: --runs: expected a number of runs from 1 to 1000000, got 0"),
        (("--jobs", "0"), "error: --jobs: expected 1 to 256 worker processes, got 0"),
    ],
)
def test_bad_runs_or_jobs(option: tuple[str, str], needle: str, tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = invoke("compare", S2_COMPARE, "--out", out, *option)
    assert_one_line_error(result, needle)
    assert not out.exists()


def test_missing_scenario_file(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert_one_line_error(compare(tmp_path / "nope.yaml", out), "nope.yaml: no such file")
    assert not out.exists()


# ----------------------------------------------------------------------------- the results folder

CHEAP = ("--set", "filters=[{name: only, kind: ekf, q_policy: fixed}]", "--no-tradeoff", "-q")


def test_folder_of_other_results_needs_force(tmp_path: Path) -> None:
    out = tmp_path / "shared"
    assert_ok(invoke("run", S2, "--out", out, "-q"))
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    refused = compare(S2_COMPARE, out, *CHEAP, runs=1)
    assert_one_line_error(refused, f"error: {out}: holds ", "--force")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before, "the run's results are untouched"

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious", encoding="utf-8")
    assert_one_line_error(compare(S2_COMPARE, mine, *CHEAP, runs=1), "not radar-ekf results", "--force")
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]

    other = tmp_path / "other-compare"
    assert_ok(compare(S2, other, *CHEAP[2:], runs=1))  # compare results of another scenario, 's2'
    assert_one_line_error(compare(S2_COMPARE, other, *CHEAP, runs=1), "holds the compare results of 's2'")

    assert_ok(compare(S2_COMPARE, out, *CHEAP, "--force", runs=1))
    assert not (out / "run.json").exists(), "--force replaces the folder whole"
    assert json.loads((out / "compare.json").read_text())["scenario"]["name"] == "s2-compare"


def test_own_earlier_compare_results_are_replaced_without_force(tmp_path: Path) -> None:
    out = tmp_path / "c"
    assert_ok(compare(S2_COMPARE, out, *CHEAP, runs=1))
    (out / "stale.txt").write_text("from before", encoding="utf-8")
    assert_ok(compare(S2_COMPARE, out, *CHEAP, runs=2))
    assert json.loads((out / "compare.json").read_text())["runs"] == 2
    assert not (out / "stale.txt").exists(), "the folder is replaced whole"
    assert [p.name for p in tmp_path.iterdir()] == ["c"], "no staging folder is left behind"


# ----------------------------------------------------------------------------- no manoeuvre


@pytest.fixture(scope="module")
def straight_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, Result]]:
    """s2-compare without its turn, with the trade-off asked for (it is skipped: no turn)."""
    out = tmp_path_factory.mktemp("straight") / "s"
    result = compare(S2_COMPARE, out, "--set", "target.maneuvers=[]", runs=3)
    assert_ok(result)
    yield out, result


def test_manoeuvre_free_scenario(straight_run: tuple[Path, Result]) -> None:
    out, result = straight_run
    names = yaml_filter_names(S2_COMPARE)
    assert result.stdout.startswith("s2-compare: 10 filters x 3 runs in ")
    assert "pos RMSE settled" in result.stdout
    files = {p.name for p in out.iterdir()}
    assert {"compare.csv", "compare.md", "compare_steps.csv", "compare.json", "imm_modes.csv"} <= files
    assert not files & {"tradeoff.csv", "tradeoff.png", "detection_delay.png"}, "trade-off skipped, no delays"

    table = pd.read_csv(out / "compare.csv", keep_default_na=False, na_values=[""])
    assert list(dict.fromkeys(table["filter"])) == names
    assert "detection_delay" not in set(table["quantity"])
    assert "peak_position_error_after_turn_start" not in set(table["quantity"])
    rmse = table[table["quantity"].isin(["position_rmse", "velocity_rmse"])]
    assert set(rmse["phase"]) == {"before"}, "no during/after RMSE rows"
    assert len(rmse) == 2 * len(names)
    convergence = table[table["quantity"] == "convergence_time"]
    assert set(convergence["phase"]) == {"before_maneuver"}
    ratios = table[table["quantity"] == "position_rmse_over_bound"]
    assert set(ratios["phase"]) == {"before"} and len(ratios) == len(names), "one ratio per filter, before only"
    assert (ratios["value"] > 0.8).all()
    assert list(dict.fromkeys(pd.read_csv(out / "bounds.csv")["bound"])) == ["cv", "truth"]
    alarms = table[table["quantity"] == "false_alarm_rate"]
    assert list(alarms["filter"]) == [n for n in names if n != "ekf-fixed"]
    assert alarms["value"].notna().all()
    # a convergence time can be "never", and a loss time has no value where no run is lost
    assert np.isfinite(table["value"][~table["quantity"].isin(["convergence_time", "track_loss_time"])]).all()

    md = (out / "compare.md").read_text(encoding="utf-8")
    for section in SECTIONS:
        assert (section in md) == (section != "## Detector trade-off"), section
    assert "no manoeuvre" in md
    assert "The target's turn runs" not in md
    assert "position RMSE during" not in md and "position RMSE after" not in md
    for name in names:
        assert f"`{name}`" in md


def test_manoeuvre_free_scenario_has_no_detection_delay_rows(straight_run: tuple[Path, Result]) -> None:
    out, _ = straight_run
    delays = pd.read_csv(out / "detection_delays.csv")
    assert delays.empty, delays.head()
