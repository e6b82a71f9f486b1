"""Running a sweep: each cell a Monte Carlo batch, on this process, a process pool or Dask.

Cell ``c``'s run ``i`` draws from ``SeedSequence(seed, spawn_key=(c, i))``: numbers depend on
the root seed and the cell's index only, never on how many processes run the cells or in
which order they finish.

Durability: each finished cell is written atomically to ``DIR/cells/`` under the hash of its
resolved configuration; ``--resume`` keeps the cells whose hash matches and computes the
rest, so a sweep killed at any moment and resumed ends with the same outputs.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from pathlib import Path
from typing import Any

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.evaluation.metrics import time_quantiles
from radar_ekf.experiments.executors import executor_for, result_of
from radar_ekf.experiments.filter_choice import resolved_filters
from radar_ekf.experiments.monte_carlo import FilterSummary, MonteCarloResult, run_monte_carlo
from radar_ekf.experiments.sweep_plan import LEGACY_FILTERS, Cell, Sweep
from radar_ekf.files.atomic import remove_stale_temporaries, write_text_atomic
from radar_ekf.files.inputs import read_json_object
from radar_ekf.stats import finite_mean

SETTLE_STEPS = 20  # time averages and consistency shares start after the first 20 estimates

# What a sweep writes in place: its outputs in DIR, its cells and marker in DIR/cells.
SWEEP_FILES = re.compile(r"sweep\.(csv|md)|run\.json|sweep_\w+\.png")
CELL_FILES = re.compile(r"cell-\d+-\w+\.json|sweep\.json")


def summarise_cell(mc: MonteCarloResult) -> list[dict[str, Any]]:
    """The cell's rows: one per filter x phase x parameter (Table 2 quantities over runs),
    with the filter's time-averaged RMSE, consistency and detector figures repeated."""
    t = mc.t
    rows = []
    start = mc.maneuvers[0][0] if mc.maneuvers else np.inf
    for fb in mc.filters.values():
        started = t > fb.t0
        settled = started & (np.cumsum(started) > SETTLE_STEPS)
        steps = fb.steps
        anees, low, high = steps["anees"][settled], steps["anees_low"][settled], steps["anees_high"][settled]
        ok = np.isfinite(anees)
        false_alarms = fb.detector.pooled_false_alarm_rate()
        common = {
            "position_rmse_m": finite_mean(steps["position_rmse_m"][settled]),
            "velocity_rmse_mps": finite_mean(steps["velocity_rmse_mps"][settled]),
            "anees_inside_fraction": float(np.mean((anees[ok] >= low[ok]) & (anees[ok] <= high[ok])))
            if ok.any()
            else None,
            "false_alarm_rate": None if np.isnan(false_alarms) else false_alarms,
            "detection_rate": _none_if_nan(float(np.mean(fb.detector.detection_rate))) if np.isfinite(start) else None,
            "diverged_runs": int(fb.diverged.sum()),
        }
        if mc.scenario.radar.clutter is not None:  # in clutter: the share lost, and the RMSE of the runs held
            common |= clutter_figures(fb)
        for (phase, parameter), values in fb.convergence.items():
            rows.append({"filter": fb.name, "phase": phase, "parameter": parameter, **time_quantiles(values), **common})
    return rows


def _none_if_nan(value: float) -> float | None:
    """JSON has no NaN: a figure with nothing to measure (every run lost before the turn, say) is None."""
    return None if math.isnan(value) else value


def clutter_figures(fb: FilterSummary) -> dict[str, float | None]:
    """The share of runs whose track is lost (track_loss.py) and the position and velocity RMSE
    pooled over the phases (compare.csv's) of the runs never lost (None: every run lost)."""
    held = fb.run_phases[fb.lost_at < 0]
    steps = float(held[:, :, 2].sum())
    return {
        "track_lost_fraction": float(np.mean(fb.lost_at >= 0)),
        "track_lost_regained_fraction": float(np.mean(fb.regained)),
        "held_position_rmse_m": math.sqrt(held[:, :, 0].sum() / steps) if steps else None,
        "held_velocity_rmse_mps": math.sqrt(held[:, :, 1].sum() / steps) if steps else None,
    }


def compute_cell(cell: Cell, runs: int, engine: str, filters: list[str]) -> dict[str, Any]:
    """Run one cell (in this process or a worker) and return its JSON-ready record.

    ``adaptive_q``/``fixed_q`` are the scenario's own detector with and without adaptation;
    other names are entries of the cell scenario's ``filters:`` (radar-ekf compare's), run on
    the same runs, on the sweep's engine."""
    entries = {r.name: r for r in resolved_filters(cell.scenario)} if set(filters) - set(LEGACY_FILTERS) else {}
    wanted = [name if name in LEGACY_FILTERS else entries[name] for name in filters]
    mc = run_monte_carlo(cell.scenario, runs, engine, prefix=(cell.index,), filters_wanted=wanted)
    return {
        "index": cell.index,
        "digest": cell.digest,
        "overrides": cell.overrides,
        "runs": runs,
        "rows": summarise_cell(mc),
    }


def _marker(sweep: Sweep) -> dict[str, Any]:
    return {"sweep": sweep.name, "digest": sweep.digest, "cells": len(sweep.cells), "runs": sweep.runs}


def prepare_folder(sweep: Sweep, out: Path, resume: bool) -> dict[int, dict[str, Any]]:
    """Create ``out/cells`` and return the finished cells to keep (``--resume`` only).

    Resuming into a folder another sweep made is refused; without ``--resume`` earlier cells
    are discarded and every cell is computed again. Either way, once the folder is known to be
    this sweep's, the temporary files of a sweep SIGKILLed while writing are removed: a resumed
    folder holds what a clean one does.
    """
    cells_dir = out / "cells"
    marker_path = cells_dir / "sweep.json"
    done: dict[int, dict[str, Any]] = {}
    if resume and marker_path.exists():
        try:
            marker = read_json_object(marker_path)
        except InputError as exc:
            raise InputError(
                str(marker_path), "", f"unreadable sweep marker ({exc.message}); remove the folder or use another --out"
            ) from None
        if marker.get("digest") != sweep.digest:
            raise InputError(
                str(out),
                "",
                f"holds cells of a different sweep ({marker.get('sweep')!r}, "
                f"{marker.get('cells')} cells, {marker.get('runs')} runs); use another --out",
            )
        wanted = {c.file_name: c for c in sweep.cells}
        for file in cells_dir.glob("cell-*.json"):
            cell = wanted.get(file.name)
            if cell is None:
                continue
            try:
                record = read_json_object(file)
            except InputError:
                continue  # cannot happen with atomic writes; recompute rather than trust it
            if record.get("digest") == cell.digest:
                done[cell.index] = record
    elif not resume and cells_dir.exists():
        for file in cells_dir.glob("cell-*.json"):
            file.unlink()
    # Only now, with the folder known to be this sweep's (a refused --resume writes nothing).
    remove_stale_temporaries(out, SWEEP_FILES)
    remove_stale_temporaries(cells_dir, CELL_FILES)
    cells_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(marker_path, json.dumps(_marker(sweep), indent=2) + "\n")
    return done


def run_sweep(
    sweep: Sweep,
    out: Path,
    jobs: int = 1,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
    cluster: str | None = None,
) -> tuple[list[dict[str, Any]], int]:
    """Compute every cell not already finished, here, on ``jobs`` worker processes or on the
    Dask cluster ``cluster`` (executors.py); return all cell records in index order and how many
    were reused. Each finished cell is written to ``out/cells`` here, as it completes, whichever
    executor computed it."""
    # The executor first: a scheduler that cannot be reached fails before anything is written.
    parallel = cluster is not None or jobs > 1
    with executor_for(jobs if parallel else 1, cluster) as executor:
        done = prepare_folder(sweep, out, resume)
        reused = len(done)
        todo = [c for c in sweep.cells if c.index not in done]
        _compute_cells(sweep, out, todo, done, executor, progress, cluster)
    return [done[c.index] for c in sweep.cells], reused


def _compute_cells(
    sweep: Sweep,
    out: Path,
    todo: list[Cell],
    done: dict[int, dict[str, Any]],
    executor: Executor | None,
    progress: Callable[[int, int], None] | None,
    cluster: str | None,
) -> None:
    """Compute ``todo`` here (``executor`` None) or on the executor, writing each finished cell
    to ``out/cells`` here as it completes."""
    filters = [str(name) for name in sweep.spec.filters]

    def finish(record: dict[str, Any]) -> None:
        cell = sweep.cells[record["index"]]
        write_text_atomic(out / "cells" / cell.file_name, json.dumps(record, indent=1, allow_nan=False) + "\n")
        done[cell.index] = record
        if progress is not None:
            progress(len(done), len(sweep.cells))

    if progress is not None:
        progress(len(done), len(sweep.cells))
    if executor is None or (len(todo) <= 1 and cluster is None):
        for cell in todo:
            finish(compute_cell(cell, sweep.runs, sweep.spec.engine, filters))
        return
    pending: set[Future[dict[str, Any]]] = {
        executor.submit(compute_cell, cell, sweep.runs, sweep.spec.engine, filters) for cell in todo
    }
    while pending:
        finished, pending = wait(pending, return_when=FIRST_COMPLETED)
        for future in finished:
            finish(result_of(future, cluster))


def sweep_rows(sweep: Sweep, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Flat rows for sweep.csv: the cell's overrides as columns, then its statistics."""
    axis_name, axis_values = sweep.axis_values()
    rows = []
    for record in records:
        base: dict[str, Any] = {"cell": record["index"]}
        if sweep.spec.axis is not None:
            base[axis_name] = axis_values[record["index"]]
        base.update(record["overrides"])
        for row in record["rows"]:
            rows.append(base | row)
    return rows
