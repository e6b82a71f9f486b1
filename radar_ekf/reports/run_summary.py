"""summary.md of ``radar-ekf run``: the paper's Table 2 beside ours, and sentences that explain
the differences from this run's own numbers (initialisation, the turn, the detector,
consistency)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from radar_ekf.evaluation.metrics import PARAMETERS, PHASES, UNITS, mean_chi2_band
from radar_ekf.experiments.single import ADAPTIVE, FIXED, FilterRun, RunResult, tolerances_of
from radar_ekf.filters.models import DIM_Z
from radar_ekf.reports.common import FILTER_LABELS, PHASE_LABELS, fmt_drawn, randomness_sentence
from radar_ekf.stats import finite_max


def _fmt_time(value: float | None, end: float) -> str:
    return f"not converged by {end:g} s" if value is None else f"{value:g}"


def _fmt_seconds(value: float | None, end: float) -> str:
    return f"not converged by {end:g} s" if value is None else f"{value:g} s"


def _large_difference(ours: float | None, paper: float | None) -> bool:
    if paper is None or ours is None:
        return paper is not None or ours is not None
    return abs(ours - paper) > max(10.0, 0.2 * paper)


def _peak_error(run: FilterRun, parameter: str, mask: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    err = np.abs(run.errors[parameter])
    err = np.where(mask, err, -np.inf)
    k = int(np.argmax(err))
    return float(err[k]), float(t[k])


def _closest_approach(result: RunResult) -> tuple[float, float]:
    distance = np.linalg.norm(result.sim.relative_position, axis=1)
    k = int(np.argmin(distance))
    return float(distance[k]), float(result.sim.t[k])


def _explain(
    result: RunResult,
    run: FilterRun,
    phase: str,
    parameter: str,
    ours: float | None,
    paper: float | None,
    tolerance: float,
) -> tuple[str, str]:
    """What differs (``fact``) and its likely cause (``cause``), read off the run's data."""
    sc = result.scenario
    t = result.sim.t
    end = float(t[-1])
    unit = UNITS[parameter]
    start = result.sim.maneuvers[0][0] if result.sim.maneuvers else np.inf
    mask = run.track.estimated & ((t < start) if phase == "before_maneuver" else (t >= start))
    peak, at = _peak_error(run, parameter, mask, t)
    fact = f"{parameter}: {_fmt_seconds(ours, end)} against the paper's {_fmt_seconds(paper, end)}"
    if phase == "before_maneuver":
        if ours is not None and (paper is None or ours < paper):
            if sc.filter.init.method == "two_point":
                distance, when = _closest_approach(result)
                return fact, (
                    "two-point differencing starts the filter from the first two measurements, taken as the "
                    f"target closes (closest sampled range {distance / 1000:.2f} km at t = {when:g} s) where its "
                    "position is measured best; the paper's group starts from an assumed speed and course "
                    "(MODEL.md, Initialisation; try `--set filter.init.method=assumed`)"
                )
            return fact, "the assumed initial velocity and P0 are ours; the paper states neither"
        return fact, (
            f"the error peaks at {peak:.3g} {unit} (t = {at:g} s) and decays at a rate set by sigma_w = "
            f"{sc.filter.sigma_w_mps2:g} m/s^2 and the initialisation, which the paper does not state"
        )
    if paper is not None and paper < start:
        if peak <= tolerance:
            return fact, (
                f"the paper repeats its pre-manoeuvre time for a parameter the turn leaves within tolerance; so do "
                f"we (peak error {peak:.3g} {unit} after the turn starts), but MODEL.md dates that case at the "
                f"turn's start, {start:g} s"
            )
        return fact, (
            f"the paper repeats its pre-manoeuvre time, treating {parameter} as unaffected by the turn; here "
            f"the error leaves the band during the turn (peak {peak:.3g} {unit} at t = {at:g} s) and MODEL.md "
            "counts the time again from the turn's start"
        )
    if ours is None:
        return fact, (
            f"the turn leaves a lag (peak error {peak:.3g} {unit} at t = {at:g} s) that decays too slowly with "
            f"sigma_w = {sc.filter.sigma_w_mps2:g} m/s^2; a larger sigma_w or Q factor speeds recovery at the cost "
            "of noisier estimates"
        )
    return fact, (
        f"the turn leaves a lag (peak error {peak:.3g} {unit} at t = {at:g} s) whose decay is set by sigma_w = "
        f"{sc.filter.sigma_w_mps2:g} m/s^2 and the Q factor {sc.detector.q_factor:g}, neither of which the paper "
        "states for its run"
    )


def _group_differences(found: list[tuple[str, str, str]]) -> list[str]:
    """One bullet per phase and cause, listing the parameters it explains."""
    grouped: dict[tuple[str, str], list[str]] = {}
    for phase, fact, cause in found:
        grouped.setdefault((phase, cause), []).append(fact)
    return [
        f"- {PHASE_LABELS[phase]}, {'; '.join(facts)}. Likely cause: {cause}."
        for (phase, cause), facts in grouped.items()
    ]


def _nis_line(run: FilterRun, mask: np.ndarray, what: str) -> str:
    values = run.track.nis[mask & np.isfinite(run.track.nis)]
    if values.size == 0:
        return f"| {FILTER_LABELS.get(run.name, run.name)} | {what} | - | - | - |"
    low, high = mean_chi2_band(DIM_Z, values.size, 0.95)
    mean = float(values.mean())
    verdict = "inside" if low <= mean <= high else ("above" if mean > high else "below")
    return (
        f"| {FILTER_LABELS.get(run.name, run.name)} | {what} | {values.size} | {mean:.3f} | "
        f"[{low:.3f}, {high:.3f}] ({verdict}) |"
    )


def summary_markdown(result: RunResult, convergence: pd.DataFrame) -> str:
    sc = result.scenario
    sim = result.sim
    runs = list(result.filters.values())
    end = float(sim.t[-1])
    det = sc.detector
    first = next(iter(result.filters.values())).setup
    init_text = {
        "two_point": "two-point differencing (filter starts at the 2nd measurement)",
        "assumed": "assumed speed and course",
    }[sc.filter.init.method]
    lines = [
        f"# {sc.name}: {sc.description or 'scenario'}",
        "",
        f"One seeded run (root seed {sc.seed}, run 0) of {sim.t.size} measurements every {sc.radar.dt_s:g} s "
        f"over {end:g} s. Filter: EKF ({result.engine} engine), sigma_w = {sc.filter.sigma_w_mps2:g} m/s^2, "
        f"initialisation by {init_text}, t0 = {first.t0:g} s. Detector: window L = {det.window}, "
        f"alpha = {det.alpha:g}, threshold c = chi2.ppf(1 - alpha, {DIM_Z * det.window}) = "
        f"{first.detector.threshold:.2f}, Q factor {det.q_factor:g}.",
        "",
    ]
    if sim.maneuvers:
        spans = ", ".join(f"{s:g} s to {e:.1f} s" if s.is_integer() else f"{s:.1f} s to {e:.1f} s"
                          for s, e in sim.maneuvers)  # fmt: skip
        lines += [f"Target manoeuvre (turn): {spans}.", ""]
    if sc.is_random:
        lines += [f"{randomness_sentence(sc).strip()} This run drew {fmt_drawn(sim.drawn)}.", ""]
    for run in runs:
        if run.track.failed_at >= 0:
            lines += [f"**The {FILTER_LABELS.get(run.name, run.name)} filter failed at t = "
                      f"{sim.t[run.track.failed_at]:g} s ({run.track.failure})**; its rows after that are empty "
                      "and its times count as not converged.", ""]  # fmt: skip
    tol = {
        "course": f"{sc.convergence.course_tol_deg:g} deg",
        "speed": f"{sc.convergence.speed_tol_mps:g} m/s",
        "elevation": f"{sc.convergence.elevation_tol_deg:g} deg",
        "solution": "all of the above",
    }
    lines += [
        "## Convergence time, seconds from the start of the run (the paper's Table 2)",
        "",
        "A parameter has converged at the time from which its error stays within tolerance to the "
        'end of the phase; "solution" is the latest of course, speed and elevation (MODEL.md).',
        "",
    ]
    header = "| Phase | Parameter | Tolerance |"
    rule = "|---|---|---|"
    if sc.reference is not None:
        header += " Paper |"
        rule += "---:|"
    for run in runs:
        header += f" {FILTER_LABELS.get(run.name, run.name)} |"
        rule += "---:|"
    lines += [header, rule]
    differences: list[tuple[str, str, str]] = []
    tolerances = tolerances_of(sc)
    for phase in PHASES:
        part = convergence[convergence["phase"] == phase]
        if part.empty:
            continue
        for parameter in (*PARAMETERS, "solution"):
            row = f"| {PHASE_LABELS[phase]} | {parameter} | {tol[parameter]} |"
            paper = None
            if sc.reference is not None:
                paper = getattr(getattr(sc.reference, phase), f"{parameter}_s")
                row += f" {_fmt_time(paper, end) if paper is not None else '-'} |"
            for run in runs:
                value = part[(part["filter"] == run.name) & (part["parameter"] == parameter)]["converged_at_s"]
                ours = None if value.empty or pd.isna(value.iloc[0]) else float(value.iloc[0])
                row += f" {_fmt_time(ours, end)} |"
                if (
                    run is runs[0]
                    and sc.reference is not None
                    and parameter != "solution"
                    and _large_difference(ours, paper)
                ):
                    differences.append(
                        (phase, *_explain(result, run, phase, parameter, ours, paper, tolerances[parameter]))
                    )
            lines.append(row)
    lines.append("")
    if differences:
        lines += [
            f"### Where the {FILTER_LABELS.get(runs[0].name, runs[0].name)} filter differs from the paper "
            "by more than 10 s and 20 %",
            "",
            *_group_differences(differences),
            "",
        ]
    if len(runs) > 1:
        lines += _adaptive_vs_fixed(result, convergence, end)
    lines += _detector_section(result)
    lines += _consistency_section(result)
    lines += [
        "## Files",
        "",
        "- `track.csv`: per-step truth, measurements, estimates, covariances, NIS, detector"
        + (", `track_fixed_q.csv`: the same for fixed Q" if len(runs) > 1 else ""),
        "- `convergence.csv`: the table above in machine form; `run.json`: versions, command, "
        "resolved scenario and the numeric filter setup",
        "- `trajectory.png`, `speed.png`, `course.png`, `elevation.png`, `errors.png`, `detector.png`",
        "",
    ]
    return "\n".join(lines)


def _adaptive_vs_fixed(result: RunResult, convergence: pd.DataFrame, end: float) -> list[str]:
    after = convergence[(convergence["phase"] == "after_maneuver") & (convergence["parameter"] == "solution")]
    values = {
        r["filter"]: (None if pd.isna(r["converged_at_s"]) else float(r["converged_at_s"])) for _, r in after.iterrows()
    }
    if ADAPTIVE not in values or FIXED not in values:
        return []
    a, f = values[ADAPTIVE], values[FIXED]
    if a is None and f is None:
        verdict = "neither filter's solution converged after the turn within the run"
    elif f is None:
        verdict = f"adaptive Q converged after the turn at {a:g} s; fixed Q did not by {end:g} s"
    elif a is None:
        verdict = f"fixed Q converged after the turn at {f:g} s; adaptive Q did not by {end:g} s"
    else:
        verdict = f"after the turn the solution converged at {a:g} s with adaptive Q and {f:g} s with fixed Q"
    peaks = []
    start = result.sim.maneuvers[0][0] if result.sim.maneuvers else np.inf
    mask = result.sim.t >= start
    for name in (ADAPTIVE, FIXED):
        run = result.filters[name]
        err = np.linalg.norm(run.track.x[:, 3:] - result.sim.filter_truth[:, 3:], axis=1)
        peaks.append(f"{FILTER_LABELS[name]} {finite_max(np.where(mask, err, np.nan)):.0f} m")
    return [
        "## Adaptive Q against fixed Q (same measurements)",
        "",
        f"{verdict[0].upper()}{verdict[1:]}. Peak position error after the turn starts: {', '.join(peaks)}.",
        "",
    ]


def _detector_section(result: RunResult) -> list[str]:
    det = result.scenario.detector
    runs = list(result.filters.values())
    head = "| Detector | " + " | ".join(FILTER_LABELS.get(r.name, r.name) for r in runs) + " |"
    lines = [
        "## Manoeuvre detector",
        "",
        "Fixed Q computes the same window statistic but never acts on it, so its flags show what "
        "the detector would say about a filter left untuned.",
        "",
        head,
        "|---|" + "---:|" * len(runs),
    ]

    def cells(fn: Any) -> str:
        return " | ".join(fn(r) for r in runs)

    def pct(x: float) -> str:
        return "-" if math.isnan(x) else f"{100 * x:.1f} %"

    lines.append(
        f"| False-alarm rate before the manoeuvre (alpha = {100 * det.alpha:g} %) | "
        + cells(
            lambda r: (
                f"{pct(r.detector.false_alarm_rate)} of {r.detector.decided_before} steps "
                f"({r.detector.false_alarm_episodes} episode{'s' if r.detector.false_alarm_episodes != 1 else ''})"
            )
        )
        + " |"
    )
    if result.sim.maneuvers:
        lines.append("| Detection rate during the turn | " + cells(lambda r: pct(r.detector.detection_rate)) + " |")
        lines.append(
            "| First flag after the turn starts | "
            + cells(
                lambda r: (
                    "never"
                    if r.detector.detection_delay_s is None
                    else f"+{r.detector.detection_delay_s:g} s"
                    + (" (a false alarm was already up)" if r.detector.flagged_at_start else "")
                )
            )
            + " |"
        )
        lines.append(
            "| Steps flagged after the turn ends | " + cells(lambda r: pct(r.detector.after_turn_flag_rate)) + " |"
        )
    lines += [
        "",
        "Successive window sums share L - 1 terms, so flags come in runs and the false-alarm "
        "rate of one run scatters far more than a binomial count of independent steps would.",
        "",
    ]
    return lines


def _consistency_section(result: RunResult) -> list[str]:
    t = result.sim.t
    start = result.sim.maneuvers[0][0] if result.sim.maneuvers else np.inf
    lines = [
        "## Consistency: time-averaged NIS against its chi-square band",
        "",
        "For a consistent filter the mean of N NIS values lies in "
        "[chi2.ppf(0.025, 3N)/N, chi2.ppf(0.975, 3N)/N] with 95 % probability (Bar-Shalom et al. 2001, "
        "sec. 5.4.2). The band assumes independent innovations, which a consistent filter's are.",
        "",
        "| Filter | Interval | N | Mean NIS | 95 % band |",
        "|---|---|---:|---:|---|",
    ]
    for run in result.filters.values():
        lines.append(_nis_line(run, t < start, "before the manoeuvre"))
        lines.append(_nis_line(run, np.ones_like(t, dtype=bool), "whole run"))
    lines.append("")
    return lines
