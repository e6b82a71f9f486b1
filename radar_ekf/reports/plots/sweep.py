"""Figures of a sweep: convergence, RMSE and consistency against the swept value."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.ticker import NullFormatter

from radar_ekf.reports.plots.compare import compare_style
from radar_ekf.reports.plots.style import FILTER_STYLES, save


def _sweep_series(
    frame: pd.DataFrame, others: list[str], labels: dict[str, str]
) -> list[tuple[str, dict[str, Any], pd.DataFrame]]:
    """(label, style, rows) per line: one per filter and per value of the ``others`` keys
    (in product mode, the swept keys besides the x axis; in zip mode none)."""
    series = []
    for f_index, name in enumerate(labels):
        part = frame[frame["filter"] == name]
        groups = part.groupby(others, sort=True) if others else [((), part)]
        for g_index, (values, rows) in enumerate(groups):
            suffix = ""
            if others:
                vals = values if isinstance(values, tuple) else (values,)
                suffix = ", " + ", ".join(
                    f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in zip(others, vals, strict=True)
                )
            # the two Q policies of run keep their styles; more filters (compare's entries) one colour each
            style = dict(FILTER_STYLES[f_index] if len(labels) <= len(FILTER_STYLES) else compare_style(f_index))
            style["marker"] = "os^vD"[g_index % 5]
            series.append((labels[name] + suffix, style, rows))
    return series


def _x_axis(ax: Axes, values: list[float | str], axis_name: str) -> None:
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    if numeric:
        positive = [float(v) for v in values if float(v) > 0]
        spread = len(positive) > 1 and max(positive) / min(positive) >= 10
        if spread and len(positive) == len(values):
            ax.set_xscale("log")
            ax.set_xticks(sorted(set(positive)))
            ax.set_xticklabels([f"{v:g}" for v in sorted(set(positive))])
            ax.xaxis.set_minor_formatter(NullFormatter())
        elif spread and len(positive) == len(values) - values.count(0):  # a 0 among them: log past the smallest
            ticks = sorted({float(v) for v in values})
            ax.set_xscale("symlog", linthresh=min(positive))
            ax.set_xticks(ticks)
            ax.set_xticklabels([f"{v:g}" for v in ticks])
            ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(axis_name)


def _x_of(rows: pd.DataFrame, axis_name: str, axis_values: list[float | str]) -> list[Any]:
    if axis_name in rows.columns:
        return list(rows[axis_name])
    return [axis_values[int(c)] for c in rows["cell"]]


def sweep_convergence_figure(
    path: Path,
    name: str,
    frame: pd.DataFrame,
    axis_name: str,
    axis_values: list[float | str],
    others: list[str],
    labels: dict[str, str],
) -> None:
    """Median convergence time (p10-p90 band) against the swept parameter; runs that did not
    converge leave a gap (the table gives the share converged)."""
    panels = [
        ("before_maneuver", "solution"),
        ("after_maneuver", "course"),
        ("after_maneuver", "speed"),
        ("after_maneuver", "solution"),
    ]
    panels = [p for p in panels if not frame[(frame["phase"] == p[0]) & (frame["parameter"] == p[1])].empty]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.2), squeeze=False)
    for ax, (phase, parameter) in zip(axes[0], panels, strict=True):
        part = frame[(frame["phase"] == phase) & (frame["parameter"] == parameter)]
        for label, style, rows in _sweep_series(part, others, labels):
            x = _x_of(rows, axis_name, axis_values)
            ax.plot(x, rows["median_s"].astype(float), label=label, **style)
            ax.fill_between(
                x, rows["p10_s"].astype(float), rows["p90_s"].astype(float), color=style["color"], alpha=0.15
            )
        ax.set_title(f"{phase.replace('_', ' ')}: {parameter}", fontsize=10)
        ax.set_ylabel("Converged at (s)")
        _x_axis(ax, axis_values, axis_name)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{name}: convergence time, median and 10th-90th percentile band")
    save(fig, path)


def sweep_metric_figure(
    path: Path,
    name: str,
    frame: pd.DataFrame,
    axis_name: str,
    axis_values: list[float | str],
    others: list[str],
    labels: dict[str, str],
    metrics: list[tuple[str, str, bool]],
    title: str,
    reference: dict[str, float] | None = None,
) -> None:
    """One panel per (column, y label, log scale) against the swept parameter."""
    rows_once = frame[(frame["phase"] == frame["phase"].iloc[0]) & (frame["parameter"] == "solution")]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.6 * len(metrics), 4.2), squeeze=False)
    for ax, (column, ylabel, log) in zip(axes[0], metrics, strict=True):
        for label, style, rows in _sweep_series(rows_once, others, labels):
            ax.plot(_x_of(rows, axis_name, axis_values), rows[column].astype(float), label=label, **style)
        if reference and column in reference:
            ax.axhline(
                reference[column],
                color="tab:red",
                linestyle="--",
                linewidth=1.0,
                label=f"expected {reference[column]:g}",
            )
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        _x_axis(ax, axis_values, axis_name)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{name}: {title}")
    save(fig, path)


def draw_sweep_figures(
    folder: Path,
    name: str,
    frame: pd.DataFrame,
    axis_name: str,
    axis_values: list[float | str],
    others: list[str],
    labels: dict[str, str],
    alpha: float,
) -> None:
    sweep_convergence_figure(folder / "sweep_convergence.png", name, frame, axis_name, axis_values, others, labels)
    panels = [
        ("sweep_rmse.png", "RMSE", [
            ("position_rmse_m", "Position RMSE (m), time average", True),
            ("velocity_rmse_mps", "Velocity RMSE (m/s), time average", True),
        ], None),
        ("sweep_consistency.png", "consistency and detector", [
            ("anees_inside_fraction", "Share of steps with ANEES in its 95 % band", False),
            ("false_alarm_rate", "False-alarm rate before the manoeuvre", False),
            ("detection_rate", "Detection rate during the turn", False),
        ], {"anees_inside_fraction": 0.95, "false_alarm_rate": alpha}),
    ]  # fmt: skip
    if "track_lost_fraction" in frame:  # a sweep in clutter: the classic curve
        panels.append(("sweep_track_loss.png", "track loss and the RMSE of the tracks held", [
            ("track_lost_fraction", "Share of runs whose track is lost", False),
            ("track_lost_regained_fraction", "Share lost, then back within the loss distance", False),
            ("held_position_rmse_m", "Position RMSE of the runs held (m)", True),
            ("held_velocity_rmse_mps", "Velocity RMSE of the runs held (m/s)", True),
        ], None))  # fmt: skip
    for file, title, metrics, reference in panels:
        sweep_metric_figure(
            folder / file, name, frame, axis_name, axis_values, others, labels, metrics, title, reference
        )
