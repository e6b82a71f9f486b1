"""The results folder of ``radar-ekf compare`` on a picture of many targets: compare.csv (a
row per tracker, figure, target and statistic), gospa.csv (each scan's mean GOSPA and parts),
compare.md (the "Many targets" tables), compare.json, and the figures (plots/picture.py).
Written staged and renamed into place."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from radar_ekf.evaluation.picture import false_tracks_per_hour
from radar_ekf.experiments.filter_choice import turn_model
from radar_ekf.experiments.picture_compare import PictureComparison, TrackerSummary
from radar_ekf.files.atomic import staged_directory, write_text_atomic
from radar_ekf.reports.common import compare_head, library_versions
from radar_ekf.scenario.picture_trackers import TrackerEntry
from radar_ekf.tracking.logic import CONFIRMED

PARTS = ("gospa", "localisation", "missed", "false")
HELD_SOON_SCANS = 5  # "held within 5 scans of entering coverage"


def _row(tracker: str, quantity: str, target: str, statistic: str, value: float, unit: str) -> dict[str, Any]:
    return {"tracker": tracker, "quantity": quantity, "target": target, "statistic": statistic,
            "value": value, "unit": unit}  # fmt: skip


def tracker_rows(result: PictureComparison, summary: TrackerSummary) -> list[dict[str, Any]]:
    """One tracker's rows of compare.csv."""
    name, runs = summary.name, summary.runs
    order = result.picture.compare.order
    per_scan = summary.gospa_sum / runs
    mean_gospa = float(np.mean(per_scan[:, 0]))
    rms_gospa = math.sqrt(float(np.mean(summary.gospa_squares / runs)))
    rows = [_row(name, "gospa", "all", "mean", mean_gospa, "m"), _row(name, "gospa", "all", "rms", rms_gospa, "m")]
    for i, part in enumerate(PARTS[1:], start=1):
        rows.append(_row(name, f"gospa_{part}", "all", "mean", float(np.mean(per_scan[:, i])), f"m^{order:g}"))
    hours = runs * result.picture.duration_s / 3600.0
    per_hour = false_tracks_per_hour(summary.false_tracks, hours * 3600.0)
    rows.append(_row(name, "false_tracks", "all", "per_hour", per_hour, "1/h"))
    rows.append(_row(name, "false_tracks", "all", "count", float(summary.false_tracks), "tracks"))
    rows.append(_row(name, "capped_detections", "all", "count", float(summary.capped), "detections"))
    if summary.association == "jpda":  # the track-scans whose cluster passed the cap on joint events
        rows.append(_row(name, "jpda_past_cap", "all", "count", float(summary.approximated), "track-scans"))
    if summary.association == "mht":  # the cluster-scans whose search passed its cap on nodes
        rows.append(_row(name, "mht_past_cap", "all", "count", float(summary.approximated), "cluster-scans"))
    first = np.array(summary.time_to_first)
    completeness, breaks, swaps = (np.array(a, dtype=float) for a in (summary.completeness, summary.breaks,
                                                                       summary.swaps))  # fmt: skip
    soon = HELD_SOON_SCANS * result.picture.radar.dt_s
    for n, target in enumerate(result.picture.target_names()):
        held = np.isfinite(first[:, n])
        median = float(np.median(first[held, n])) if held.any() else math.nan
        rows += [
            _row(name, "time_to_first_track", target, "median", median, "s"),
            _row(name, "time_to_first_track", target, "never_held", float(np.mean(~held)), "share"),
            _row(name, "held_within_5_scans", target, "share", float(np.mean(first[:, n] <= soon)), "share"),
            _row(name, "completeness", target, "mean", float(np.mean(completeness[:, n])), "share"),
            _row(name, "breaks", target, "mean", float(np.mean(breaks[:, n])), "per run"),
            _row(name, "swaps", target, "mean", float(np.mean(swaps[:, n])), "per run"),
        ]
        rows += _error_rows(summary, n, target)
    return rows


def _error_rows(summary: TrackerSummary, n: int, target: str) -> list[dict[str, Any]]:
    """Target n's RMSE over the scans a confirmed track holds it (and its bound exists), its
    bound's RMS over the same scans (weighted by the runs held at each), and their ratio."""
    scans = int(summary.held_scans[:, n].sum())
    rows = [_row(summary.name, "held_scans", target, "count", float(scans), "run-scans")]
    kinds = (("position", summary.position_squares, summary.position_bound_squares, "m"),
             ("velocity", summary.velocity_squares, summary.velocity_bound_squares, "m/s"))  # fmt: skip
    for quantity, squares, bound_squares, unit in kinds:
        rmse = math.sqrt(squares[n] / scans) if scans else math.nan
        bound_rms = math.sqrt(bound_squares[n] / scans) if scans else math.nan
        rows += [
            _row(summary.name, f"{quantity}_rmse", target, "held", rmse, unit),
            _row(summary.name, f"{quantity}_bound", target, "held", bound_rms, unit),
            _row(summary.name, f"{quantity}_rmse_over_bound", target, "held", rmse / bound_rms if scans else math.nan,
                 "ratio"),
        ]  # fmt: skip
    return rows


def picture_table(result: PictureComparison) -> pd.DataFrame:
    return pd.DataFrame([row for s in result.trackers.values() for row in tracker_rows(result, s)])


def gospa_table(result: PictureComparison) -> pd.DataFrame:
    """Each scan's mean GOSPA and parts over the runs, per tracker."""
    frames = []
    for summary in result.trackers.values():
        per_scan = summary.gospa_sum / summary.runs
        frame = pd.DataFrame(per_scan, columns=list(PARTS))
        frame.insert(0, "t", result.truth.t)
        frame.insert(0, "tracker", summary.name)
        frame["confirmed_tracks"] = summary.confirmed_sum / summary.runs
        frame["targets_in_coverage"] = summary.seen_sum / summary.runs
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def filter_words(entry: TrackerEntry) -> str:
    """A track's filter in a few words: its motion model, process noise and Q policy (or its
    IMM's models and their switching probabilities)."""
    if entry.imm is not None:
        models = []
        for model in entry.imm.models:
            turn = turn_model(model, model.motion, False)
            kind = "CV" if turn is None else f"CT (turn-rate noise {math.degrees(turn.turn_rate_noise):g} deg/s^2)"
            models.append(f"{model.name}: {kind}, sigma_w {model.sigma_w_mps2:g} m/s^2")
        stay = ", ".join(f"{row[j]:g}" for j, row in enumerate(entry.imm.transition))
        return f"IMM of {len(models)} ({'; '.join(models)}), P(stay) {stay}"
    words = f"CV EKF, sigma_w {entry.sigma_w_mps2:g} m/s^2"
    turn = turn_model(entry, entry.motion, False)
    if turn is not None:
        noise, prior = math.degrees(turn.turn_rate_noise), math.degrees(turn.initial_turn_rate_sigma)
        words = (f"CT EKF, sigma_w {entry.sigma_w_mps2:g} m/s^2, turn-rate noise {noise:g} deg/s^2, omega's prior "
                 f"{prior:g} deg/s")  # fmt: skip
    if entry.q_policy == "chi2_window":
        words += f", Q x{entry.q_factor:g} on a chi-square window (L {entry.window}, alpha {entry.alpha:g})"
    elif entry.q_policy == "fading_memory":
        words += f", Q x{entry.q_factor:g} on a fading-memory sum (rho {entry.rho:g}, alpha {entry.alpha:g})"
    return words


def logic_words(entry: TrackerEntry) -> str:
    """A tracker's track logic in a few words, as its entry sets it."""
    if entry.logic == "history":
        words = (f"M of N: {entry.confirm.hits} of {entry.confirm.scans} to confirm, {entry.delete_misses} misses in a "
                 "row to delete")  # fmt: skip
    else:
        score = entry.score
        words = (f"track score: P_FC {score.false_confirmation:g}, P_TM {score.true_deletion:g}, beta_NT "
                 f"{score.new_target_density:g} per m rad^2, a drop of {score.score_drop:g} deletes")  # fmt: skip
    if entry.delete_sigma_m is not None:
        words += f"; a position sigma past {entry.delete_sigma_m:g} m deletes"
    return words


def _tracker_lines(result: PictureComparison) -> list[str]:
    lines = ["| tracker | association | track logic | filter |", "|---|---|---|---|"]
    for entry in result.picture.trackers:
        mht = entry.mht
        association = {
            "gnn": "global nearest neighbour",
            "jpda": f"{'IMM-JPDA' if entry.imm is not None else 'JPDA'} (a hit at {entry.hit_threshold:g}; "
                    f"exact up to {entry.max_joint_events:,} joint events a cluster, past that its "
                    f"{entry.k_best_events:,} most probable)",
            "mht": f"track-oriented MHT (N = {mht.n_scan}, {mht.max_branches} branches a track, {mht.k_best} best "
                   f"hypotheses, P_death {mht.death_probability:g})",
        }.get(entry.association, "each target's own detections (the yardstick)")  # fmt: skip
        lines.append(f"| `{entry.name}` | {association} | {logic_words(entry)} | {filter_words(entry)}, gate P "
                     f"{entry.gate_probability:g} |")  # fmt: skip
    return lines


def _value(table: pd.DataFrame, tracker: str, quantity: str, target: str, statistic: str) -> float:
    hit = table[(table.tracker == tracker) & (table.quantity == quantity) & (table.target == target)
                & (table.statistic == statistic)]  # fmt: skip
    return float(hit["value"].iloc[0])


def picture_markdown(result: PictureComparison, table: pd.DataFrame, source: str) -> str:
    picture = result.picture
    radar = picture.radar
    clutter = radar.clutter.per_scan if radar.clutter is not None else 0.0
    c, p = picture.compare.cutoff_m, picture.compare.order
    lines = [
        f"# Many targets: {picture.name}", "",
        f"{picture.description.rstrip('.')}. {result.runs} runs of `{source}` (root seed {picture.seed}; run i "
        f"from SeedSequence child i), {len(picture.targets)} targets over {picture.duration_s:g} s, a scan "
        f"every {radar.dt_s:g} s, P_D {radar.p_detect:g}, {clutter:g} false alarms a scan over the surveillance "
        f"region; every tracker tracked the same scans, without their labels, in the {result.engine} engine.", "",
        f"GOSPA (Rahmathullah, Garcia-Fernandez and Svensson 2017): cutoff c = {c:g} m, order p = {p:g}, alpha = 2, "
        f"on 3-D position, over the confirmed tracks and the targets in coverage, each scan; its parts are terms of "
        f"GOSPA^{p:g} (m^{p:g}). A target is held by the confirmed track the same assignment pairs it with (closer "
        "than c). Its RMSE is over the scans a confirmed track holds it; its bound, over the same scans, is the "
        "posterior Cramer-Rao bound along its truth (no process noise on a leg, its turns' departures as Gaussian "
        "noise) from its second scan in coverage, with the information reduction factor of the clutter (Niu, Willett "
        "and Bar-Shalom 2001), as if it were alone: the other targets are not in it, and on a long straight leg it "
        "keeps falling where a tracker with process noise levels off.", "",
        *_tracker_lines(result), "",
        "## Many targets", "",
        "| tracker | mean GOSPA (m) | RMS GOSPA (m) | localisation | missed | false | false tracks an hour |",
        "|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for name in result.trackers:
        cells = [_value(table, name, q, "all", s) for q, s in (("gospa", "mean"), ("gospa", "rms"),
                 ("gospa_localisation", "mean"), ("gospa_missed", "mean"), ("gospa_false", "mean"),
                 ("false_tracks", "per_hour"))]  # fmt: skip
        lines.append(f"| `{name}` | {cells[0]:,.0f} | {cells[1]:,.0f} | {cells[2]:,.4g} | {cells[3]:,.4g} | "
                     f"{cells[4]:,.4g} | {cells[5]:.2f} |")  # fmt: skip
    for name in result.trackers:
        lines += ["", f"### `{name}`, per target", "",
                  "| target | first confirmed track (median, s) | held within 5 scans | completeness | breaks a run | "
                  "swaps a run | position RMSE (m) / bound | velocity RMSE (m/s) / bound |",
                  "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for target in picture.target_names():
            first = _value(table, name, "time_to_first_track", target, "median")
            errors = [f"{_value(table, name, f'{q}_rmse', target, 'held'):,.4g} / "
                      f"{_value(table, name, f'{q}_bound', target, 'held'):,.4g} "
                      f"({_value(table, name, f'{q}_rmse_over_bound', target, 'held'):.2f}x)"
                      for q in ("position", "velocity")]  # fmt: skip
            lines.append(
                f"| {target} | {'never' if math.isnan(first) else f'{first:g}'} | "
                f"{_value(table, name, 'held_within_5_scans', target, 'share'):.1%} | "
                f"{_value(table, name, 'completeness', target, 'mean'):.3f} | "
                f"{_value(table, name, 'breaks', target, 'mean'):.2f} | "
                f"{_value(table, name, 'swaps', target, 'mean'):.2f} | {errors[0]} | {errors[1]} |"
            )
    lines += ["", "Figures: `gospa.png` (the mean parts over time), `map.png` (run 0's truths and confirmed "
              "tracks), `tracks.png` (confirmed tracks against the targets in coverage). Tables: `compare.csv`, "
              "`gospa.csv`.", ""]  # fmt: skip
    return "\n".join(lines)


def picture_json(result: PictureComparison, source: str, command: list[str], elapsed_s: float) -> dict[str, Any]:
    picture = result.picture
    return {
        **compare_head(picture.name, source, command, result.runs, picture.seed, result.engine),
        "trackers": {e.name: e.model_dump() for e in result.picture.trackers},
        "cpu_seconds": {n: round(s, 4) for n, s in result.seconds.items()},
        "elapsed_seconds": round(elapsed_s, 3),
        "versions": library_versions(),
    }


def write_picture_results(result: PictureComparison, out_dir: Path, source: str, command: list[str],
                          started: float) -> Path:  # fmt: skip
    """The whole folder, staged and renamed into place."""
    from radar_ekf.reports.plots import picture as figures

    table = picture_table(result)
    steps = gospa_table(result)
    picture, truth = result.picture, result.truth
    with staged_directory(out_dir) as stage:
        table.to_csv(stage / "compare.csv", index=False)
        steps.to_csv(stage / "gospa.csv", index=False, float_format="%.7g")
        write_text_atomic(stage / "compare.md", picture_markdown(result, table, source))
        parts = {s.name: {p: s.gospa_sum[:, i] / s.runs for i, p in enumerate(PARTS) if i}
                 for s in result.trackers.values()}  # fmt: skip
        figures.gospa_figure(stage / "gospa.png", f"{picture.name}: GOSPA's parts over {result.runs} runs",
                             truth.t, parts, picture.compare.order)  # fmt: skip
        first = next(iter(result.trackers.values()))
        assert first.first_run is not None
        ids, status, positions = first.first_run
        figures.map_figure(stage / "map.png", f"{picture.name}, run 0: truths and {first.name}'s confirmed tracks",
                           truth.target_position, picture.target_names(), ids, status == CONFIRMED, positions,
                           truth.observer_position[0])  # fmt: skip
        figures.track_count_figure(stage / "tracks.png", f"{picture.name}: confirmed tracks over {result.runs} runs",
                                   truth.t, first.seen_sum / first.runs,
                                   {s.name: s.confirmed_sum / s.runs for s in result.trackers.values()})  # fmt: skip
        payload = picture_json(result, source, command, time.perf_counter() - started)
        write_text_atomic(stage / "compare.json", json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return out_dir


def summary_lines(result: PictureComparison, table: pd.DataFrame) -> list[str]:
    """What ``compare`` prints after a picture: a line per tracker."""
    lines = []
    for name in result.trackers:
        gospa = _value(table, name, "gospa", "all", "mean")
        false = _value(table, name, "false_tracks", "all", "per_hour")
        soon = np.mean([_value(table, name, "held_within_5_scans", t, "share") for t in result.picture.target_names()])
        lines.append(f"  {name:<18} mean GOSPA {gospa:8,.0f} m   targets held within 5 scans {soon:6.1%}   "
                     f"false tracks {false:.2f} an hour")  # fmt: skip
    return lines
