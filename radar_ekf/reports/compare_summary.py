"""compare.md: the comparison's tables in Markdown (convergence, RMSE by phase, consistency,
detection, cost, the detector trade-off)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from radar_ekf.experiments.compare import CompareResult
from radar_ekf.experiments.filter_choice import engine_for
from radar_ekf.experiments.scoring import figure
from radar_ekf.reports.by_draw import by_draw_lines
from radar_ekf.reports.common import fmt_num, fmt_pct, fmt_seconds, randomness_sentence
from radar_ekf.reports.compare_conclusion import conclusion
from radar_ekf.reports.compare_loss import track_loss_lines

PHASE_TITLES = {"before_maneuver": "before", "after_maneuver": "after"}


PARAMETER_ORDER = ("course", "speed", "elevation", "solution")


def _time_cell(table: pd.DataFrame, name: str, phase: str, parameter: str, quantity: str = "convergence_time") -> str:
    """'median [p10–p90]' with n.c. where a quantile falls on a run that never converged."""
    values = {
        stat: figure(table, name, quantity, phase, parameter, stat)
        for stat in ("median", "p10", "p90", "converged_fraction")
    }

    def t(v: float) -> str:
        return "n.c." if not math.isfinite(v) else fmt_seconds(v)

    cell = f"{t(values['median'])} [{t(values['p10'])}–{t(values['p90'])}]"
    if values["converged_fraction"] < 1.0:
        cell += f" ({100 * values['converged_fraction']:.0f} %)"
    return cell


def turn_start_drawn(result: CompareResult) -> bool:
    """Whether the runs' first turns start at different times (a drawn start): their times
    after the turn are then also given from each run's own turn start."""
    spans = next(iter(result.filters.values())).maneuver_spans
    starts = spans[:, 0, 0] if spans.shape[1] > 0 else np.zeros(0)
    starts = starts[np.isfinite(starts)]  # a run of a drawn flight may find no manoeuvre
    return bool(starts.size > 0 and starts.max() > starts.min())


def recorded_sentence(maneuvers: list[tuple[float, float]]) -> str:
    """A recorded flight's manoeuvres, found in its truth: how many, how long in all."""
    total = sum(end - start for start, end in maneuvers)
    return (f" The target is a recorded flight: {len(maneuvers)} manoeuvres found in its truth "
            f"(truth/maneuvers.py), {total:.0f} s in all, the first from {maneuvers[0][0]:g} s; "
            "'during' pools them all, 'after' is the time outside them from the first one on, and 'the turn' "
            "below means the first one. Its truth is what ADS-B reported, smoothed: errors below about 30 m "
            "in position are not meaningful against it (data/flights/README.md).")  # fmt: skip


def drawn_flights_sentence(result: CompareResult) -> str:
    """Recorded flights (or windows of one) drawn per run: each run's manoeuvres are its own."""
    spans = next(iter(result.filters.values())).maneuver_spans
    counts = np.isfinite(spans[:, :, 0]).sum(axis=1) if spans.size else np.zeros(result.runs)
    return (f" The targets are recorded flights, a window of one drawn per run: each run's manoeuvres are found "
            f"in its own truth (truth/maneuvers.py; {np.median(counts):g} per run on median, "
            f"{int(counts.min())} to {int(counts.max())}), 'during' pools them all and 'after' is the time "
            "outside them from each run's first one on. Its truth is what ADS-B reported, smoothed: errors below "
            "about 30 m in position are not meaningful against it (data/flights/README.md)."
            + randomness_sentence(result.scenario))  # fmt: skip


def turn_sentence(result: CompareResult) -> str:
    """When the turn happens: the scenario's, or the span of the runs' drawn turns."""
    if not result.maneuvers and result.scenario.is_recorded:
        return drawn_flights_sentence(result)
    if not result.maneuvers:
        return randomness_sentence(result.scenario)
    start, end = result.maneuvers[0]
    if result.scenario.is_recorded:
        return recorded_sentence(result.maneuvers)
    if not result.scenario.is_random:
        return f" The target's turn runs from {start:g} s to {end:.1f} s."
    if not turn_start_drawn(result):
        return f" The target's turn starts at {fmt_seconds(start)} s and has ended by {end:.1f} s in every run." + (
            randomness_sentence(result.scenario))  # fmt: skip
    latest = float(np.nanmax(next(iter(result.filters.values())).maneuver_spans[:, 0, 0]))
    return (f" Over these runs the first turn started between {fmt_seconds(start)} s and {fmt_seconds(latest)} s "
            f"and had ended by {end:.1f} s.{randomness_sentence(result.scenario)}")  # fmt: skip


def compare_markdown(
    result: CompareResult, table: pd.DataFrame, scenario_file: str, by_draw: pd.DataFrame | None = None
) -> str:
    sc = result.scenario
    names = list(result.filters)
    res = result.resolved
    turn = turn_sentence(result)
    drawn_start = turn_start_drawn(result)
    lines = [
        f"# Filter comparison: {sc.name}",
        "",
        f"{sc.description + '. ' if sc.description else ''}{result.runs} runs of `{scenario_file}` "
        f"(root seed {sc.seed}; run i from SeedSequence child i), and every filter below filtered the same "
        f"{result.runs} measurement sequences.{turn} Times are seconds from the start of the run"
        f"{' (after the turn: from its start, below)' if drawn_start else ''}; "
        "RMSE and ANEES start after each filter's first 20 estimates.",
        "",
        "## Filters",
        "",
        "| Filter | Configuration | Engine |",
        "|---|---|---|",
    ]
    for n in names:
        cell = res[n].describe().replace("|", r"\|")  # |v| <= ...: a pipe in a cell is escaped
        lines.append(f"| `{n}` | {cell} | {engine_for(res[n], result.engine)} |")
    phases = [
        p for p in ("before_maneuver", "after_maneuver") if any(k[0] == p for k in result.filters[names[0]].convergence)
    ]
    lines += [
        "",
        "## Convergence times (median [10th–90th percentile] over runs, s)",
        "",
        f"Tolerances: course {sc.convergence.course_tol_deg:g} deg, speed {sc.convergence.speed_tol_mps:g} m/s, "
        f"elevation {sc.convergence.elevation_tol_deg:g} deg; 'solution' = all three. n.c. = a run that never "
        "converged; (x %) = the share of runs that converged when not all did."
        + (
            " With the turn drawn, the times after it are from each run's own turn start (compare.csv: "
            "`convergence_time_from_turn_start`; `convergence_time` is from the run's start)."
            if drawn_start
            else ""
        ),
        "",
        "| Filter | " + " | ".join(f"{PHASE_TITLES[p]}: {q}" for p in phases for q in PARAMETER_ORDER) + " |",
        "|---|" + "---|" * (len(phases) * len(PARAMETER_ORDER)),
    ]

    def quantity(phase: str) -> str:
        return "convergence_time_from_turn_start" if drawn_start and phase == "after_maneuver" else "convergence_time"

    for n in names:
        cells = [_time_cell(table, n, p, q, quantity(p)) for p in phases for q in PARAMETER_ORDER]
        lines.append(f"| `{n}` | " + " | ".join(cells) + " |")
    phase_cols = [
        p for p in ("before", "during", "after") if math.isfinite(figure(table, names[0], "position_rmse", p))
    ]
    lines += [
        "",
        "## Accuracy and consistency",
        "",
        "RMSE pooled over runs and the steps of each phase (before the turn, during it, after it). Peak error: "
        "each run's largest position error from the turn's start on, median [90th percentile] over runs. ANEES: "
        "the share of steps at which the average NEES over runs lies inside its two-sided 95 % chi-square band.",
        "",
        "| Filter | "
        + " | ".join(f"position RMSE {p} (m)" for p in phase_cols)
        + " | "
        + " | ".join(f"velocity RMSE {p} (m/s)" for p in phase_cols)
        + (" | peak position error after turn start (m)" if result.maneuvering else "")
        + " | ANEES inside 95 % band |",
        "|---|" + "---|" * (2 * len(phase_cols) + (1 if result.maneuvering else 0) + 1),
    ]
    for n in names:
        cells = [fmt_num(figure(table, n, "position_rmse", p)) for p in phase_cols]
        cells += [fmt_num(figure(table, n, "velocity_rmse", p)) for p in phase_cols]
        if result.maneuvering:
            median = figure(table, n, "peak_position_error_after_turn_start", statistic="median")
            p90 = figure(table, n, "peak_position_error_after_turn_start", statistic="p90")
            cells.append(f"{fmt_num(median)} [{fmt_num(p90)}]")
        cells.append(fmt_pct(figure(table, n, "anees_inside_95", "all", statistic="fraction")))
        lines.append(f"| `{n}` | " + " | ".join(cells) + " |")
    lines += bound_lines(result, table, names, phase_cols)
    if by_draw is not None:
        lines += by_draw_lines(by_draw, names, sc.is_recorded)
    lines += [
        "",
        "## Manoeuvre decisions",
        "",
        "For the filters that act on a decision: the chi-square policies (statistic at or above its threshold) and "
        "the IMM (its manoeuvre model, the highest-noise CT model or else the highest-noise one, the more "
        "probable). Delay: from the first turn's start to the first flag "
        "at or after it, over the runs not already flagged when the turn started (a false alarm still up would read "
        "as 0 s); their share is in its own column. "
        "False-alarm rate: the flagged share of the decided steps before the turn, pooled over runs, beside the "
        "nominal alpha.",
        "",
        "| Filter | detection delay, median [10th–90th] (s) | runs flagged in the turn | already flagged at its "
        "start | false-alarm rate | nominal alpha |",
        "|---|---|---|---|---|---|",
    ]
    for n in names:
        if not res[n].decides:
            continue
        if result.maneuvering:
            d = {
                s: figure(table, n, "detection_delay", "turn_start", statistic=s)
                for s in ("median", "p10", "p90", "detected_fraction", "flagged_at_start_fraction")
            }

            def t(v: float) -> str:
                return "never" if not math.isfinite(v) else f"{v:g}"

            delay = f"{t(d['median'])} [{t(d['p10'])}–{t(d['p90'])}]"
            detected = fmt_pct(d["detected_fraction"])
            already = fmt_pct(d["flagged_at_start_fraction"])
        else:
            delay = detected = already = "–"
        nominal = "–" if res[n].imm is not None else f"{res[n].detector.alpha:g}"
        alarms = fmt_pct(figure(table, n, "false_alarm_rate", "before"))
        lines.append(f"| `{n}` | {delay} | {detected} | {already} | {alarms} | {nominal} |")
    lines += []
    lines += track_loss_lines(result, table, names)
    lines += [
        "",
        "## Cost",
        "",
        "CPU time of the filtering alone (all threads, compilation excluded) per run-step. The fast engine and the "
        "reference engine are different programs: compare costs within one engine.",
        "",
        "| Filter | engine | CPU per run-step (µs) | diverged runs |",
        "|---|---|---|---|",
    ]
    for n in names:
        lines.append(
            f"| `{n}` | {engine_for(res[n], result.engine)} | {fmt_num(figure(table, n, 'cpu_per_step', 'all'))} | "
            f"{int(figure(table, n, 'diverged_runs', 'all', statistic='count'))} |"
        )
    if result.tradeoff is not None and not result.tradeoff.empty:
        lines += tradeoff_lines(result.tradeoff)
    lines += ["", "## Conclusion", ""]
    lines += [f"- {sentence}" for sentence in conclusion(result, table)]
    lines += [
        "",
        "## Files",
        "",
        "- `compare.csv`: every figure above, one row each "
        "(filter, quantity, phase, parameter, statistic, value, unit)",
        "- `compare_steps.csv`: per filter and step, RMSE and ANEES with its band, and the bounds; "
        "`compare_rmse.png`, `compare_anees.png`",
        "- `bounds.csv`: the PCRLBs `cv` and `truth`"
        + (" and `clutter`" if result.scenario.radar.clutter is not None else "")
        + " per step"
        + (" (each run's own, pooled over the runs as the RMSE is)" if result.scenario.is_random else ""),
        "- `detection_delays.csv`: per deciding filter and run, the detection delay",
        "- `run_errors.csv`: per filter, run and phase, the run's own position and velocity RMSE",
    ]
    if result.scenario.is_random:
        lines.append("- `draws.csv`: each run's drawn values, one column per field (its dotted path)")
        lines.append("- `by_draw.csv`, `by_draw.png`: the RMSEs of the runs grouped by what they drew")
    has_imm = any(r.imm is not None for r in res.values())
    decides = result.maneuvering and any(r.decides for r in res.values())
    if has_imm:
        lines.append("- `imm_modes.csv`, `imm_modes.png`: the IMM mode probabilities over runs")
    if decides:
        lines.append("- `detection_delay.png`: the detection delays' distributions")
    if result.tradeoff is not None and not result.tradeoff.empty:
        lines.append("- `tradeoff.csv`, `tradeoff.png`: the detector trade-off")
    lines.append("- `track_loss.png`: the share of runs lost by each time (`lost_share` in `compare_steps.csv`)")
    lines += ["- `compare.json`: the command, the resolved filters, library versions and timings", ""]
    return "\n".join(lines)


def bound_lines(result: CompareResult, table: pd.DataFrame, names: list[str], phases: list[str]) -> list[str]:
    """RMSE over the ``truth`` PCRLB by phase (compare.csv's ``*_rmse_over_bound``), below the
    bound itself pooled the same way; nothing without a bound."""
    if result.bound("truth") is None or not phases:
        return []
    lines = [
        "",
        "## Against the bound",
        "",
        "RMSE over the posterior Cramér-Rao lower bound of the target as it is simulated (`truth` in bounds.csv, "
        + ("each run's own, along its own turn from its own start" if result.scenario.is_random
           else "from run 0's start")
        + "), both pooled over the runs and steps of each phase. "
        + ("The bound takes a manoeuvre as noise of known timing and size whose sense is drawn anew at each step "
           "(its best-fitting Gaussian), so a tracker that models the turn could come below it during and just "
           "after one (docs/model.md, \"Bounds\"). " if result.maneuvering else "")
        + "bounds.csv also holds `cv`, the bound of a target that moved with the scenario's "
        "`filter.sigma_w_mps2` as the CV model assumes.",
        "",
        "| Filter | " + " | ".join(f"position / bound {p}" for p in phases) + " | "
        + " | ".join(f"velocity / bound {p}" for p in phases) + " |",
        "|---|" + "---|" * (2 * len(phases)),
    ]  # fmt: skip
    first = names[0]
    bound_cells = [
        fmt_num(figure(table, first, "position_rmse", p) / figure(table, first, "position_rmse_over_bound", p, "truth"))
        + " m"
        for p in phases
    ]
    bound_cells += [
        fmt_num(figure(table, first, "velocity_rmse", p) / figure(table, first, "velocity_rmse_over_bound", p, "truth"))
        + " m/s"
        for p in phases
    ]
    lines.append("| the bound | " + " | ".join(bound_cells) + " |")
    for n in names:
        ratios = ("position_rmse_over_bound", "velocity_rmse_over_bound")
        cells = [f"{figure(table, n, q, p, 'truth'):.2f}" for q in ratios for p in phases]
        lines.append(f"| `{n}` | " + " | ".join(cells) + " |")
    return lines


def tradeoff_lines(tradeoff: pd.DataFrame) -> list[str]:
    """The trade-off as a table: median delay and measured false-alarm rate per detector and alpha."""
    alphas = sorted(tradeoff["alpha"].unique())
    lines = [
        "",
        "## Detector trade-off",
        "",
        "Each detector on the same runs with Q left unchanged: median detection delay (s) / measured false-alarm "
        "rate, for each alpha (tradeoff.png draws the mean delays with their standard errors).",
        "",
        "| Detector | " + " | ".join(f"alpha {a:g}" for a in alphas) + " |",
        "|---|" + "---|" * len(alphas),
    ]
    for (detector, window, rho), rows in tradeoff.groupby(["detector", "window", "rho"], dropna=False, sort=False):
        label = f"window L = {window}" if detector == "chi2_window" else f"fading memory rho = {rho:g}"
        by_alpha: dict[float, dict[Any, Any]] = {float(r["alpha"]): r for r in rows.to_dict("records")}
        cells = []
        for a in alphas:
            row = by_alpha.get(float(a))
            if row is None:
                cells.append("–")
                continue
            median = float(row["delay_median_s"]) if row["delay_median_s"] is not None else math.nan
            delay = "never" if not math.isfinite(median) else fmt_seconds(median)
            cells.append(f"{delay} / {fmt_pct(float(row['false_alarm_rate']))}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines
