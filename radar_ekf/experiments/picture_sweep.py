"""``radar-ekf sweep`` of a picture of many targets: a sweep file (experiments/sweep_plan.py's
schema) whose ``base`` is a picture, each cell the picture with the grid's overrides (dotted
paths checked against the picture's schema) compared as ``radar-ekf compare`` compares it
(experiments/picture_compare.py), its trackers those the sweep's ``filters`` name (default:
every one of the picture's). Each cell's runs draw from the sweep's ``seed`` as the picture's
own seed, so one cell is the picture's ``compare`` with that seed, run for run.

What a cell keeps, per tracker: the mean GOSPA and its three parts, the mean over targets of the
completeness, the least share of runs holding a target within 5 scans, the breaks and identity
swaps a run (summed over the targets), and the false confirmed tracks an hour. The cells run one
after the other in this process: ``--jobs``, ``--cluster`` and ``--resume`` are a single target's
sweep's only, and refused for a picture in one line."""

from __future__ import annotations

import copy
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.experiments.picture_compare import PictureComparison, run_picture_compare
from radar_ekf.experiments.picture_simulation import checked_truth, with_aircraft
from radar_ekf.experiments.sweep_plan import LEGACY_FILTERS, MAX_CELLS, SweepFile, grid_rows
from radar_ekf.scenario.overrides import parse_dotted_path, set_checked
from radar_ekf.scenario.picture import PictureScenario, picture_from_data, with_targets_beside
from radar_ekf.scenario.problems import validated_mapping
from radar_ekf.scenario.yaml_safe import read_yaml

QUANTITIES = ("gospa", "gospa_localisation", "gospa_missed", "gospa_false", "completeness", "held_within_5_scans",
              "breaks", "swaps", "false_tracks_per_hour")  # fmt: skip


@dataclass(frozen=True)
class PictureCell:
    index: int
    overrides: dict[str, Any]
    picture: PictureScenario


@dataclass(frozen=True)
class PictureSweep:
    source: Path
    spec: SweepFile
    name: str
    cells: list[PictureCell]
    runs: int
    trackers: list[str]

    @property
    def keys(self) -> list[str]:
        return list(self.spec.grid)


def load_picture_sweep(path: Path, spec: SweepFile, base_data: dict[str, Any], base_path: Path,
                       runs: int | None) -> PictureSweep:  # fmt: skip
    """Every cell's picture, validated as a picture file is (its first problem one line naming
    the cell and its overrides)."""
    source = str(path)
    base = picture_from_data(copy.deepcopy(base_data), str(base_path), base_path.stem)
    known = [e.name for e in base.trackers]
    trackers = known if list(spec.filters) == list(LEGACY_FILTERS) else list(spec.filters)
    for i, name in enumerate(trackers):
        if name not in known:
            raise InputError(source, f"filters[{i}]", f"unknown tracker {name!r}; the picture has {', '.join(known)}")
    rows = grid_rows(spec, source)
    if len(rows) > MAX_CELLS:
        raise InputError(source, "grid", f"expected at most {MAX_CELLS:,} cells, got {len(rows):,}")
    cells = []
    for index, overrides in enumerate(rows):
        data = copy.deepcopy(base_data)
        for key, value in overrides.items():
            try:
                set_checked(data, parse_dotted_path(key), value, source, key, PictureScenario)
            except (InputError, ValueError) as exc:
                message = exc.message if isinstance(exc, InputError) else "expected a dotted path like radar.dt_s"
                raise InputError(source, f"grid.{key}", message) from None
        data["seed"] = spec.seed
        if isinstance(data.get("trackers"), list):  # the sweep's trackers only: the others' needs unchecked
            data["trackers"] = [e for e in data["trackers"] if isinstance(e, dict) and e.get("name") in trackers]
        described = ", ".join(f"{k}={v}" for k, v in overrides.items())
        try:
            picture = picture_from_data(data, f"{source} (cell {index})", base.name)
            picture = with_aircraft(with_targets_beside(picture, base_path), str(base_path))
        except InputError as exc:
            raise InputError(source, f"grid (cell {index}: {described}) {exc.path}", exc.message) from None
        cells.append(PictureCell(index, overrides, picture))
    total = runs if runs is not None else spec.runs
    return PictureSweep(path, spec, spec.name or path.stem, cells, total, trackers)


def is_picture_base(path: Path) -> tuple[bool, dict[str, Any], Path, SweepFile]:
    """Whether a sweep file's base is a picture, with the parsed base and the sweep's schema."""
    from radar_ekf.scenario.picture import is_picture

    spec = validated_mapping(read_yaml(path), str(path), SweepFile, "sweep")
    base_path = (path.parent / spec.base).resolve()
    base_data = read_yaml(base_path)
    return is_picture(base_data), base_data if isinstance(base_data, dict) else {}, base_path, spec


def cell_figures(result: PictureComparison) -> dict[str, dict[str, float]]:
    """Each tracker's figures of one cell (module docstring)."""
    out = {}
    hours = result.runs * result.picture.duration_s / 3600.0
    soon = 5 * result.picture.radar.dt_s
    for name, summary in result.trackers.items():
        mean = summary.gospa_sum.sum(axis=0) / (summary.runs * summary.steps)
        first = np.vstack(summary.time_to_first)
        out[name] = {
            "gospa": float(mean[0]), "gospa_localisation": float(mean[1]), "gospa_missed": float(mean[2]),
            "gospa_false": float(mean[3]),
            "completeness": float(np.mean(np.vstack(summary.completeness))),
            "held_within_5_scans": float(np.min(np.mean(first <= soon, axis=0))),
            "breaks": float(np.sum(np.mean(np.vstack(summary.breaks), axis=0))),
            "swaps": float(np.sum(np.mean(np.vstack(summary.swaps), axis=0))),
            "false_tracks_per_hour": summary.false_tracks / hours,
        }  # fmt: skip
    return out


def run_picture_sweep(sweep: PictureSweep, progress: typing.Callable[[int, int], None] | None = None,
                      engine: str = "fast") -> list[dict[str, Any]]:  # fmt: skip
    """Every cell compared, in order: one row per cell, tracker and quantity."""
    rows = []
    for cell in sweep.cells:
        truth = checked_truth(cell.picture, str(sweep.source))
        figures = cell_figures(run_picture_compare(cell.picture, truth, sweep.runs, engine))
        for tracker, values in figures.items():
            for quantity in QUANTITIES:
                rows.append({"cell": cell.index, **cell.overrides, "tracker": tracker, "quantity": quantity,
                             "value": values[quantity]})  # fmt: skip
        if progress is not None:
            progress(cell.index + 1, len(sweep.cells))
    return rows
