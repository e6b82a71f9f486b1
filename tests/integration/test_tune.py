"""``radar-ekf tune``: a study over common tuning runs, its untuned trial equal to compare's own
figure on the same runs, best.yaml valid scenario keys, a resumed study that keeps its trials
and proposes new ones, the same study twice the same (on one job and on two), a Pareto study,
the reference objective over the scenario's own filter section, and bad study files one line."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import ROOT

SCENARIO = ROOT / "scenarios" / "s2-compare.yaml"


def invoke(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def study_file(tmp_path: Path, **changes: object) -> Path:
    """The paper's chi-square EKF of s2-compare, its sigma_w and Q factor searched on 8 runs."""
    data = {
        "scenario": str(SCENARIO),
        "filter": "ekf-chi2",
        "space": {"sigma_w_mps2": {"log_uniform": [0.03, 3]}, "q_factor": {"log_uniform": [2, 1000]}},
        "trials": 4,
        "runs": 8,
        "validation_runs": 8,
        "seed": 3,
        **changes,
    }
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_a_study_writes_its_files_and_its_first_trial_is_the_untuned_entry(tmp_path: Path) -> None:
    out = tmp_path / "tuned"
    result = invoke("tune", str(study_file(tmp_path)), "--out", str(out), "-q")
    assert result.exit_code == 0, result.output
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials["state"]) == ["COMPLETE"] * 4
    assert trials.loc[0, "sigma_w_mps2"] == 0.1 and trials.loc[0, "q_factor"] == 10.0  # the entry's own
    # Common random numbers: the untuned trial's objective is compare's worst ratio on the same 8 runs.
    compared = tmp_path / "compared"
    assert invoke("compare", str(SCENARIO), "--runs", "8", "--out", str(compared), "--no-tradeoff", "-q").exit_code == 0
    table = pd.read_csv(compared / "compare.csv")
    mine = table[(table["filter"] == "ekf-chi2") & table["quantity"].str.endswith("_rmse_over_bound")]
    assert trials.loc[0, "value"] == float(f"{mine['value'].max():.7g}")
    # best.yaml is scenario keys as written: a scenario with them compares.
    best = yaml.safe_load((out / "best.yaml").read_text(encoding="utf-8"))
    assert list(best) == ["filters"] and [e["name"] for e in best["filters"]] == ["ekf-chi2"]
    scenario = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    scenario.update(best)
    pasted = tmp_path / "pasted.yaml"
    pasted.write_text(yaml.safe_dump(scenario), encoding="utf-8")
    assert invoke("validate", str(pasted)).exit_code == 0
    text = (out / "tune.md").read_text(encoding="utf-8")
    assert "validation runs" in text and "| `sigma_w_mps2` | 0.1 |" in text
    assert (out / "history.png").is_file() and (out / "parameters.png").is_file()


def test_two_jobs_give_the_same_trials_twice_on_the_same_common_runs(tmp_path: Path) -> None:
    """Rounds of two trials: the same trials every time (whichever worker is faster), the
    untuned trial's value the same as in this process (the workers simulate the same runs), and
    past the 10 start-up trials other proposals than one job's (a round is proposed before
    either of its values is known)."""
    path = study_file(tmp_path, trials=14)
    runs = {}
    for name, jobs in (("one", "1"), ("two", "2"), ("again", "2")):
        assert invoke("tune", str(path), "--out", str(tmp_path / name), "--jobs", jobs, "-q").exit_code == 0
        runs[name] = pd.read_csv(tmp_path / name / "trials.csv").drop(columns="seconds")
    assert runs["two"].equals(runs["again"])
    assert runs["two"].loc[0].equals(runs["one"].loc[0])
    settings = ["sigma_w_mps2", "q_factor"]
    assert not runs["two"][settings].round(12).duplicated().any(), "a round's trials differ"
    assert runs["two"][settings].iloc[:10].equals(runs["one"][settings].iloc[:10]), "the start-up trials are one draw"
    assert not runs["two"][settings].iloc[10:].equals(runs["one"][settings].iloc[10:])
    result = invoke("tune", str(path), "--out", str(tmp_path / "both"), "--jobs", "2", "--cluster", "local:2")
    assert result.exit_code == 2 and "not both" in result.output


def test_an_objective_with_nothing_to_measure_scores_inf_and_the_study_ends(tmp_path: Path) -> None:
    """A scenario without a manoeuvre has no 'during' phase: the objective is inf (NaN would
    make Optuna fail every trial, and the study would never reach its count)."""
    data = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    data["target"]["maneuvers"] = []
    (tmp_path / "straight.yaml").write_text(yaml.safe_dump(data), encoding="utf-8")
    path = study_file(tmp_path, scenario="straight.yaml", trials=3, objective={"quantity": "position_rmse",
                                                                             "phase": "during"})  # fmt: skip
    assert invoke("tune", str(path), "--out", str(tmp_path / "inf"), "-q").exit_code == 0
    trials = pd.read_csv(tmp_path / "inf" / "trials.csv")
    assert list(trials["state"]) == ["COMPLETE"] * 3 and np.isinf(trials["value"]).all()


def test_a_pareto_study_validates_its_front_and_best_yaml_holds_each(tmp_path: Path) -> None:
    path = study_file(tmp_path, trials=6, objective=["worst_ratio", "anees"])
    out = tmp_path / "pareto"
    assert invoke("tune", str(path), "--out", str(out), "-q").exit_code == 0
    trials = pd.read_csv(out / "trials.csv")
    assert {"value_0", "value_1"} <= set(trials.columns) and set(trials["state"]) == {"COMPLETE"}
    values = trials[["value_0", "value_1"]].to_numpy()
    front = [i for i in range(len(values)) if not ((values <= values[i]).all(1) & (values < values[i]).any(1)).any()]
    best = yaml.safe_load((out / "best.yaml").read_text(encoding="utf-8"))
    names = [e["name"] for e in best["filters"]]
    assert names == [f"ekf-chi2-trial{n}" for n in sorted(trials.loc[front, "number"],
                     key=lambda n: (trials.loc[n, "value_0"], n))][: len(names)] and names  # fmt: skip
    scenario = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    scenario.update(best)
    pasted = tmp_path / "pasted.yaml"
    pasted.write_text(yaml.safe_dump(scenario), encoding="utf-8")
    assert invoke("validate", str(pasted)).exit_code == 0
    assert (out / "pareto.png").is_file() and "Pareto front" in (out / "tune.md").read_text(encoding="utf-8")


def test_the_reference_objective_over_the_scenario_filter_section_is_the_table_distance(tmp_path: Path) -> None:
    """The paper's filter (a scenario without filters:, compare's default ekf-chi2), its
    scenario's sigma_w and initialisation searched against the paper's Table 2: the untuned
    trial's value is the RMS log ratio of compare's own median convergence times to the table."""
    s2 = ROOT / "scenarios" / "s2.yaml"
    path = study_file(tmp_path, scenario=str(s2), trials=3, objective="reference", space={
        "scenario.filter.sigma_w_mps2": {"log_uniform": [0.03, 1]},
        "scenario.filter.init.method": {"choice": ["two_point", "assumed"]},
        "scenario.filter.init.assumed_speed_mps": {"uniform": [300, 500]},
    })  # fmt: skip
    # assumed needs its other inputs: the scenario is given them through a copy
    data = yaml.safe_load(s2.read_text(encoding="utf-8"))
    data["filter"]["init"].update(assumed_speed_mps=400, assumed_course_deg=170, sigma_speed_mps=50,
                                  sigma_course_deg=20)  # fmt: skip
    scenario = tmp_path / "s2-init.yaml"
    scenario.write_text(yaml.safe_dump(data), encoding="utf-8")
    study = yaml.safe_load(path.read_text(encoding="utf-8"))
    study["scenario"] = str(scenario)
    path.write_text(yaml.safe_dump(study), encoding="utf-8")
    out = tmp_path / "paper"
    assert invoke("tune", str(path), "--out", str(out), "-q").exit_code == 0
    trials = pd.read_csv(out / "trials.csv")
    assert trials.loc[0, "scenario.filter.init.method"] == "two_point"
    compared = tmp_path / "compared"
    assert invoke("compare", str(scenario), "--runs", "8", "--out", str(compared), "--no-tradeoff", "-q").exit_code == 0
    table = pd.read_csv(compared / "compare.csv")
    medians = table[(table["filter"] == "ekf-chi2") & (table["quantity"] == "convergence_time")
                    & (table["statistic"] == "median")]  # fmt: skip
    terms = []
    for phase in ("before_maneuver", "after_maneuver"):
        for parameter, paper in data["reference"][phase].items():
            ours = medians[(medians["phase"] == phase) & (medians["parameter"] == parameter.removesuffix("_s"))]
            value = float(ours["value"].iloc[0])
            terms.append(math.inf if np.isnan(value) else math.log(max(value, 1.0) / max(paper, 1.0)) ** 2)
    assert trials.loc[0, "value"] == pytest.approx(math.sqrt(np.mean(terms)), rel=1e-6)  # 7 written digits
    best = yaml.safe_load((out / "best.yaml").read_text(encoding="utf-8"))
    assert set(best) == {"filters", "filter"} and best["filter"]["init"]["method"] in ("two_point", "assumed")
    text = (out / "tune.md").read_text(encoding="utf-8")
    assert "## Convergence beside the reference" in text and "| before the manoeuvre | speed | 43 |" in text


def test_a_resumed_study_keeps_its_trials_and_the_same_study_twice_is_the_same(tmp_path: Path) -> None:
    path = study_file(tmp_path)
    first, again = tmp_path / "first", tmp_path / "again"
    assert invoke("tune", str(path), "--out", str(first), "--trials", "3", "-q").exit_code == 0
    before = pd.read_csv(first / "trials.csv")
    assert invoke("tune", str(path), "--out", str(first), "--trials", "5", "--resume", "-q").exit_code == 0
    after = pd.read_csv(first / "trials.csv")
    assert len(after) == 5 and after.iloc[:3].drop(columns="seconds").equals(before.drop(columns="seconds"))
    params = after[["sigma_w_mps2", "q_factor"]].round(12)
    assert not params.duplicated().any(), "a resumed study proposes new settings"
    assert invoke("tune", str(path), "--out", str(again), "--trials", "3", "-q").exit_code == 0
    twice = pd.read_csv(again / "trials.csv")
    assert twice.drop(columns="seconds").equals(before.drop(columns="seconds"))


def test_bad_studies_are_one_line(tmp_path: Path) -> None:
    def refused(expected: str, *extra: str, **changes: object) -> None:
        result = invoke("tune", str(study_file(tmp_path, **changes)), "--out", str(tmp_path / "never"), *extra)
        assert result.exit_code == 2 and expected in result.output, result.output
        assert len(result.output.strip().splitlines()) == 1

    refused("filter: expected one of the scenario's filters", filter="no-such")
    refused("space.sigma_w_mps2: at 30000", space={"sigma_w_mps2": {"uniform": [1, 30000]}})
    refused("space.rho_typo: expected a field", space={"rho_typo": {"uniform": [0.1, 0.9]}})
    refused("expected [lo, hi] with lo < hi", space={"sigma_w_mps2": {"uniform": [3, 1]}})
    refused("scenario: no such file", scenario="missing.yaml")
    refused("space.scenario.radar.dt_s: expected a field of the scenario's filter or detector section",
            space={"scenario.radar.dt_s": {"uniform": [1, 2]}})  # fmt: skip
    refused("space.scenario.filter.sigma_w_mps2: at -1", space={"scenario.filter.sigma_w_mps2": {"uniform": [-1, 1]}})
    data = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    del data["reference"]
    (tmp_path / "unreferenced.yaml").write_text(yaml.safe_dump(data), encoding="utf-8")
    refused("objective: expected a scenario with a reference", objective="reference", scenario="unreferenced.yaml")
    refused("expected one objective or a list of 2 to 4", objective=["anees"])
    refused("--jobs: expected 1 to", "--jobs", "0")
    out = tmp_path / "held"
    assert invoke("tune", str(study_file(tmp_path)), "--out", str(out), "--trials", "1", "-q").exit_code == 0
    result = invoke("tune", str(study_file(tmp_path)), "--out", str(out), "--trials", "1")
    assert result.exit_code == 2 and "use --resume" in result.output
    # resuming with another objective, or from a file that is no study: one line, nothing mixed in
    changed = invoke("tune", str(study_file(tmp_path, objective="anees")), "--out", str(out), "--resume")
    assert changed.exit_code == 2 and "another definition" in changed.output, changed.output
    assert len(changed.output.strip().splitlines()) == 1
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "study.db").write_text("not a database", encoding="utf-8")
    result = invoke("tune", str(study_file(tmp_path)), "--out", str(broken), "--resume")
    assert result.exit_code == 2 and "cannot open it as a study" in result.output, result.output
    assert len(result.output.strip().splitlines()) == 1


def test_the_api_runs_a_study_and_returns_its_trials(tmp_path: Path) -> None:
    import radar_ekf as rk

    frame = rk.tune(study_file(tmp_path, runs=4, validation_runs=4), tmp_path / "api", trials=2)
    assert list(frame["number"]) == [0, 1] and set(frame["state"]) == {"COMPLETE"}
    assert (tmp_path / "api" / "tune.md").is_file() and (tmp_path / "api" / "history.png").is_file()


@pytest.mark.slow
def test_an_interrupted_study_keeps_its_trials_and_resumes_to_the_count(tmp_path: Path) -> None:
    """Ctrl-C (SIGINT) after a few trials: exit 130 with one line, the finished trials kept in
    study.db; --resume then reaches the trial count asked for."""
    path = study_file(tmp_path, trials=40)
    out = tmp_path / "interrupted"
    command = [sys.executable, "-m", "radar_ekf", "tune", str(path), "--out", str(out)]
    # Ctrl-C as a terminal delivers it (a runner started in the background inherits SIGINT ignored).
    restore = lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)  # noqa: E731
    with subprocess.Popen(command, cwd=ROOT, stderr=subprocess.PIPE, text=True, preexec_fn=restore) as process:
        assert process.stderr is not None
        seen = 0
        for line in process.stderr:
            seen += line.startswith("  trial ")
            if seen == 3:
                process.send_signal(signal.SIGINT)
                break
        rest = process.stderr.read()
        assert process.wait(timeout=120) == 130, rest
    assert "finished trials are kept" in rest
    import optuna

    kept = optuna.load_study(study_name="study", storage=f"sqlite:///{out / 'study.db'}").trials
    finished = [t for t in kept if t.state.name in ("COMPLETE", "PRUNED")]
    assert 3 <= len(finished) < 40
    assert invoke("tune", str(path), "--out", str(out), "--resume", "-q").exit_code == 0
    trials = pd.read_csv(out / "trials.csv")
    assert int(trials["state"].isin(["COMPLETE", "PRUNED"]).sum()) == 40
    assert trials.iloc[: len(finished)]["number"].tolist() == [t.number for t in finished]
