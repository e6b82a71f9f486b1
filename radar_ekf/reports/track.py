"""Outputs of ``radar-ekf track`` (recorded measurements, no truth) and the line-by-line track
report (``--report FILE.jsonl``) of ``run`` and ``track``."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pandas as pd

from radar_ekf.evaluation.metrics import PARAMETERS, UNITS, mean_chi2_band, parameter_sigmas, target_parameters
from radar_ekf.experiments.single import TrackedFilter, TrackResult
from radar_ekf.files.atomic import staged_directory, write_text_atomic
from radar_ekf.filters.base import FilterTrack
from radar_ekf.filters.models import DIM_Z, STATE_NAMES, process_noise
from radar_ekf.reports.common import FILTER_LABELS, library_versions
from radar_ekf.reports.run import filter_columns, measurement_columns, sigma_and_geodetic_columns
from radar_ekf.scenario.schema import Origin
from radar_ekf.sensor.detection_rows import geodetic_from_enu
from radar_ekf.version import __version__


def track_output_table(result: TrackResult, tracked: TrackedFilter) -> pd.DataFrame:
    """track.csv of recorded data: the run contract without truth columns."""
    meas = result.measurements
    columns: dict[str, Any] = {"t": meas.t}
    for i, axis in enumerate("xyz"):
        columns[f"obs_{axis}"] = meas.observer[:, i]
    measurement_columns(columns, meas.z)
    columns["detected"] = meas.detected.astype(int)
    filter_columns(columns, tracked.track)
    for name in PARAMETERS:
        unit = "deg" if UNITS[name] == "deg" else "mps"
        columns[f"est_{name}_{unit}"] = tracked.estimate[name]
    sigma_and_geodetic_columns(columns, tracked.track, meas.observer, result.config.origin)
    return pd.DataFrame(columns)


def _episodes(t: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """(first, last) time of each run of consecutive flagged rows."""
    out = []
    k = 0
    while k < flags.size:
        if flags[k]:
            j = k
            while j + 1 < flags.size and flags[j + 1]:
                j += 1
            out.append((float(t[k]), float(t[j])))
            k = j + 1
        else:
            k += 1
    return out


def _nis_row(label: str, values: np.ndarray) -> str:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return f"| {label} | 0 | - | - |"
    low, high = mean_chi2_band(DIM_Z, values.size, 0.95)
    mean = float(values.mean())
    verdict = (
        "inside" if low <= mean <= high else ("above: R or Q too small" if mean > high else "below: R or Q too large")
    )
    return f"| {label} | {values.size} | {mean:.3f} | [{low:.3f}, {high:.3f}] ({verdict}) |"


def track_summary_markdown(result: TrackResult) -> str:
    cfg = result.config
    meas = result.measurements
    t = meas.t
    dt = np.diff(t)
    detected = meas.detected
    first = next(iter(result.filters.values()))
    det = cfg.detector
    lines = [
        f"# {cfg.name}: tracking `{meas.source}`",
        "",
        f"{t.size} rows from t = {t[0]:g} s to {t[-1]:g} s: {int(detected.sum())} detections, "
        f"{int((~detected).sum())} missed (predicted only). Sample interval min / median / max: "
        f"{dt.min():.3g} / {np.median(dt):.3g} / {dt.max():.3g} s. Observer given "
        f"{'in WGS-84, converted to ENU at the origin' if meas.geodetic else 'in the local frame'}; "
        f"{'per-row sigmas in the file' if meas.sigma_rows is not None else 'measurement noise from the config'}.",
        "",
        f"Filter: EKF ({result.engine} engine), sigma_w = {cfg.filter.sigma_w_mps2:g} m/s^2, initialisation "
        f"`{cfg.filter.init.method}`, t0 = {first.setup.t0:g} s; detector L = {det.window} received "
        f"measurements, alpha = {det.alpha:g}, threshold {first.setup.detector.threshold:.2f}, Q factor "
        f"{det.q_factor:g}. There is no truth here: the checks below are what the data itself can say.",
        "",
        "## Detector activity",
        "",
        "| Filter | Decided steps | Flagged | Episodes (first to last flagged time) |",
        "|---|---:|---:|---|",
    ]
    for tracked in result.filters.values():
        track = tracked.track
        decided = np.isfinite(track.window_sum)
        flagged = track.maneuver & decided
        episodes = _episodes(t, track.maneuver & track.estimated)
        shown = ", ".join(f"{a:g}-{b:g} s" for a, b in episodes[:8]) + (" ..." if len(episodes) > 8 else "")
        share = f"{100 * flagged.sum() / max(decided.sum(), 1):.1f} %"
        lines.append(f"| {FILTER_LABELS.get(tracked.name, tracked.name)} | {int(decided.sum())} | {share} | "
                     f"{len(episodes)}: {shown or 'none'} |")  # fmt: skip
    lines += [
        "",
        "## Consistency: time-averaged NIS against its chi-square band",
        "",
        "Without truth, the normalised innovations are the check of tuning: for a filter whose R and Q fit "
        "the data, the mean of N NIS values lies in [chi2.ppf(0.025, 3N)/N, chi2.ppf(0.975, 3N)/N] with 95 % "
        'probability (Bar-Shalom et al. 2001, sec. 5.4.2). Manoeuvres raise it; "quiet" leaves out the '
        "flagged episodes and the 20 steps after each.",
        "",
        "| Filter: samples | N | Mean NIS | 95 % band |",
        "|---|---:|---:|---|",
    ]
    for tracked in result.filters.values():
        label = FILTER_LABELS.get(tracked.name, tracked.name)
        nis = tracked.track.nis
        quiet = np.ones(t.size, dtype=bool)
        for start, end in _episodes(t, tracked.track.maneuver & tracked.track.estimated):
            quiet &= ~((t >= start) & (t <= end + 20 * np.median(dt)))
        lines.append(_nis_row(f"{label}: all", nis))
        lines.append(_nis_row(f"{label}: quiet", np.where(quiet, nis, np.nan)))
    lines += ["", "## Last estimate", ""]
    for tracked in result.filters.values():
        track = tracked.track
        k = int(np.flatnonzero(track.estimated)[-1]) if track.estimated.any() else -1
        if k < 0:
            continue
        est, sig = tracked.estimate, tracked.sigmas
        lines.append(f"- {FILTER_LABELS.get(tracked.name, tracked.name)} at t = {t[k]:g} s: course "
                     f"{est['course'][k]:.2f} +- {sig['course'][k]:.2f} deg, speed {est['speed'][k]:.2f} +- "
                     f"{sig['speed'][k]:.2f} m/s, elevation {est['elevation'][k]:.3f} +- {sig['elevation'][k]:.3f} deg "
                     "(1 sigma from P).")  # fmt: skip
        if track.failed_at >= 0:
            lines.append(f"- **{tracked.name} failed at t = {t[track.failed_at]:g} s** ({track.failure}).")
    lines += [
        "",
        "## Files",
        "",
        "- `track.csv` (and `track_fixed_q.csv`), `run.json`, `trajectory.png`, "
        "`speed.png`, `course.png`, `elevation.png` (estimates with 2-sigma bands), `detector.png`",
        "",
    ]
    return "\n".join(lines)


def write_track_results(
    result: TrackResult, out_dir: Path, measurement_file: str, config_file: str, command: list[str], started: float
) -> Path:
    """The results folder of ``radar-ekf track``, written atomically."""
    from radar_ekf.reports.plots import run as run_figures

    tables = {name: track_output_table(result, tracked) for name, tracked in result.filters.items()}
    primary = next(iter(tables))
    first = result.filters[primary].setup
    dts = np.diff(result.measurements.t)
    with staged_directory(out_dir) as stage:
        for name, table in tables.items():
            table.to_csv(stage / ("track.csv" if name == primary else f"track_{name}.csv"), index=False)
        write_text_atomic(stage / "summary.md", track_summary_markdown(result))
        figures = run_figures.RunFigures(
            name=result.config.name,
            detector=result.config.detector,
            tracks=tables,
            labels={name: FILTER_LABELS.get(name, name) for name in tables},
            threshold=first.detector.threshold,
        )
        run_figures.draw_run_figures(stage, figures)
        payload = {
            "radar_ekf_version": __version__,
            "command": command,
            "measurement_file": measurement_file,
            "config_file": config_file,
            "config": result.config.model_dump(mode="json"),
            "library_versions": library_versions(),
            "elapsed_s": round(time.perf_counter() - started, 3),
            "filter": {
                "engine": result.engine,
                "state": list(STATE_NAMES),
                "t0": first.t0,
                "x0": first.x0.tolist(),
                "P0": first.P0.tolist(),
                "Q_per_s2": process_noise(1.0, first.sigma_w).tolist(),
                "R": first.R.tolist(),
                "observer_sigma_m": first.observer_sigma,
                "window": first.detector.window,
                "alpha": first.detector.alpha,
                "threshold": first.detector.threshold,
                "q_factor": first.detector.q_factor,
                "dt_min_s": float(dts.min()),
                "dt_max_s": float(dts.max()),
            },
        }
        write_text_atomic(stage / "run.json", json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return out_dir


# ----------------------------------------------------------------------------- the stream


def _finite(value: float) -> float | None:
    return None if not math.isfinite(value) else float(value)


def write_track_report(
    handle: TextIO,
    t: np.ndarray,
    observer: np.ndarray,
    track: FilterTrack,
    updated: np.ndarray,
    origin: Origin | None,
    every_s: float,
) -> int:
    """One JSON object per line, per measurement update, at most one every ``every_s`` seconds
    (0: every update), flushed line by line so a consumer can follow the file as it grows.
    Returns the number of lines written. Schema in docs/commands.md ("Track report")."""
    estimate = target_parameters(track.x)
    sigma = parameter_sigmas(track.x, track.P)
    absolute = observer + track.x[:, 3:]
    geodetic = geodetic_from_enu(absolute, origin) if origin is not None else None
    last = -math.inf
    lines = 0
    for k in np.flatnonzero(updated & track.estimated):
        if t[k] < last + every_s - 1e-9:
            continue
        last = float(t[k])
        position_sigma = np.sqrt(np.maximum(np.diag(track.P[k])[3:], 0.0))
        velocity_sigma = np.sqrt(np.maximum(np.diag(track.P[k])[:3], 0.0))
        record: dict[str, Any] = {
            "t_s": float(t[k]),
            "position_m": [float(v) for v in absolute[k]],
            "position_sigma_m": [float(v) for v in position_sigma],
            "velocity_mps": [float(v) for v in track.x[k, :3]],
            "velocity_sigma_mps": [float(v) for v in velocity_sigma],
            "course_deg": _finite(estimate["course"][k]),
            "course_sigma_deg": _finite(sigma["course"][k]),
            "speed_mps": _finite(estimate["speed"][k]),
            "speed_sigma_mps": _finite(sigma["speed"][k]),
            "elevation_deg": _finite(estimate["elevation"][k]),
            "elevation_sigma_deg": _finite(sigma["elevation"][k]),
            "maneuver": bool(track.maneuver[k]),
        }
        if geodetic is not None:
            record["lat_deg"], record["lon_deg"], record["alt_m"] = (float(v) for v in geodetic[k])
        handle.write(json.dumps(record, allow_nan=False) + "\n")
        handle.flush()
        lines += 1
    return lines
