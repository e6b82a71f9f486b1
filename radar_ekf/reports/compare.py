"""Outputs of ``radar-ekf compare``: compare.csv (every figure, tidy), the per-step and per-run
tables the figures are drawn from, tradeoff.csv, compare.json, compare.md and the figures,
staged and renamed into place."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from radar_ekf.evaluation.track_loss import lost_share_by_step
from radar_ekf.experiments.compare import CompareResult
from radar_ekf.experiments.filter_choice import engine_for
from radar_ekf.experiments.scoring import compare_table
from radar_ekf.files.atomic import staged_directory, write_text_atomic
from radar_ekf.reports.bounds import bound_columns, bounds_table
from radar_ekf.reports.by_draw import by_draw_table, write_run_errors
from radar_ekf.reports.common import compare_head, draws_frame, library_versions, recordings_json
from radar_ekf.reports.compare_summary import compare_markdown


def steps_table(result: CompareResult) -> pd.DataFrame:
    """Per filter and step: RMSEs, ANEES with its 95 % band, flag share, and the PCRLBs of
    position and velocity, the same for every filter (compare_steps.csv)."""
    frames = []
    bounds = bound_columns(result.bounds, result.t)
    for name, fb in result.filters.items():
        s = fb.steps
        loss = {"lost_share": lost_share_by_step(fb.lost_at, result.t.size)}  # track_loss.py, every scenario
        frames.append(
            pd.DataFrame(
                {
                    "filter": name,
                    "t": result.t,
                    "runs": s["runs"].astype(int),
                    "position_rmse_m": s["position_rmse_m"],
                    "velocity_rmse_mps": s["velocity_rmse_mps"],
                    "anees": s["anees"],
                    "anees_low": s["anees_low"],
                    "anees_high": s["anees_high"],
                    "flag_rate": s["flag_rate"],
                }
                | loss
                | bounds
            )
        )
    return pd.concat(frames, ignore_index=True)


def modes_table(result: CompareResult) -> pd.DataFrame:
    """Per IMM filter, model and step: mean, 10th and 90th percentile over runs of the mode
    probability (imm_modes.csv; the percentiles are read from a 1000-bin histogram per step,
    within 0.0005 of the exact ones: reduction.ProbabilityHistograms); empty without an IMM."""
    frames = []
    for name, fb in result.filters.items():
        resolved = result.resolved[name]
        if fb.modes is None:
            continue
        mean, p10, p90 = fb.modes.mean(), fb.modes.quantile(0.1), fb.modes.quantile(0.9)
        for j, model in enumerate(resolved.model_names):
            frames.append(
                pd.DataFrame({"filter": name, "model": model, "t": result.t, "mean": mean[:, j], "p10": p10[:, j],
                              "p90": p90[:, j]})
            )  # fmt: skip
    return (
        pd.concat(frames, ignore_index=True)
        if frames
        else pd.DataFrame(columns=["filter", "model", "t", "mean", "p10", "p90"])
    )


def delays_table(result: CompareResult) -> pd.DataFrame:
    """Per deciding filter and run: delay from the first turn's start to the first flag at or
    after it (empty = never flagged) and whether a flag was already up at the start
    (detection_delays.csv; such runs are left out of the delay statistics)."""
    frames = []
    for name, fb in result.filters.items():
        if not result.resolved[name].decides or not result.maneuvering:
            continue
        frames.append(
            pd.DataFrame({"filter": name, "run": np.arange(fb.runs), "detection_delay_s": fb.detector.detection_delay_s,
                          "flagged_at_start": fb.detector.flagged_at_start})
        )  # fmt: skip
    columns = ["filter", "run", "detection_delay_s", "flagged_at_start"]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)


def compare_json(result: CompareResult, scenario_file: str, command: list[str], elapsed_s: float) -> dict[str, Any]:
    return {
        **compare_head(result.scenario.name, scenario_file, command, result.runs, result.scenario.seed, result.engine),
        "filters": {
            n: {
                "kind": r.kind,
                "q_policy": r.q_policy,
                "description": r.describe(),
                "engine": engine_for(r, result.engine),
            }
            for n, r in result.resolved.items()
        },
        "reference_engine_executor": result.executor,
        "cpu_seconds": {n: round(s, 4) for n, s in result.cpu_seconds.items()},
        "compute_seconds": round(result.wall_seconds, 3),
        "elapsed_seconds": round(elapsed_s, 3),
        "versions": library_versions(),
        **recordings_json(result.scenario),
    }


def write_compare_results(
    result: CompareResult, out_dir: Path, scenario_file: str, command: list[str], started: float
) -> Path:
    """Write the whole compare folder atomically (staged, then renamed into place)."""
    from radar_ekf.reports.plots import compare as figures
    from radar_ekf.reports.plots.style import turn_text

    table = compare_table(result)
    steps = steps_table(result)
    modes = modes_table(result)
    delays = delays_table(result)
    names = list(result.filters)
    name = result.scenario.name
    with staged_directory(out_dir) as stage:
        table.to_csv(stage / "compare.csv", index=False)
        steps.to_csv(stage / "compare_steps.csv", index=False, float_format="%.7g")
        bounds_table(result.bounds).to_csv(stage / "bounds.csv", index=False, float_format="%.7g")
        delays.to_csv(stage / "detection_delays.csv", index=False)
        write_run_errors(result, stage / "run_errors.csv")
        by_draw = pd.DataFrame()
        if result.scenario.is_random:
            draws = draws_frame(result.scenario, result.runs)
            draws.to_csv(stage / "draws.csv", index=False)
            by_draw = by_draw_table(result, draws)
            by_draw.to_csv(stage / "by_draw.csv", index=False, float_format="%.7g")
        if not modes.empty:
            modes.to_csv(stage / "imm_modes.csv", index=False, float_format="%.7g")
        if result.tradeoff is not None:
            result.tradeoff.to_csv(stage / "tradeoff.csv", index=False)
        write_text_atomic(stage / "compare.md", compare_markdown(result, table, scenario_file, by_draw))
        maneuvers = result.maneuvers
        label = turn_text(result.scenario)
        figures.compare_rmse_figure(
            stage / "compare_rmse.png", f"{name}: RMSE over {result.runs} runs", steps, names, maneuvers, label
        )
        figures.compare_anees_figure(
            stage / "compare_anees.png", f"{name}: ANEES over {result.runs} runs", steps, names, maneuvers, label
        )
        if "lost_share" in steps:
            figures.track_loss_figure(
                stage / "track_loss.png", f"{name}: runs whose track is lost, over {result.runs} runs", steps, names,
                maneuvers, label,
            )  # fmt: skip
        if not by_draw.empty:
            figures.by_draw_figure(
                stage / "by_draw.png", f"{name}: position RMSE by what the runs drew ({result.runs} runs)", by_draw,
                names, result.scenario.is_recorded,
            )  # fmt: skip
        if not modes.empty:
            title = f"{name}: IMM mode probabilities over {result.runs} runs"
            figures.imm_modes_figure(stage / "imm_modes.png", title, modes, maneuvers, label)
        if not delays.empty and delays["detection_delay_s"].notna().any():
            figures.detection_delay_figure(
                stage / "detection_delay.png", f"{name}: detection delay over {result.runs} runs", delays, names
            )
        if result.tradeoff is not None and not result.tradeoff.empty:
            figures.tradeoff_figure(
                stage / "tradeoff.png",
                f"{name}: detector trade-off over {result.runs} runs (Q unchanged; alpha "
                f"{result.tradeoff['alpha'].min():g} to {result.tradeoff['alpha'].max():g} along each line)",
                result.tradeoff,
            )
        payload = compare_json(result, scenario_file, command, time.perf_counter() - started)
        write_text_atomic(stage / "compare.json", json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return out_dir
