"""The folder a picture's sweep writes (experiments/picture_sweep.py): ``sweep.csv`` (one row per
cell, tracker and quantity), ``sweep.md`` (a table per quantity: cells down, trackers across),
``sweep.png`` and ``run.json``, staged and renamed into place."""

from __future__ import annotations

import json
import platform
from pathlib import Path
from typing import Any

import pandas as pd

from radar_ekf.experiments.picture_sweep import QUANTITIES, PictureSweep
from radar_ekf.files.atomic import staged_directory, write_text_atomic
from radar_ekf.reports.common import library_versions
from radar_ekf.version import __version__

LABELS = {"gospa": "mean GOSPA (m)", "gospa_localisation": "GOSPA's localisation (m^2)",
          "gospa_missed": "GOSPA's missed targets (m^2)", "gospa_false": "GOSPA's false tracks (m^2)",
          "completeness": "completeness (mean over targets)",
          "held_within_5_scans": "held within 5 scans (the least target's share of runs)",
          "breaks": "breaks a run (all targets)", "swaps": "identity swaps a run (all targets)",
          "false_tracks_per_hour": "false confirmed tracks an hour"}  # fmt: skip


def shown_value(value: Any) -> str:
    """A grid value in a table: a number as ``:g``, text (a tracker's ``logic``, say) as it is."""
    return f"{value:g}" if isinstance(value, int | float) and not isinstance(value, bool) else str(value)


def sweep_markdown(sweep: PictureSweep, frame: pd.DataFrame) -> str:
    lines = [f"# Sweep: {sweep.name}", "", f"{len(sweep.cells)} cells of `{sweep.spec.base}` (a picture), "
             f"{sweep.runs} runs each from root seed {sweep.spec.seed}, the trackers "
             f"{', '.join(f'`{t}`' for t in sweep.trackers)}; every cell's runs the same seeds.", ""]  # fmt: skip
    for quantity in QUANTITIES:
        part = frame[frame["quantity"] == quantity]
        table = part.pivot_table(index=sweep.keys, columns="tracker", values="value", sort=False)[sweep.trackers]
        lines += [f"## {LABELS[quantity]}", "", "| " + " | ".join(sweep.keys + sweep.trackers) + " |",
                  "|" + "---|" * (len(sweep.keys) + len(sweep.trackers))]  # fmt: skip
        for key, row in table.iterrows():
            cells = key if isinstance(key, tuple) else (key,)
            lines.append("| " + " | ".join(shown_value(v) for v in cells) + " | " +
                         " | ".join(f"{v:.4g}" for v in row) + " |")  # fmt: skip
        lines.append("")
    return "\n".join(lines)


def write_picture_sweep(sweep: PictureSweep, rows: list[dict[str, Any]], out: Path, command: list[str],
                        elapsed_s: float) -> pd.DataFrame:  # fmt: skip
    from radar_ekf.reports.plots import picture as figures

    frame = pd.DataFrame(rows)
    with staged_directory(out) as stage:
        write_text_atomic(stage / "sweep.csv", frame.to_csv(index=False))
        write_text_atomic(stage / "sweep.md", sweep_markdown(sweep, frame))
        axis = sweep.keys[0]
        other = sweep.keys[1] if len(sweep.keys) > 1 and sweep.spec.mode == "product" else None
        figures.picture_sweep_figure(stage / "sweep.png", f"{sweep.name}: {sweep.runs} runs a cell", frame, axis,
                                     other)  # fmt: skip
        payload = {"radar_ekf_version": __version__, "command": command, "sweep_file": str(sweep.source),
                   "sweep": sweep.spec.model_dump(mode="json") | {"name": sweep.name, "runs": sweep.runs},
                   "cells": [{"index": c.index, "overrides": c.overrides} for c in sweep.cells],
                   "trackers": sweep.trackers, "library_versions": library_versions(),
                   "platform": platform.platform(), "elapsed_s": round(elapsed_s, 3)}  # fmt: skip
        write_text_atomic(stage / "run.json", json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return frame
