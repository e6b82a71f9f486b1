"""The files of ``radar-ekf tune`` beside its study.db: trials.csv (every trial), best.yaml (the
tuned filter entry, or the Pareto front's, ready to paste into a scenario), tune.md (the winner,
its validation against the untuned entry and the bound, the convergence times beside the
scenario's reference table, the parameters' importances) and the figures. Each file is written
whole or not at all."""

from __future__ import annotations

import math
import typing
from pathlib import Path

import pandas as pd
import yaml

from radar_ekf.evaluation.metrics import PARAMETERS
from radar_ekf.evaluation.phases import PHASE_NAMES
from radar_ekf.experiments.tuning_study import Candidate, TuneResult, untuned_values
from radar_ekf.files.atomic import write_text_atomic
from radar_ekf.reports.common import fmt_num
from radar_ekf.scenario.study import objective_label
from radar_ekf.scenario.study_loading import SCENARIO, SECTIONS

QUANTITIES = ("position", "velocity")
REFERENCE_LABELS = {"before_maneuver": "before the manoeuvre", "after_maneuver": "after it starts"}


def trials_frame(result: TuneResult) -> pd.DataFrame:
    """trials.csv: a trial per row; its values as Optuna was told them (7 significant digits),
    its settings at full precision (they rebuild the trial exactly), the chunks of tuning runs
    it filtered (fewer than all: pruned there), its seconds to 1 ms."""
    frame = pd.DataFrame(result.trials)
    if "seconds" in frame:
        frame["seconds"] = frame["seconds"].round(3)
    return frame


def validation_frame(result: TuneResult) -> pd.DataFrame:
    """validation.csv: the untuned entry and the winner(s), each on the tuning and the validation
    runs: the objectives, RMSE over the truth bound per phase, the bound itself and the median
    convergence times (NaN: not converged in half the runs), at full precision."""
    rows = []
    for c in (result.untuned, *result.chosen):
        base = {"candidate": c.label, "trial": c.number}
        for runs in ("tuning", "validation"):
            for name, value in zip(objective_names(result), getattr(c, f"{runs}_values"), strict=True):
                rows.append({**base, "runs": runs, "quantity": name, "phase": "", "value": value})
            for (phase, q), value in getattr(c, runs).items():
                rows.append({**base, "runs": runs, "quantity": f"{q}_rmse_over_bound", "phase": phase, "value": value})
        for (phase, q), value in c.bound.items():
            rows.append({**base, "runs": "validation", "quantity": f"{q}_bound", "phase": phase, "value": value})
        for (phase, parameter), median in c.convergence.items():
            rows.append({**base, "runs": "validation", "quantity": f"{parameter}_convergence_median_s", "phase": phase,
                         "value": math.nan if median is None else median})  # fmt: skip
    return pd.DataFrame(rows)


def objective_names(result: TuneResult) -> list[str]:
    return [objective_label(o) for o in result.study.objectives]


def tuned_sections(result: TuneResult) -> list[str]:
    """The scenario sections (``filter``, ``detector``) the study's space sets."""
    return [name for name in SECTIONS if any(p.startswith(f"{SCENARIO}{name}.") for p in result.study.space)]


def best_yaml(result: TuneResult) -> str:
    """The winner as scenario keys: ``filters:`` with the tuned entry (a Pareto study: one entry
    per validated trial of its front, named ``<entry>-trial<N>``), and the scenario's ``filter``
    or ``detector`` section whole when the space sets it."""
    pareto = len(result.study.objectives) > 1
    entries = []
    for chosen in result.chosen:
        entry = chosen.entry.model_dump(exclude_none=True, exclude_defaults=False)
        if pareto:
            entry["name"] = f"{chosen.entry.name}-{chosen.label.replace(' ', '')}"
        entries.append(entry)
    data: dict[str, typing.Any] = {"filters": entries}
    for name in tuned_sections(result):
        data[name] = getattr(result.best.scenario, name).model_dump(exclude_none=True)
    what = f"the Pareto front's {len(result.chosen)} validated trials" if pareto else "the best"
    values = ", ".join(f"{n} {fmt_num(v)}" for n, v in zip(objective_names(result), result.best.tuning_values,
                                                             strict=True))  # fmt: skip
    note = (f"# radar-ekf tune {result.study.name}: {what} of {len(result.trials)} trials on {result.study.runs} "
            f"tuning runs of {result.scenario.name} (first: {values}). Paste these keys into a scenario: the "
            f"entries into its filters: list, a filter: or detector: section in place of its own.\n")  # fmt: skip
    return note + yaml.safe_dump(data, sort_keys=False)


def _cell(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{value:.2f}"


def _shown(value: typing.Any) -> str:
    if value is None:
        return "–"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _header(result: TuneResult) -> list[str]:
    study = result.study
    complete = [t for t in result.trials if t["state"] == "COMPLETE"]
    pruned = [t for t in result.trials if t["state"] == "PRUNED"]
    rounds = "one trial at a time" if result.workers == 1 else f"in rounds of {result.workers} trials (one per worker)"
    names = objective_names(result)
    objectives = (f"Objective: `{names[0]}`" if len(names) == 1
                  else "Objectives (a Pareto front): " + ", ".join(f"`{n}`" for n in names))  # fmt: skip
    return [
        f"# Tuning study: {study.name}",
        "",
        f"{study.description.rstrip('.') + '. ' if study.description else ''}The entry `{study.filter}` of "
        f"`{result.scenario.name}`, its settings searched by Optuna's TPE sampler (seed {study.seed}) {rounds}: "
        f"{len(complete)} trials complete and {len(pruned)} pruned, each filtering the same {study.runs} tuning "
        f"runs (runs 0 to {study.runs - 1}: common random numbers, simulated once). {objectives} (lower is "
        f"better; `worst_ratio` is the largest RMSE over the `truth` bound over the phases and over position and "
        f"velocity; `reference` the RMS log ratio of the median convergence times to the scenario's reference "
        f"table; a setting that loses a run scores inf). The winner was then filtered on {study.validation_runs} "
        f"validation runs the search never saw (runs {study.runs} to {study.runs + study.validation_runs - 1}), "
        f"beside the untuned entry.",
        "",
    ]


def _settings_table(result: TuneResult) -> list[str]:
    untuned = untuned_values(result.study, result.untuned.entry, result.scenario) or {}
    chosen = result.chosen
    lines = ["| | untuned | " + " | ".join(c.label for c in chosen) + " |", "|---|---|" + "---|" * len(chosen)]
    for path in result.study.space:
        lines.append(f"| `{path}` | {_shown(untuned.get(path))} | "
                     + " | ".join(_shown(c.params.get(path)) for c in chosen) + " |")  # fmt: skip
    for i, name in enumerate(objective_names(result)):
        for runs in ("tuning", "validation"):
            values = [getattr(c, f"{runs}_values")[i] for c in (result.untuned, *chosen)]
            lines.append(f"| **{name}**, {runs} runs | " + " | ".join(fmt_num(v) for v in values) + " |")
    return lines


def _bound_table(result: TuneResult) -> list[str]:
    columns = [(p, q) for p in PHASE_NAMES for q in QUANTITIES]
    units = {"position": " m", "velocity": " m/s"}
    lines = [
        "RMSE over the `truth` bound, pooled over the runs and the steps of each phase (compare.csv's "
        "`*_rmse_over_bound`); the bound's own values first (validation runs).",
        "",
        "| | " + " | ".join(f"{q} {p}" for p, q in columns) + " |",
        "|---|" + "---|" * len(columns),
        "| the bound (validation runs) | "
        + " | ".join(fmt_num(result.best.bound[c]) + units[c[1]] for c in columns)
        + " |",
    ]
    for candidate in (result.untuned, *result.chosen):
        for runs, table in (("tuning", candidate.tuning), ("validation", candidate.validation)):
            lines.append(f"| {candidate.label}, {runs} runs | " + " | ".join(_cell(table[c]) for c in columns) + " |")
    worst = max((v for v in result.best.validation.values() if math.isfinite(v)), default=math.nan)
    lines += ["", f"The winner's worst ratio on the validation runs: {fmt_num(worst)} "
              f"({'within' if worst <= 2.0 else 'not within'} 2 times the bound in every phase)."]  # fmt: skip
    return lines


def _convergence_table(result: TuneResult) -> list[str]:
    reference = result.scenario.reference
    if reference is None:
        return []
    candidates: list[Candidate] = [result.untuned, *result.chosen]
    lines = [
        "", "## Convergence beside the reference", "",
        f"Median convergence time over the validation runs, seconds from the start of the run, beside "
        f"{reference.source} (`n.c.`: not converged in half the runs).", "",
        "| phase | parameter | paper | " + " | ".join(c.label for c in candidates) + " |",
        "|---|---|---:|" + "---:|" * len(candidates),
    ]  # fmt: skip
    for phase, label in REFERENCE_LABELS.items():
        for parameter in (*PARAMETERS, "solution"):
            if (phase, parameter) not in result.untuned.convergence:
                continue
            paper = getattr(getattr(reference, phase), f"{parameter}_s")
            cells = []
            for c in candidates:
                median = c.convergence.get((phase, parameter))
                cells.append("n.c." if median is None else f"{median:g}")
            given = "–" if paper is None else f"{paper:g}"
            lines.append(f"| {label} | {parameter} | {given} | " + " | ".join(cells) + " |")
    return lines


def tune_markdown(result: TuneResult) -> str:
    pareto = len(result.study.objectives) > 1
    title = (f"## The Pareto front ({result.front_size} trials; {len(result.chosen)} validated, spread along "
             f"`{objective_names(result)[0]}`)" if pareto else "## The winner")  # fmt: skip
    lines = [*_header(result), title, "", *_settings_table(result), "",
             "`best.yaml` holds the tuned entry (and any scenario section the study set), ready to paste into "
             "a scenario.", "", "## Against the bound", "", *_bound_table(result),
             *_convergence_table(result)]  # fmt: skip
    if result.importances:
        lines += ["", "## Importances", "",
                  "Each parameter's importance over the finished trials (Optuna's PED-ANOVA: how differently "
                  "it is distributed in the best trials than in all; normalised to sum to 1): which settings "
                  "matter here (`importances.png`; `parameters.png` shows the objective over the two most "
                  "important).", "", "| parameter | importance |", "|---|---|"]  # fmt: skip
        lines += [f"| `{name}` | {value:.2f} |" for name, value in result.importances.items()]
    figures = ("`pareto.png`: the trials and the front over the first two objectives" if pareto else
               "`importances.png`, `parameters.png`: the objective over the two most important parameters")  # fmt: skip
    lines += ["", "## Files", "",
              "- `trials.csv`: every trial: its number, state, objective value(s), parameters and seconds",
              "- `validation.csv`: the untuned entry and the winner(s) on the tuning and the validation runs: "
              "the objectives, RMSE over the bound, the bound, median convergence times",
              "- `best.yaml`: the tuned entry", "- `study.db`: the study (Optuna's SQLite storage; `--resume` goes on)",
              f"- `history.png`: the objective trial by trial, with the best so far; {figures}", ""]  # fmt: skip
    return "\n".join(lines)


def write_tune_results(result: TuneResult, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    frame = trials_frame(result)
    write_text_atomic(out / "trials.csv", frame.to_csv(index=False))
    write_text_atomic(out / "validation.csv", validation_frame(result).to_csv(index=False))
    write_text_atomic(out / "best.yaml", best_yaml(result))
    write_text_atomic(out / "tune.md", tune_markdown(result))
    from radar_ekf.reports.plots import tune as figures

    name, names = result.study.name, objective_names(result)
    column = "value" if len(names) == 1 else "value_0"
    figures.history_figure(out / "history.png", f"{name}: {len(result.trials)} trials", frame, column, names[0])
    if len(names) > 1:
        chosen = [c.number for c in result.chosen if c.number is not None]
        figures.pareto_figure(out / "pareto.png", f"{name}: the Pareto front", frame, names, chosen)
    if result.importances:
        figures.importance_figure(out / "importances.png", f"{name}: importances", result.importances)
        top = list(result.importances)[:2]
        if len(top) == 2:
            logs = [result.study.space[p].log_uniform is not None for p in top]
            figures.parameters_figure(out / "parameters.png", f"{name}: the objective over its two most important "
                                      "parameters", frame, top, logs, names[0], result.best.number)  # fmt: skip
