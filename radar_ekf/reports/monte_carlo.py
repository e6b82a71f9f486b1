"""Monte Carlo outputs of ``radar-ekf run --runs N``: runs.csv, consistency.csv,
mc_summary.md and the distribution plots, written beside the single-run files of run 0."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from radar_ekf.evaluation.metrics import PARAMETERS, PHASES
from radar_ekf.experiments.monte_carlo import FilterSummary, MonteCarloResult
from radar_ekf.files.atomic import write_text_atomic
from radar_ekf.reports.common import FILTER_LABELS, PHASE_LABELS, draws_frame, randomness_sentence

SETTLE_STEPS = 20  # consistency shares are counted after the first 20 estimates (initial transient)


def runs_blocks(mc: MonteCarloResult) -> Iterator[pd.DataFrame]:
    """runs.csv block by block: one block of N rows per filter x phase x parameter
    (``converged_at_s`` empty = not converged)."""
    runs = np.arange(mc.runs)
    key_text = np.array([" ".join(str(k) for k in (*mc.prefix, i)) for i in runs], dtype=object)
    drawn = draws_frame(mc.scenario, mc.runs, mc.prefix).drop(columns="run") if mc.scenario.is_random else None
    for fb in mc.filters.values():
        diverged = fb.diverged
        failed_at_s = np.where(diverged, mc.t[np.maximum(fb.failed_at, 0)], np.nan)
        reasons = [name or None for name in fb.failure_names()]
        for (phase, parameter), values in fb.convergence.items():
            block = pd.DataFrame(
                {
                    "run": runs,
                    "seed_entropy": mc.scenario.seed,
                    "spawn_key": key_text,
                    "filter": fb.name,
                    "phase": phase,
                    "parameter": parameter,
                    "converged_at_s": values,
                    "diverged": diverged,
                    "diverged_at_s": failed_at_s,
                    "diverged_reason": reasons,
                }
            )
            # one column per drawn field, named by its dotted path (a random scenario)
            yield block if drawn is None else pd.concat([block, drawn], axis=1)


def runs_table(mc: MonteCarloResult) -> pd.DataFrame:
    """One row per run x filter x phase x parameter (runs.csv)."""
    return pd.concat(list(runs_blocks(mc)), ignore_index=True)


def convergence_frame(mc: MonteCarloResult) -> pd.DataFrame:
    """What the convergence histogram draws: ``run, filter, phase, parameter, converged_at_s,
    diverged`` (runs.csv without its text columns: a third of its memory at 100 000 runs)."""
    frames = []
    for fb in mc.filters.values():
        for (phase, parameter), values in fb.convergence.items():
            columns = {"run": np.arange(mc.runs, dtype=np.int32), "filter": fb.name, "phase": phase,
                       "parameter": parameter, "converged_at_s": values, "diverged": fb.diverged}  # fmt: skip
            frames.append(pd.DataFrame(columns))
    return pd.concat(frames, ignore_index=True)


def consistency_table(mc: MonteCarloResult) -> pd.DataFrame:
    """Per filter and step: RMSEs, ANEES and ANIS with their 95 % bounds, detector flag rate."""
    frames = []
    for fb in mc.filters.values():
        frame = pd.DataFrame({"filter": fb.name, "t": mc.t, **fb.steps})
        frame["runs"] = frame["runs"].astype(int)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def quantiles(values: np.ndarray) -> tuple[float, float, float, float]:
    """Median, 10th and 90th percentiles and the fraction converged, with "not converged"
    ranked above every time (so a median of inf means fewer than half converged). Empirical
    quantiles of the inverted CDF: always a time some run actually had, never interpolated."""
    ranked = np.where(np.isnan(values), np.inf, values)
    p10, p50, p90 = np.quantile(ranked, [0.1, 0.5, 0.9], method="inverted_cdf")
    return float(p50), float(p10), float(p90), float(np.mean(np.isfinite(values)))


def _fmt(x: float) -> str:
    return "n.c." if math.isinf(x) else f"{x:g}"


def _cell(values: np.ndarray) -> str:
    median, p10, p90, share = quantiles(values)
    return f"{_fmt(median)} [{_fmt(p10)}, {_fmt(p90)}] {100 * share:.0f} %"


def _band_shares(fb: FilterSummary, label: str, mask: np.ndarray) -> str:
    """Shares of the masked steps whose average lies below, inside and above its 95 % band:
    below = the filter's P is larger than its errors (pessimistic), above = optimistic."""
    steps = fb.steps
    value, low, high = steps[label][mask], steps[f"{label}_low"][mask], steps[f"{label}_high"][mask]
    ok = np.isfinite(value)
    if not ok.any():
        return "-"
    value, low, high = value[ok], low[ok], high[ok]
    shares = [np.mean(value < low), np.mean((value >= low) & (value <= high)), np.mean(value > high)]
    return " / ".join(f"{100 * x:.0f} %" for x in shares)


def mc_summary_markdown(mc: MonteCarloResult) -> str:
    sc = mc.scenario
    t = mc.t
    runs = mc.runs
    filters = list(mc.filters.values())
    end = float(t[-1])
    lines = [
        f"# {sc.name}: Monte Carlo over {runs} runs",
        "",
        f"{runs} seeded runs (root seed {sc.seed}; run i uses `SeedSequence({sc.seed}).spawn(N)[i]`), "
        f"{t.size} measurements over {end:g} s each, engine `{mc.engine}` "
        f"({mc.filter_seconds:.2f} s of filtering for {len(filters)} filter(s)). sigma_w = "
        f"{sc.filter.sigma_w_mps2:g} m/s^2, initialisation `{sc.filter.init.method}`, detector L = "
        f"{sc.detector.window}, alpha = {sc.detector.alpha:g}, Q factor {sc.detector.q_factor:g}."
        + randomness_sentence(sc),
        "",
        "## Convergence time, seconds from the start of the run (the paper's Table 2)",
        "",
        "Each cell: median [10th, 90th percentile] and the share of runs converged by the end of the "
        'phase. "n.c." = not converged: non-converged runs rank above every time, so a percentile '
        "that falls on them reads n.c.",
        "",
    ]
    header = "| Phase | Parameter |" + (" Paper |" if sc.reference else "")
    header += "".join(f" {FILTER_LABELS.get(fb.name, fb.name)} |" for fb in filters)
    lines += [header, "|---|---|" + ("---:|" if sc.reference else "") + "---:|" * len(filters)]
    for phase in PHASES:
        for parameter in (*PARAMETERS, "solution"):
            if (phase, parameter) not in filters[0].convergence:
                continue
            row = f"| {PHASE_LABELS[phase]} | {parameter} |"
            if sc.reference is not None:
                paper = getattr(getattr(sc.reference, phase), f"{parameter}_s")
                row += f" {'-' if paper is None else f'{paper:g}'} |"
            row += "".join(f" {_cell(fb.convergence[(phase, parameter)])} |" for fb in filters)
            lines.append(row)
    lines.append("")
    start = mc.maneuvers[0][0] if mc.maneuvers else np.inf
    started = t > filters[0].t0
    index = np.cumsum(started)
    settled = started & (index > SETTLE_STEPS)
    before = settled & (t < start)
    lines += [
        "## Consistency and detector over the runs",
        "",
        f"ANEES and ANIS at each step against their two-sided 95 % chi-square bounds for {runs} runs "
        f"(Bar-Shalom et al. 2001, sec. 5.4.2), counted after the first {SETTLE_STEPS} estimates. A "
        "consistent filter is inside on about 95 % of steps; below the band its covariance is larger than "
        "its errors (pessimistic: Q larger than the truth's process noise), above it is smaller "
        "(optimistic: a manoeuvre the model does not follow).",
        "",
        "| | " + " | ".join(FILTER_LABELS.get(fb.name, fb.name) for fb in filters) + " |",
        "|---|" + "---:|" * len(filters),
    ]

    def stat_row(label: str, fn: Any) -> str:
        return f"| {label} | " + " | ".join(fn(fb) for fb in filters) + " |"

    def pct(x: float) -> str:
        return "-" if math.isnan(x) else f"{100 * x:.1f} %"

    for label, name in (("anees", "ANEES"), ("anis", "ANIS")):
        for where, mask in (("before the manoeuvre", before), ("whole run", settled)):
            lines.append(
                stat_row(
                    f"{name} below / inside / above its band, {where}",
                    lambda fb, label=label, mask=mask: _band_shares(fb, label, mask),
                )
            )
    lines.append(
        stat_row(
            f"False-alarm rate before the manoeuvre (alpha = {sc.detector.alpha:g})",
            lambda fb: pct(fb.detector.pooled_false_alarm_rate()),
        )
    )
    if mc.maneuvers:
        lines.append(
            stat_row(
                "Detection rate during the turn",
                lambda fb: pct(float(np.mean(fb.detector.detection_rate))),
            )
        )
        lines.append(stat_row("First flag after the turn starts, median (s)", _median_delay))
    lines.append(stat_row("Position RMSE at the end (m)", lambda fb: f"{fb.steps['position_rmse_m'][-1]:.1f}"))
    lines.append(stat_row("Velocity RMSE at the end (m/s)", lambda fb: f"{fb.steps['velocity_rmse_mps'][-1]:.2f}"))
    lines.append(stat_row("Diverged runs (filter failed, counted as not converged)", _diverged_cell))
    lines += [
        "",
        "## Files",
        "",
        "- `runs.csv`: every run's convergence times; `consistency.csv`: the per-step statistics",
        "- `rmse.png`, `nees.png`, `convergence_hist.png`; the single-run files of run 0 beside them "
        "(`summary.md`, `track.csv`, ... as `radar-ekf run` without `--runs` writes them)",
        "",
    ]
    return "\n".join(lines)


def _diverged_cell(fb: FilterSummary) -> str:
    names = fb.failure_names()[fb.diverged]
    if names.size == 0:
        return f"0 of {fb.runs}"
    kinds, counts = np.unique(names, return_counts=True)
    detail = ", ".join(f"{c} {k}" for k, c in zip(kinds, counts, strict=True))
    return f"{names.size} of {fb.runs} ({detail})"


def _median_delay(fb: FilterSummary) -> str:
    delays = np.where(np.isnan(fb.detector.detection_delay_s), np.inf, fb.detector.detection_delay_s)
    median = float(np.quantile(delays, 0.5, method="inverted_cdf"))
    return "never" if math.isinf(median) else f"+{median:g}"


def write_monte_carlo(stage: Path, mc: MonteCarloResult) -> None:
    """Write the Monte Carlo files into the staged results folder."""
    from radar_ekf.reports.plots import monte_carlo as figures

    with (stage / "runs.csv").open("w", encoding="utf-8", newline="") as out:  # the stage is renamed whole
        for first, block in enumerate(runs_blocks(mc)):
            block.to_csv(out, index=False, header=first == 0)
    consistency = consistency_table(mc)
    consistency.to_csv(stage / "consistency.csv", index=False)
    write_text_atomic(stage / "mc_summary.md", mc_summary_markdown(mc))
    figures.draw_monte_carlo_figures(
        stage, mc.scenario, consistency, convergence_frame(mc), mc.maneuvers,
        {name: FILTER_LABELS.get(name, name) for name in mc.filters},
    )  # fmt: skip
