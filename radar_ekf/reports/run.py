"""The results folder of ``radar-ekf run``: CSV tables, run.json, summary.md and the plots.

Tables are built once from the run's arrays (no per-step pandas work in the filter loop)
and the plots are drawn from those same tables, so every picture has its numbers beside it.
The folder is staged and renamed into place (:mod:`radar_ekf.files.atomic`).
"""

from __future__ import annotations

import json
import math
import platform
import time
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from radar_ekf.evaluation.metrics import PARAMETERS, UNITS, parameter_sigmas
from radar_ekf.experiments.single import FilterRun, RunResult
from radar_ekf.files.atomic import staged_directory, write_text_atomic
from radar_ekf.filters.base import FilterTrack
from radar_ekf.filters.models import STATE_NAMES, process_noise
from radar_ekf.geometry import wrap_360
from radar_ekf.reports.bounds import bounds_table
from radar_ekf.reports.common import FILTER_LABELS, library_versions, recordings_json
from radar_ekf.reports.run_summary import summary_markdown
from radar_ekf.scenario.schema import Origin
from radar_ekf.sensor.detection_rows import geodetic_from_enu
from radar_ekf.version import __version__


def track_file_for(result: RunResult, filter_name: str) -> str:
    """``track.csv`` for the configured filter, ``track_<name>.csv`` for the comparison."""
    primary = next(iter(result.filters))
    return "track.csv" if filter_name == primary else f"track_{filter_name}.csv"


def _xyz(columns: dict[str, Any], prefix: str, values: np.ndarray, names: typing.Sequence[str] = "xyz") -> None:
    for i, axis in enumerate(names):
        columns[f"{prefix}{axis}"] = values[:, i]


def filter_columns(columns: dict[str, Any], track: FilterTrack) -> None:
    """The filter's own columns, shared by ``run`` and ``track``: q_scale, the posterior state
    and the 21 upper-triangle covariance entries, NIS, window sum, decision."""
    columns["q_scale"] = track.q_scale
    for i, name in enumerate(STATE_NAMES):
        columns[f"est_{name}"] = track.x[:, i]
    for i, a in enumerate(STATE_NAMES):
        for j in range(i, len(STATE_NAMES)):
            columns[f"cov_{a}_{STATE_NAMES[j]}"] = track.P[:, i, j]
    columns["nis"] = track.nis
    columns["nis_window"] = track.window_sum
    maneuver = pd.array(track.maneuver.astype(int), dtype="Int64")
    maneuver[~track.estimated] = pd.NA  # no decision before the filter starts
    columns["maneuver"] = maneuver


def measurement_columns(columns: dict[str, Any], z: np.ndarray) -> None:
    columns["z_range_m"] = z[:, 0]
    columns["z_bearing_deg"] = wrap_360(np.degrees(z[:, 1]))
    columns["z_elevation_deg"] = np.degrees(z[:, 2])


def sigma_and_geodetic_columns(
    columns: dict[str, Any], track: FilterTrack, observer: np.ndarray, origin: Origin | None
) -> None:
    """1-sigma of the parameters from P; with an origin, the observer's and the estimated
    target's latitude, longitude and height (WGS-84)."""
    sigmas = parameter_sigmas(track.x, track.P)
    for name in PARAMETERS:
        unit = "deg" if UNITS[name] == "deg" else "mps"
        columns[f"sigma_{name}_{unit}"] = sigmas[name]
    if origin is not None:
        _xyz(columns, "obs_", geodetic_from_enu(observer, origin), ("lat_deg", "lon_deg", "alt_m"))
        _xyz(columns, "est_", geodetic_from_enu(observer + track.x[:, 3:], origin), ("lat_deg", "lon_deg", "alt_m"))


def track_table(result: RunResult, run: FilterRun) -> pd.DataFrame:
    """One row per measurement time; columns as docs/outputs.md gives them."""
    sim = result.sim
    columns: dict[str, Any] = {"t": sim.t}
    _xyz(columns, "obs_", sim.observer_used)
    _xyz(columns, "tgt_", sim.target_position)
    _xyz(columns, "tgt_v", sim.target_velocity)
    measurement_columns(columns, sim.z)
    filter_columns(columns, run.track)
    columns["nees"] = run.nees
    for name in PARAMETERS:
        unit = "deg" if UNITS[name] == "deg" else "mps"
        columns[f"true_{name}_{unit}"] = result.truth[name]
        columns[f"est_{name}_{unit}"] = run.estimate[name]
        columns[f"err_{name}_{unit}"] = run.errors[name]
    sigma_and_geodetic_columns(columns, run.track, sim.observer_used, result.scenario.origin)
    if result.scenario.origin is not None:
        _xyz(columns, "tgt_", geodetic_from_enu(sim.target_position, result.scenario.origin),
             ("lat_deg", "lon_deg", "alt_m"))  # fmt: skip
    if result.scenario.observer.gps_sigma_m > 0:
        _xyz(columns, "obs_true_", sim.observer_position)
    return pd.DataFrame(columns)


def convergence_frame(result: RunResult) -> pd.DataFrame:
    reference = result.scenario.reference
    rows = []
    for run in result.filters.values():
        for row in run.convergence:
            paper = None
            if reference is not None:
                paper = getattr(getattr(reference, row.phase), f"{row.parameter}_s")
            rows.append(
                {
                    "filter": row.filter,
                    "phase": row.phase,
                    "parameter": row.parameter,
                    "tolerance": None if math.isnan(row.tolerance) else row.tolerance,
                    "unit": UNITS.get(row.parameter, ""),
                    "converged_at_s": row.converged_at_s,
                    "paper_s": paper,
                }
            )
    return pd.DataFrame(
        rows, columns=["filter", "phase", "parameter", "tolerance", "unit", "converged_at_s", "paper_s"]
    )


def filter_json(result: RunResult) -> dict[str, Any]:
    """The numeric setup an independent implementation needs to reproduce ``est_*``."""
    run = next(iter(result.filters.values()))
    setup = run.setup
    t = result.sim.t
    # A run with too few detections never starts (start_index = T): its first step is the radar's dt.
    started = setup.start_index + 1 < t.size
    dt = float(t[setup.start_index + 1] - t[setup.start_index]) if started else result.scenario.radar.dt_s
    observer_t0 = result.sim.observer_used[min(setup.start_index, t.size - 1)]
    return {
        "engine": {
            "filterpy": "filterpy.ExtendedKalmanFilter (Joseph-form update)",
            "fast": "radar_ekf fast engine (numba; the same algorithm, Joseph-form update)",
        }[result.engine],
        "state": list(STATE_NAMES),
        "dt": dt,
        "t0": setup.t0,
        "x0": setup.x0.tolist(),
        "P0": setup.P0.tolist(),
        "Q": process_noise(dt, setup.sigma_w).tolist(),
        "sigma_w": setup.sigma_w,
        "R": setup.R.tolist(),
        "R_units": ["m^2", "rad^2", "rad^2"],
        "observer_t0": observer_t0.tolist(),
        "started": started,
        "window": setup.detector.window,
        "alpha": setup.detector.alpha,
        "threshold": setup.detector.threshold,
        "q_factor": setup.detector.q_factor,
        "filters": {
            name: {"adapt_q": r.setup.detector.adapt, "track_file": track_file_for(result, name)}
            for name, r in result.filters.items()
        },
    }


def run_json(result: RunResult, scenario_file: str, command: list[str], elapsed_s: float) -> dict[str, Any]:
    return {
        "radar_ekf_version": __version__,
        "command": command,
        "scenario_file": scenario_file,
        "scenario": result.scenario.model_dump(mode="json"),
        "seed": {
            "root": result.scenario.seed,
            "spawn_key": list(result.sim.seed.spawn_key),
            "run_index": int(result.sim.seed.spawn_key[-1]),
        },
        "drawn": result.sim.drawn,  # this run's values of the scenario's random fields (dotted path)
        "library_versions": library_versions(),
        "platform": platform.platform(),
        "elapsed_s": round(elapsed_s, 3),
        "filter": filter_json(result),
        **recordings_json(result.scenario),
    }


def write_run_results(
    result: RunResult,
    out_dir: Path,
    scenario_file: str,
    command: list[str],
    started: float,
    extra: Callable[[Path], dict[str, Any]] | None = None,
) -> Path:
    """Write the whole results folder atomically and return its path. ``extra`` writes more
    files into the staged folder (the Monte Carlo outputs) and returns entries for run.json."""
    from radar_ekf.reports.plots import run as run_figures  # matplotlib is imported only when figures are drawn

    tracks = {name: track_table(result, run) for name, run in result.filters.items()}
    convergence = convergence_frame(result)
    with staged_directory(out_dir) as stage:
        for name, table in tracks.items():
            table.to_csv(stage / track_file_for(result, name), index=False)
        convergence.to_csv(stage / "convergence.csv", index=False)
        bounds_table(result.bounds).to_csv(stage / "bounds.csv", index=False, float_format="%.7g")
        write_text_atomic(stage / "summary.md", summary_markdown(result, convergence))
        figures = run_figures.RunFigures(
            name=result.scenario.name,
            detector=result.scenario.detector,
            tracks=tracks,
            labels={name: FILTER_LABELS.get(name, name) for name in tracks},
            threshold=next(iter(result.filters.values())).setup.detector.threshold,
            scenario=result.scenario,
            maneuvers=result.sim.maneuvers,
            convergence=convergence,
        )
        run_figures.draw_run_figures(stage, figures)
        more = extra(stage) if extra is not None else {}
        payload = run_json(result, scenario_file, command, time.perf_counter() - started) | more
        write_text_atomic(stage / "run.json", json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return out_dir
