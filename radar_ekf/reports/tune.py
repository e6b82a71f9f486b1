"""The files of ``radar-ekf tune`` beside its study.db: trials.csv (every trial), best.yaml (the
tuned filter entry, ready to paste into a scenario's ``filters:``), tune.md (the winner, its
validation against the untuned entry and the bound, the parameters' importances) and the
figures. Each file is written whole or not at all."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import yaml

from radar_ekf.atomic import write_text_atomic
from radar_ekf.experiments.tuning import TuneResult
from radar_ekf.phases import PHASE_NAMES
from radar_ekf.reports.common import fmt_num


def trials_frame(result: TuneResult) -> pd.DataFrame:
    return pd.DataFrame(result.trials)


def best_yaml(result: TuneResult) -> str:
    """The tuned entry as a ``filters:`` list item (only the fields the user set, or tuned)."""
    entry = result.best.model_dump(exclude_none=True, exclude_defaults=False)
    note = (f"# radar-ekf tune {result.study.name}: the best of {len(result.trials)} trials on "
            f"{result.study.runs} tuning runs of {result.scenario.name} (objective {objective_name(result)} "
            f"{fmt_num(result.best_value)}; {fmt_num(result.validation_objective['tuned'])} on "
            f"{result.study.validation_runs} validation runs)\n")  # fmt: skip
    return note + yaml.safe_dump([entry], sort_keys=False)


def objective_name(result: TuneResult) -> str:
    objective = result.study.objective
    return objective if isinstance(objective, str) else f"{objective.quantity} {objective.phase}"


def _cell(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{value:.2f}"


def tune_markdown(result: TuneResult) -> str:
    study = result.study
    complete = [t for t in result.trials if t["state"] == "COMPLETE"]
    lines = [
        f"# Tuning study: {study.name}",
        "",
        f"{study.description.rstrip('.') + '. ' if study.description else ''}The entry `{study.filter}` of "
        f"`{result.scenario.name}`, its settings searched by Optuna's TPE sampler (seed {study.seed}) over "
        f"{len(complete)} finished trials, each filtering the same {study.runs} tuning runs (runs 0 to "
        f"{study.runs - 1}: common random numbers, simulated once). Objective: `{objective_name(result)}` "
        f"(lower is better; `worst_ratio` is the largest RMSE over the `truth` bound over the phases and over "
        f"position and velocity; a setting that loses a run scores inf). The best trial was then filtered on "
        f"{study.validation_runs} validation runs the search never saw (runs {study.runs} to "
        f"{study.runs + study.validation_runs - 1}), beside the untuned entry.",
        "",
        "## The winner",
        "",
        "| parameter | untuned | tuned |",
        "|---|---|---|",
    ]
    from radar_ekf.experiments.tuning import untuned_values

    untuned = untuned_values(study, result.untuned, result.scenario) or {}
    for path, value in result.best_params.items():
        before = untuned.get(path)
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        was = "–" if before is None else (f"{before:.4g}" if isinstance(before, float) else str(before))
        lines.append(f"| `{path}` | {was} | {shown} |")
    lines += [
        "",
        f"Objective: {fmt_num(result.best_value)} on the tuning runs; on the validation runs "
        f"{fmt_num(result.validation_objective['tuned'])} tuned against "
        f"{fmt_num(result.validation_objective['untuned'])} untuned. `best.yaml` holds the tuned entry, "
        "ready to paste into a scenario's `filters:`.",
        "",
        "## Against the bound",
        "",
        "RMSE over the `truth` bound, pooled over the runs and the steps of each phase (compare.csv's "
        "`*_rmse_over_bound`).",
        "",
        "| | " + " | ".join(f"{q} {p}" for p in PHASE_NAMES for q in ("position", "velocity")) + " |",
        "|---|" + "---|" * (2 * len(PHASE_NAMES)),
        "| the bound (validation runs) | " + " | ".join(
            fmt_num(result.bound[(p, q)]) + (" m" if q == "position" else " m/s")
            for p in PHASE_NAMES for q in ("position", "velocity")) + " |",
    ]  # fmt: skip
    for label, table in (("untuned, tuning runs", result.tuning["untuned"]),
                         ("tuned, tuning runs", result.tuning["tuned"]),
                         ("untuned, validation runs", result.validation["untuned"]),
                         ("tuned, validation runs", result.validation["tuned"])):  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(_cell(table[(p, q)]) for p in PHASE_NAMES
                                                   for q in ("position", "velocity")) + " |")  # fmt: skip
    if result.importances:
        lines += ["", "## Importances", "",
                  "Each parameter's importance over the finished trials (Optuna's PED-ANOVA: how differently "
                  "it is distributed in the best trials than in all; normalised to sum to 1): which settings "
                  "matter here (`importances.png`).", "",
                  "| parameter | importance |", "|---|---|"]  # fmt: skip
        lines += [f"| `{name}` | {value:.2f} |" for name, value in result.importances.items()]
    lines += ["", "## Files", "",
              "- `trials.csv`: every trial: its number, state, objective value, parameters and seconds",
              "- `best.yaml`: the tuned entry", "- `study.db`: the study (Optuna's SQLite storage; `--resume` goes on)",
              "- `history.png`: the objective trial by trial, with the best so far; `importances.png`",
              ""]  # fmt: skip
    return "\n".join(lines)


def write_tune_results(result: TuneResult, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "trials.csv", trials_frame(result).to_csv(index=False, float_format="%.7g"))
    write_text_atomic(out / "best.yaml", best_yaml(result))
    write_text_atomic(out / "tune.md", tune_markdown(result))
    from radar_ekf.reports.plots import tune as figures

    name = result.study.name
    figures.history_figure(out / "history.png", f"{name}: {len(result.trials)} trials", trials_frame(result),
                           objective_name(result))  # fmt: skip
    if result.importances:
        figures.importance_figure(out / "importances.png", f"{name}: importances", result.importances)
