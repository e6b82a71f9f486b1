"""The figures of merit of a comparison (:func:`compare_table`), per filter: convergence
times (Table 2 quantities over runs), position and velocity RMSE before, during and after the
manoeuvre and their ratios to the ``truth`` PCRLB (bounds.py), the peak position error once
the turn has started, the share of steps whose ANEES lies inside its 95 % band, detection
delay and false-alarm rate (filters that act on a manoeuvre decision: the chi-square policies
and the IMM, whose decision is "the manoeuvre model is the more probable"), and CPU time per
run-step."""

from __future__ import annotations

import math
import typing

import numpy as np
import pandas as pd

from radar_ekf.evaluation.metrics import detection_delays, time_quantiles
from radar_ekf.evaluation.phases import PHASE_NAMES, settled_steps
from radar_ekf.experiments.compare import CompareResult
from radar_ekf.experiments.monte_carlo import FilterSummary
from radar_ekf.filters.base import FAILED_ENVELOPE
from radar_ekf.geometry import FloatArray
from radar_ekf.stats import finite_mean


def filter_figures(result: CompareResult, name: str) -> list[dict[str, typing.Any]]:
    """The long-format rows of one filter (see :func:`compare_table`)."""
    fb = result.filters[name]
    resolved = result.resolved[name]
    t = result.t
    rows: list[dict[str, typing.Any]] = []

    def add(quantity: str, phase: str, parameter: str, statistic: str, value: float | None, unit: str) -> None:
        rows.append(
            {
                "filter": name,
                "kind": resolved.kind,
                "q_policy": resolved.q_policy,
                "quantity": quantity,
                "phase": phase,
                "parameter": parameter,
                "statistic": statistic,
                "value": float("nan") if value is None else float(value),
                "unit": unit,
            }
        )

    for (phase, parameter), values in fb.convergence.items():
        # after the turn, also from each run's own turn start (a drawn start would dominate the spread)
        from_start = phase == "after_maneuver" and fb.maneuver_spans.shape[1] > 0
        for quantity, shift in (("convergence_time", 0.0), ("convergence_time_from_turn_start", 1.0)):
            if quantity != "convergence_time" and not from_start:
                continue
            q = time_quantiles(values - shift * fb.maneuver_spans[:, 0, 0] if shift else values)
            for stat in ("median", "p10", "p90"):
                add(quantity, phase, parameter, stat, q[f"{stat}_s"], "s")
            add(quantity, phase, parameter, "converged_fraction", q["converged_fraction"], "fraction")
    phases = fb.phases
    for phase in PHASE_NAMES:
        if phases.in_phase[phase].any():
            add("position_rmse", phase, "", "value", phases.pooled_rmse(phase, "position"), "m")
            add("velocity_rmse", phase, "", "value", phases.pooled_rmse(phase, "velocity"), "m/s")
            for bound in phases.bound_names:
                if result.bound(bound) is None:
                    continue
                # RMSE over the bound pooled the same way (runs x steps of the phase), over
                # the cells the bound covers (run 0's from its t0, or each run's own from its own)
                for quantity in ("position", "velocity"):
                    ratio = phases.over_bound(phase, bound, quantity)
                    if not np.isnan(ratio):
                        add(f"{quantity}_rmse_over_bound", phase, bound, "value", ratio, "ratio")
    add_track_loss(add, t, fb)  # in every scenario (track_loss.py; diverged runs: envelope.py)
    if result.maneuvering:
        # Each run's largest position error from the turn's start on (a run that failed before
        # has none and is left out: it is counted among the diverged runs).
        peak = fb.peak_position_error_m[np.isfinite(fb.peak_position_error_m)]
        for stat, p in (("median", 50), ("p90", 90)):
            value = float(np.percentile(peak, p)) if peak.size else None
            add("peak_position_error_after_turn_start", "after_start", "", stat, value, "m")
    settled = settled_steps(t, fb.t0)
    steps = fb.steps
    anees, low, high = steps["anees"][settled], steps["anees_low"][settled], steps["anees_high"][settled]
    ok = np.isfinite(anees)
    inside = float(np.mean((anees[ok] >= low[ok]) & (anees[ok] <= high[ok]))) if ok.any() else float("nan")
    add("anees_inside_95", "all", "", "fraction", inside, "fraction")
    for phase in PHASE_NAMES:  # where the ANEES lies against its band, phase by phase (steps wholly in it)
        mask = phases.whole_steps(phase, fb.sums.runs)
        a, lo, hi = steps["anees"][mask], steps["anees_low"][mask], steps["anees_high"][mask]
        good = np.isfinite(a)
        if good.any():
            a, lo, hi = a[good], lo[good], hi[good]
            for side, share in (("below", a < lo), ("inside", (a >= lo) & (a <= hi)), ("above", a > hi)):
                add("anees_band", phase, "", side, float(np.mean(share)), "fraction")
    add("anees_mean", "all", "", "value", finite_mean(anees), "")
    if resolved.decides and result.maneuvering:
        delays, already = detection_delays(fb.detector)
        q = time_quantiles(delays)
        for stat in ("median", "p10", "p90"):
            add("detection_delay", "turn_start", "", stat, q[f"{stat}_s"], "s")
        add("detection_delay", "turn_start", "", "detected_fraction", q["converged_fraction"], "fraction")
        add("detection_delay", "turn_start", "", "flagged_at_start_fraction", already, "fraction")
    if resolved.decides:
        rate = fb.detector.pooled_false_alarm_rate()
        add("false_alarm_rate", "before", "", "value", None if np.isnan(rate) else rate, "per step")
    filtered_steps = int(fb.sums.runs.sum())
    cpu = result.cpu_seconds[name]
    add("cpu_per_step", "all", "", "value", 1e6 * cpu / filtered_steps if filtered_steps else None, "us")
    add("diverged_runs", "all", "", "count", int(fb.diverged.sum()), "runs")
    return rows


def add_track_loss(add: typing.Callable[..., None], t: FloatArray, fb: FilterSummary) -> None:
    """The share of runs whose track is lost (track_loss.py), when (p10, median, p90 of the loss
    times of the lost runs) and the phase RMSEs over the runs never lost."""
    lost = fb.lost_at >= 0
    add("track_lost", "all", "", "fraction", float(lost.mean()) if lost.size else None, "fraction")
    add("envelope_exits", "all", "", "count", int(np.sum(fb.failed_reason == FAILED_ENVELOPE)), "runs")
    add("track_lost_regained", "all", "", "fraction", float(fb.regained.mean()) if lost.size else None, "fraction")
    times = t[fb.lost_at[lost]]
    for stat, p in (("p10", 10), ("median", 50), ("p90", 90)):
        add("track_loss_time", "all", "", stat, float(np.percentile(times, p)) if times.size else None, "s")
    held = fb.run_phases[~lost]
    phases = fb.phases
    for j, phase in enumerate(PHASE_NAMES):
        steps = held[:, j, 2].sum()
        if not phases.in_phase[phase].any():
            continue
        for column, quantity, unit in ((0, "position", "m"), (1, "velocity", "m/s")):
            value = math.sqrt(held[:, j, column].sum() / steps) if steps else None  # None: every run lost
            add(f"{quantity}_rmse_held", phase, "", "value", value, unit)
            # over each bound pooled over the phase's cells of every run: a fixed target's bound is
            # every run's, so this is the held runs' own; for a drawn target, an approximation
            for bound in phases.bound_names:
                ratio = phases.over_bound(phase, bound, quantity)
                rmse = phases.pooled_rmse(phase, quantity)
                if value is not None and ratio > 0.0 and rmse > 0.0:
                    add(f"{quantity}_rmse_held_over_bound", phase, bound, "value", value / (rmse / ratio), "ratio")


def compare_table(result: CompareResult) -> pd.DataFrame:
    """Every figure of every filter, one row each: ``filter, kind, q_policy, quantity, phase,
    parameter, statistic, value, unit`` (tidy: filter and pivot with pandas)."""
    rows = [row for name in result.filters for row in filter_figures(result, name)]
    return pd.DataFrame(rows)


def figure(
    table: pd.DataFrame, name: str, quantity: str, phase: str = "", parameter: str = "", statistic: str = "value"
) -> float:
    """One value of :func:`compare_table` (NaN if the filter has no such figure)."""
    sel = table[
        (table["filter"] == name)
        & (table["quantity"] == quantity)
        & (table["statistic"] == statistic)
        & ((table["phase"] == phase) if phase else True)
        & ((table["parameter"] == parameter) if parameter else True)
    ]
    return float(sel["value"].iloc[0]) if len(sel) else float("nan")
