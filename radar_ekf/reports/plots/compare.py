"""Figures of a comparison: RMSE and ANEES per filter over time, IMM mode probabilities,
detection-delay distributions and the detector trade-off."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from radar_ekf.reports.plots.style import TURN_LABEL, finish, shade_maneuvers, with_label

COMPARE_LINESTYLES = ("-", "--", "-.", ":")
BOUND_STYLES = (("truth", "black"), ("cv", "0.6"), ("clutter", "saddlebrown"))
BOUND_LABELS = {"truth": "truth (best-fitting Gaussian turn)", "cv": "filter's CV model",
                "clutter": "truth in clutter (information reduction factor)"}  # fmt: skip


def compare_style(index: int) -> dict[str, Any]:
    """Colour and dash of the ``index``-th compared filter (ten colours, dashes cycling)."""
    color = plt.get_cmap("tab10")(index % 10)
    return {"color": color, "linestyle": COMPARE_LINESTYLES[index % len(COMPARE_LINESTYLES)], "linewidth": 1.3}


def _compare_time_axes(ax: Axes, steps: pd.DataFrame) -> None:
    ax.set_xlim(float(steps["t"].min()), float(steps["t"].max()))
    ax.grid(True, which="both", alpha=0.25)


def compare_rmse_figure(
    path: Path | None,
    title: str,
    steps: pd.DataFrame,
    names: list[str],
    maneuvers: list[tuple[float, float]],
    turn_label: str = TURN_LABEL,
) -> Any:
    """Position and velocity RMSE over the runs against time, one line per filter (log y),
    with the PCRLBs where the table has them (black: ``truth``, grey: ``cv``)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    first = steps[steps["filter"] == names[0]]
    for ax, column, kind, ylabel in zip(
        axes,
        ("position_rmse_m", "velocity_rmse_mps"),
        ("position", "velocity"),
        ("Position RMSE (m)", "Velocity RMSE (m/s)"),
        strict=True,
    ):
        shade_maneuvers(ax, maneuvers, text=turn_label)
        for i, name in enumerate(names):
            part = steps[steps["filter"] == name]
            ax.semilogy(part["t"], part[column], **with_label(compare_style(i), name))
        for bound, color in BOUND_STYLES:
            key = f"{kind}_bound_{bound}_{'m' if kind == 'position' else 'mps'}"
            if key in first:
                label = f"PCRLB, {BOUND_LABELS[bound]}"
                ax.semilogy(first["t"], first[key], color=color, linestyle="-", linewidth=2.2, alpha=0.8, label=label)
        ax.set_ylabel(ylabel)
        _compare_time_axes(ax, steps)
    axes[0].legend(loc="upper left", fontsize=8, ncol=2)
    axes[1].set_xlabel("Time (s)")
    axes[0].set_title(title)
    return finish(fig, path)


def track_loss_figure(
    path: Path | None, title: str, steps: pd.DataFrame, names: list[str], maneuvers: list[tuple[float, float]],
    turn_label: str = TURN_LABEL,
) -> Any:  # fmt: skip
    """The share of runs whose track is lost by each time (track_loss.py), one line per filter."""
    fig, ax = plt.subplots(figsize=(10, 4.8))
    shade_maneuvers(ax, maneuvers, text=turn_label)
    for i, name in enumerate(names):
        part = steps[steps["filter"] == name]
        ax.plot(part["t"], 100.0 * part["lost_share"], **with_label(compare_style(i), name))
    ax.set_ylim(-2.0, 102.0)
    ax.set_ylabel("Runs lost (%)")
    ax.set_xlabel("Time (s)")
    _compare_time_axes(ax, steps)
    ax.legend(loc="upper left", fontsize=8, ncol=2)
    ax.set_title(title)
    return finish(fig, path)


def compare_anees_figure(
    path: Path | None,
    title: str,
    steps: pd.DataFrame,
    names: list[str],
    maneuvers: list[tuple[float, float]],
    turn_label: str = TURN_LABEL,
) -> Any:
    """ANEES per filter against time with its two-sided 95 % chi-square band (6 dof)."""
    fig, ax = plt.subplots(figsize=(10, 5))
    shade_maneuvers(ax, maneuvers, text=turn_label)
    band = steps[steps["filter"] == names[0]]
    ax.fill_between(band["t"], band["anees_low"], band["anees_high"], color="tab:green", alpha=0.25, label="95 % band")
    ax.axhline(6.0, color="tab:green", linewidth=0.8)
    for i, name in enumerate(names):
        part = steps[steps["filter"] == name]
        ax.semilogy(part["t"], part["anees"], **with_label(compare_style(i), name))
    ax.set_yscale("log")
    ax.set_ylabel("ANEES (consistent: 6)")
    ax.set_xlabel("Time (s)")
    _compare_time_axes(ax, steps)
    ax.legend(loc="upper left", fontsize=8, ncol=2)
    ax.set_title(title)
    return finish(fig, path)


def imm_modes_figure(
    path: Path | None,
    title: str,
    modes: pd.DataFrame,
    maneuvers: list[tuple[float, float]],
    turn_label: str = TURN_LABEL,
) -> Any:
    """Mean mode probability of each IMM model over the runs (band: 10th to 90th percentile
    over runs), one panel per IMM filter."""
    filters = list(dict.fromkeys(modes["filter"]))
    fig, axes = plt.subplots(len(filters), 1, figsize=(10, 3.2 * len(filters) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], filters, strict=True):
        shade_maneuvers(ax, maneuvers, text=turn_label)
        part = modes[modes["filter"] == name]
        for i, model in enumerate(dict.fromkeys(part["model"])):
            rows = part[part["model"] == model]
            style = compare_style(i)
            ax.fill_between(rows["t"], rows["p10"], rows["p90"], color=style["color"], alpha=0.18)
            ax.plot(rows["t"], rows["mean"], **with_label(style, f"{model} (mean, 10-90 % band)"))
        ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel(f"{name}\nmode probability")
        ax.grid(True, alpha=0.25)
        ax.legend(loc="center right", fontsize=8)
    axes[-1, 0].set_xlim(float(modes["t"].min()), float(modes["t"].max()))
    axes[-1, 0].set_xlabel("Time (s)")
    axes[0, 0].set_title(title)
    return finish(fig, path)


def _spread(values: np.ndarray, half_width: float = 0.18) -> np.ndarray:
    """Vertical offsets that fan out equal values (delays are whole samples), deterministic:
    the k-th of m equal values sits at -w + 2 w k / (m - 1)."""
    offsets = np.zeros(values.size)
    for value in np.unique(values):
        same = np.flatnonzero(values == value)
        if same.size > 1:
            offsets[same] = np.linspace(-half_width, half_width, same.size)
    return offsets


def detection_delay_figure(path: Path | None, title: str, delays: pd.DataFrame, names: list[str]) -> Any:
    """Distribution over runs of the delay from the turn's start to the first manoeuvre flag,
    one row per filter that decides (box: quartiles, whiskers: 5th-95th percentile, dots: runs);
    runs never flagged, and runs left out because a false alarm was already up when the turn
    started, are counted in the label."""
    colour_index = {n: i for i, n in enumerate(names)}  # the same colour as in the other figures
    names = [n for n in names if n in set(delays["filter"])]
    fig, ax = plt.subplots(figsize=(9, 0.7 * len(names) + 1.6))
    data, labels = [], []
    for name in names:
        rows = delays[delays["filter"] == name]
        already = rows["flagged_at_start"].astype(bool) if "flagged_at_start" in rows else pd.Series(False, rows.index)
        values = rows.loc[~already, "detection_delay_s"]
        never = int(values.isna().sum())
        data.append(values.dropna().to_numpy(dtype=float))
        notes = [f"{never} never"] if never else []
        if already.any():
            notes.append(f"{int(already.sum())} already flagged, left out")
        labels.append(name + (f"\n({', '.join(notes)})" if notes else ""))
    positions = np.arange(len(names))[::-1]
    ax.boxplot(data, positions=positions, orientation="horizontal", whis=(5, 95), widths=0.5, showfliers=False)
    for pos, points, name in zip(positions, data, names, strict=True):
        colour = compare_style(colour_index[name])["color"]
        ax.scatter(points, pos + _spread(points), s=8, alpha=0.5, color=colour)
    ax.set_yticks(positions, labels)
    ax.set_xlabel("Turn start to first manoeuvre flag (s)")
    ax.grid(True, axis="x", alpha=0.25)
    ax.set_title(title)
    return finish(fig, path)


def tradeoff_figure(path: Path | None, title: str, tradeoff: pd.DataFrame) -> Any:
    """Left: mean detection delay (bars: +-2 standard errors of the mean over runs) against the
    measured false-alarm rate, one line per detector, alpha rising from left
    to right (the sampling makes delays whole samples, so the mean resolves what medians hide).
    Right: measured false-alarm rate against the nominal alpha."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.4, 1]})
    groups = list(tradeoff.groupby(["detector", "window", "rho"], dropna=False, sort=False))
    for i, ((detector, window, rho), rows) in enumerate(groups):
        label = f"window L = {window}" if detector == "chi2_window" else f"fading memory rho = {rho:g}"
        style = compare_style(i)
        x = rows["false_alarm_rate"].to_numpy(dtype=float)
        y = rows["delay_mean_s"].to_numpy(dtype=float)
        err = 2.0 * rows["delay_mean_se_s"].to_numpy(dtype=float)
        left.errorbar(x, y, yerr=err, marker="o", markersize=4, capsize=2, **with_label(style, label))
        right.loglog(rows["alpha"], np.maximum(x, 1e-5), marker="o", markersize=4, **with_label(style, label))
    # A short calm before the first manoeuvre (a recorded flight's) may flag no step at all.
    left.set_xscale("log" if (tradeoff["false_alarm_rate"] > 0).any() else "linear")
    left.set_xlabel("Measured false-alarm rate before the turn (flagged share of steps)")
    left.set_ylabel("Mean detection delay after the turn starts (s)")
    left.grid(True, which="both", alpha=0.25)
    alphas = np.sort(tradeoff["alpha"].unique())
    left.legend(fontsize=8, title=f"alpha {alphas[0]:g} (left) to {alphas[-1]:g} (right)", title_fontsize=8)
    right.loglog(alphas, alphas, color="black", linewidth=0.8, linestyle=":", label="rate = alpha")
    right.set_xlabel("Nominal false-alarm probability alpha")
    right.set_ylabel("Measured false-alarm rate")
    right.grid(True, which="both", alpha=0.25)
    right.legend(fontsize=8)
    fig.suptitle(title)
    return finish(fig, path)


BY_DRAW_ROWS = (("during", "during the turn"), ("after", "after the turn"))
BY_DRAW_ROWS_FOUND = (("during", "during manoeuvres"), ("after", "after, outside them"))  # a recorded flight's


def by_draw_figure(path: Path | None, title: str, by_draw: pd.DataFrame, names: list[str], found: bool = False) -> Any:
    """by_draw.csv drawn: one column of panels per drawn field, its groups of runs along x (in
    order of the drawn value, or the choice's options), the pooled position RMSE of each
    filter's runs in a group up the (log) y axis; the turn's phases in the two rows (``found``:
    a recorded flight's manoeuvres, found in its truth)."""
    rows = BY_DRAW_ROWS_FOUND if found else BY_DRAW_ROWS
    fields = list(dict.fromkeys(by_draw["field"]))
    fig, axes = plt.subplots(
        len(rows), len(fields), figsize=(3.3 * len(fields) + 2.6, 7.5), sharey="row", squeeze=False
    )
    for col, field in enumerate(fields):
        part = by_draw[by_draw["field"] == field]
        groups = part.drop_duplicates("group")
        for row, (phase, phase_label) in enumerate(rows):
            ax = axes[row][col]
            for i, name in enumerate(names):
                mine = part[(part["filter"] == name) & (part["phase"] == phase)].sort_values("group")
                style = compare_style(i) | {"label": name, "marker": "o", "markersize": 3.5}
                ax.semilogy(mine["group"], mine["position_rmse_m"], **style)
            ax.set_xticks(groups["group"], [f"{d}\n({r} runs)" for d, r in zip(groups["drawn"], groups["runs"],
                                                                              strict=True)], fontsize=7)  # fmt: skip
            ax.grid(True, axis="y", which="both", alpha=0.25)
            if col == 0:
                ax.set_ylabel(f"Position RMSE {phase_label} (m)")
            if row == 0:
                ax.set_title(field.removeprefix("target."), fontsize=9)
    # Beside the top right panel, where tight_layout makes room for it.
    axes[0][-1].legend(loc="upper left", bbox_to_anchor=(1.03, 1.0), fontsize=8, title="filter", title_fontsize=8)
    fig.suptitle(title)
    return finish(fig, path)
