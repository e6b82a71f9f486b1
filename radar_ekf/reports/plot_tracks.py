"""The results folder of ``radar-ekf track`` on a plot file: tracks.csv (each live track at
each scan: its id, status, state and sigmas), track.md (what the tracker did, and with
``--truth`` how its tracks score), gospa.csv (with ``--truth``: each scan's GOSPA and parts),
map.png and tracks.png, and run.json naming what made the folder. Written staged and renamed
into place."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from radar_ekf.evaluation.picture import false_tracks_per_hour
from radar_ekf.experiments.plot_tracking import PlotScore, TrackedPlots, track_lives
from radar_ekf.files.atomic import staged_directory, write_text_atomic
from radar_ekf.reports.common import library_versions
from radar_ekf.reports.picture import filter_words, logic_words
from radar_ekf.tracking.logic import CONFIRMED, TENTATIVE
from radar_ekf.version import __version__

STATUS_NAMES = {TENTATIVE: "tentative", CONFIRMED: "confirmed"}
STATE_COLUMNS = ("vx_mps", "vy_mps", "vz_mps", "x_m", "y_m", "z_m")  # the state's order, [v, p]
TRACK_COLUMNS = ("t", "track", "status", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "sigma_x_m", "sigma_y_m",
                 "sigma_z_m", "sigma_vx_mps", "sigma_vy_mps", "sigma_vz_mps")  # fmt: skip
PARTS = ("gospa", "localisation", "missed", "false")


def tracks_table(tracked: TrackedPlots) -> pd.DataFrame:
    """tracks.csv: a row per live track and scan, in scan order and, within a scan, the order
    the tracks were started in; positions in the local frame (east, north, up from the
    origin), velocities in m/s, sigmas the square roots of the covariance's diagonal."""
    k, slot = np.nonzero(tracked.track_id >= 0)
    state, sigma = tracked.state[k, slot], tracked.sigma[k, slot]
    columns: dict[str, Any] = {
        "t": tracked.plots.t[k],
        "track": tracked.track_id[k, slot],
        "status": [STATUS_NAMES[int(s)] for s in tracked.status[k, slot]],
    }
    for i, name in enumerate(STATE_COLUMNS):
        columns[name] = state[:, i]
    for i, name in enumerate(STATE_COLUMNS):
        columns[f"sigma_{name}"] = sigma[:, i]
    return pd.DataFrame(columns)[list(TRACK_COLUMNS)]


def gospa_frame(tracked: TrackedPlots, score: PlotScore) -> pd.DataFrame:
    frame = pd.DataFrame(score.table, columns=list(PARTS))
    frame.insert(0, "t", tracked.plots.t)
    frame["confirmed_tracks"] = (tracked.status == CONFIRMED).sum(axis=1)
    frame["targets_in_coverage"] = score.truth.seen.sum(axis=1)
    return frame


def _duration(tracked: TrackedPlots) -> float:
    t = tracked.plots.t
    return float(t[-1] - t[0])


def track_markdown(tracked: TrackedPlots, score: PlotScore | None, sources: dict[str, str]) -> str:
    plots, entry, config = tracked.plots, tracked.tracker, tracked.config
    lives = track_lives(tracked)
    steps = plots.t.size
    confirmed = [life for life in lives.values() if life[1] >= 0]
    ended = [life for life in lives.values() if life[2] < steps - 1]
    logic = logic_words(entry)
    lines = [
        f"# {config.name}: tracking `{sources['plots']}` with `{entry.name}`", "",
        f"{steps} scans over {_duration(tracked):g} s, {int(plots.counts.sum())} detections "
        f"({plots.counts.mean():.1f} a scan, at most {int(plots.counts.max())}), none labelled for the tracker; "
        f"global nearest neighbour in the {tracked.engine} engine, each track a {filter_words(entry)}, gate P "
        f"{entry.gate_probability:g}, two-point starts within "
        f"{entry.max_speed_mps:g} m/s; {logic}.", "",
        "## Tracks", "",
        "| started | confirmed | deleted before the last scan | live at the last scan | confirmed and live at the "
        "last scan | pairs not started (max_tracks) |",
        "|---|---|---|---|---|---|",
        f"| {len(lives)} | {len(confirmed)} | {len(ended)} | {len(lives) - len(ended)} | "
        f"{int((tracked.status[-1] == CONFIRMED).sum())} | {tracked.capped} |",
    ]  # fmt: skip
    if score is not None:
        lines += _score_lines(tracked, score, sources)
    files = "`tracks.csv` (every live track at every scan), `map.png`, `tracks.png`"
    if score is not None:
        files += ", `gospa.csv` (each scan's GOSPA and parts)"
    lines += ["", f"Files: {files}; the tracks.csv columns are in docs/many-targets.md.", ""]
    return "\n".join(lines)


def _score_lines(tracked: TrackedPlots, score: PlotScore, sources: dict[str, str]) -> list[str]:
    compare = tracked.config.compare
    c, p = compare.cutoff_m, compare.order
    mean = score.table.mean(axis=0)
    rms = math.sqrt(float(np.mean(score.table[:, 0] ** 2)))
    hours_rate = false_tracks_per_hour(int(score.false_tracks.size), _duration(tracked))
    lines = [
        "", f"## Against the truth (`{sources['truth']}`)", "",
        f"GOSPA (Rahmathullah, Garcia-Fernandez and Svensson 2017): cutoff c = {c:g} m, order p = {p:g}, alpha = 2, "
        f"on 3-D position, over the confirmed tracks and the targets in coverage; its parts are terms of GOSPA^{p:g} "
        f"(m^{p:g}), means over the scans. A target is held by the confirmed track one assignment a scan pairs it "
        "with (closer than c).", "",
        "| mean GOSPA (m) | RMS GOSPA (m) | localisation | missed | false | false confirmed tracks | an hour |",
        "|---|---|---|---|---|---|---|",
        f"| {mean[0]:,.0f} | {rms:,.0f} | {mean[1]:,.4g} | {mean[2]:,.4g} | {mean[3]:,.4g} | "
        f"{score.false_tracks.size} | {hours_rate:.2f} |", "",
        "| target | scans in coverage | first confirmed track (s after entering) | completeness | breaks | swaps |",
        "|---|---|---|---|---|---|",
    ]  # fmt: skip
    for name, record in zip(score.truth.names, score.records, strict=True):
        first = "never" if math.isnan(record.time_to_first_track_s) else f"{record.time_to_first_track_s:g}"
        completeness = "-" if math.isnan(record.completeness) else f"{record.completeness:.3f}"
        lines.append(f"| {name} | {record.covered_scans} | {first} | {completeness} | {record.breaks} | "
                     f"{record.swaps} |")  # fmt: skip
    return lines


def track_json(tracked: TrackedPlots, score: PlotScore | None, sources: dict[str, str], command: list[str],
               elapsed_s: float) -> dict[str, Any]:  # fmt: skip
    lives = track_lives(tracked)
    payload: dict[str, Any] = {
        "kind": "track",
        "radar_ekf_version": __version__,
        "command": command,
        "config": {"name": tracked.config.name, "file": sources["config"]},
        "plots": sources["plots"],
        "truth": sources.get("truth"),
        "engine": tracked.engine,
        "tracker": tracked.tracker.model_dump(),
        "scans": int(tracked.plots.t.size),
        "detections": int(tracked.plots.counts.sum()),
        "tracks_started": len(lives),
        "tracks_confirmed": sum(1 for life in lives.values() if life[1] >= 0),
        "pairs_not_started": tracked.capped,
        "elapsed_seconds": round(elapsed_s, 3),
        "versions": library_versions(),
    }
    if score is not None:
        payload["mean_gospa_m"] = float(score.table[:, 0].mean())
        payload["false_confirmed_tracks"] = int(score.false_tracks.size)
    return payload


def write_plot_track_results(tracked: TrackedPlots, score: PlotScore | None, out_dir: Path, sources: dict[str, str],
                             command: list[str], started: float) -> Path:  # fmt: skip
    """The whole folder, staged and renamed into place."""
    from radar_ekf.reports.plots import picture as figures

    plots, name = tracked.plots, tracked.config.name
    with staged_directory(out_dir) as stage:
        tracks_table(tracked).to_csv(stage / "tracks.csv", index=False, float_format="%.10g")
        write_text_atomic(stage / "track.md", track_markdown(tracked, score, sources))
        confirmed = tracked.status == CONFIRMED
        if score is not None:
            gospa_frame(tracked, score).to_csv(stage / "gospa.csv", index=False, float_format="%.7g")
            truths, names = score.truth.position, score.truth.names
        else:
            truths, names = np.full((plots.t.size, 0, 3), np.nan), []
        figures.map_figure(stage / "map.png", f"{name}: {tracked.tracker.name}'s confirmed tracks"
                           + (" and the truths" if score is not None else ""), truths, names, tracked.track_id,
                           confirmed, tracked.state[..., 3:], plots.observer[0])  # fmt: skip
        in_coverage = score.truth.seen.sum(axis=1).astype(float) if score is not None else None
        counts = {tracked.tracker.name: confirmed.sum(axis=1).astype(float)}
        figures.track_count_figure(stage / "tracks.png", f"{name}: confirmed tracks, scan by scan", plots.t,
                                   in_coverage, counts, mean=False)  # fmt: skip
        payload = track_json(tracked, score, sources, command, time.perf_counter() - started)
        write_text_atomic(stage / "run.json", json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return out_dir
