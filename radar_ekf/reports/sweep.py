"""Outputs of ``radar-ekf sweep``: sweep.csv, sweep.md, run.json and the plots against the
swept parameter. Everything but run.json (which records times and the command) depends on
the cells' numbers only, so an interrupted-and-resumed sweep writes the same bytes."""

from __future__ import annotations

import json
import math
import platform
from pathlib import Path
from typing import Any

import pandas as pd

from radar_ekf.experiments.sweep import sweep_rows
from radar_ekf.experiments.sweep_plan import Sweep
from radar_ekf.files.atomic import write_text_atomic
from radar_ekf.reports.common import FILTER_LABELS, PHASE_LABELS, library_versions
from radar_ekf.version import __version__


def sweep_frame(sweep: Sweep, records: list[dict[str, Any]]) -> pd.DataFrame:
    return pd.DataFrame(sweep_rows(sweep, records))


def _time(value: Any) -> str:
    return "n.c." if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:g}"


def _cell(row: pd.Series) -> str:
    share = 100 * row["converged_fraction"]
    return f"{_time(row['median_s'])} [{_time(row['p10_s'])}, {_time(row['p90_s'])}] {share:.0f} %"


def _pick(part: pd.DataFrame, phase: str, parameter: str) -> str:
    hit = part[(part["phase"] == phase) & (part["parameter"] == parameter)]
    return "-" if hit.empty else _cell(hit.iloc[0])


def _pct(value: Any) -> str:
    return "-" if value is None or pd.isna(value) else f"{100 * value:.1f} %"


def sweep_markdown(sweep: Sweep, frame: pd.DataFrame) -> str:
    spec = sweep.spec
    keys = sweep.keys
    axis_name, _ = sweep.axis_values()
    lines = [
        f"# Sweep {sweep.name}" + (f": {spec.description}" if spec.description else ""),
        "",
        f"Base scenario `{spec.base}`, {len(sweep.cells)} cells ({spec.mode} of {', '.join(f'`{k}`' for k in keys)}), "
        f"{sweep.runs} runs per cell, root seed {spec.seed} (cell c, run i: `SeedSequence({spec.seed}, "
        f"spawn_key=(c, i))`), engine `{spec.engine}`.",
        "",
        "Convergence cells: median [10th, 90th percentile] over the runs and the share converged "
        "(n.c. = not converged; non-converged runs rank above every time). RMSEs are averaged over the "
        'steps after the first 20 estimates; "ANEES inside" is the share of those steps whose ANEES lies '
        "in its 95 % chi-square band.",
        "",
    ]
    show = [axis_name] if spec.axis is not None else []
    show += keys
    header = (
        "| " + " | ".join(show) + " | Filter | Solution before (s) | Course after (s) | Speed after (s) | "
        "Solution after (s) | Position RMSE (m) | Velocity RMSE (m/s) | ANEES inside | False alarms | Detection |"
    )
    lines += [header, "|" + "---:|" * len(show) + "---|" + "---:|" * 9]
    for (_, filter_name), part in frame.groupby(["cell", "filter"], sort=True):
        first = part.iloc[0]
        values = " | ".join(f"{first[k]:g}" if isinstance(first[k], float) else str(first[k]) for k in show)
        lines.append(
            f"| {values} | {FILTER_LABELS.get(str(filter_name), str(filter_name))} | "
            f"{_pick(part, 'before_maneuver', 'solution')} | {_pick(part, 'after_maneuver', 'course')} | "
            f"{_pick(part, 'after_maneuver', 'speed')} | {_pick(part, 'after_maneuver', 'solution')} | "
            f"{first['position_rmse_m']:.1f} | {first['velocity_rmse_mps']:.2f} | "
            f"{_pct(first['anees_inside_fraction'])} | "
            f"{_pct(first['false_alarm_rate'])} | {_pct(first['detection_rate'])} |"
        )
    if "track_lost_fraction" in frame:
        lines += clutter_table(frame, show)
    lines += [
        "",
        f"Phases: {', '.join(PHASE_LABELS.values())}. Files: `sweep.csv` (every cell, filter, phase and "
        "parameter), `cells/` (one file per finished cell, for `--resume`), `sweep_convergence.png`, "
        "`sweep_rmse.png`, `sweep_consistency.png`, `run.json`.",
        "",
    ]
    return "\n".join(lines)


def clutter_table(frame: pd.DataFrame, show: list[str]) -> list[str]:
    """A sweep in clutter: per cell and filter, the share of runs lost and the RMSE of the held ones."""
    lines = [
        "",
        "## Track loss",
        "",
        'The share of runs whose track is lost (docs/clutter.md, "Track loss") and the position and velocity '
        "RMSE of the runs held, pooled over the phases (`sweep_track_loss.png`).",
        "",
        "| " + " | ".join(show) + " | Filter | Runs lost | of which regained | Position RMSE held (m) | "
        "Velocity RMSE held (m/s) |",
        "|" + "---:|" * len(show) + "---|" + "---:|" * 4,
    ]
    for (_, filter_name), part in frame.groupby(["cell", "filter"], sort=True):
        first = part.iloc[0]
        values = " | ".join(f"{first[k]:g}" if isinstance(first[k], float) else str(first[k]) for k in show)
        position, velocity = (first[c] for c in ("held_position_rmse_m", "held_velocity_rmse_mps"))
        held = f"{'-' if pd.isna(position) else f'{position:.1f}'} | {'-' if pd.isna(velocity) else f'{velocity:.2f}'}"
        lost = f"{_pct(first['track_lost_fraction'])} | {_pct(first['track_lost_regained_fraction'])}"
        lines.append(f"| {values} | {FILTER_LABELS.get(str(filter_name), str(filter_name))} | {lost} | {held} |")
    return lines


def write_sweep_outputs(
    sweep: Sweep,
    records: list[dict[str, Any]],
    out: Path,
    command: list[str],
    elapsed_s: float,
    reused: int,
    jobs: int,
    cluster: str | None = None,
) -> pd.DataFrame:
    """Write the sweep's tables, plots and run.json (each file atomically)."""
    from radar_ekf.reports.plots import sweep as figures

    frame = sweep_frame(sweep, records)
    write_text_atomic(out / "sweep.csv", frame.to_csv(index=False))
    write_text_atomic(out / "sweep.md", sweep_markdown(sweep, frame))
    axis_name, axis_values = sweep.axis_values()
    # Zip: every key moves with the x axis. Product: one line per value of the other keys.
    others = [] if sweep.spec.mode == "zip" else sweep.keys[1:]
    figures.draw_sweep_figures(
        out,
        sweep.name,
        frame,
        axis_name,
        axis_values,
        others,
        {n: FILTER_LABELS.get(n, n) for n in sweep.spec.filters},
        alpha=float(sweep.cells[0].scenario.detector.alpha),
    )
    payload = {
        "radar_ekf_version": __version__,
        "command": command,
        "sweep_file": str(sweep.source),
        "sweep": sweep.spec.model_dump(mode="json") | {"name": sweep.name, "runs": sweep.runs},
        "sweep_digest": sweep.digest,
        "cells": [{"index": c.index, "overrides": c.overrides, "digest": c.digest} for c in sweep.cells],
        "cells_reused": reused,
        "jobs": jobs,
        "cluster": cluster,
        "library_versions": library_versions(),
        "platform": platform.platform(),
        "elapsed_s": round(elapsed_s, 3),
    }
    write_text_atomic(out / "run.json", json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return frame
