"""Figures of one run (``radar-ekf run`` and ``track``): trajectory, course, speed and elevation
against truth, their errors with 2-sigma bounds, and the detector's window statistic."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from radar_ekf.reports.plots.style import FILTER_STYLES, TRUTH_STYLE, save, settled_limits, shade_maneuvers, with_label
from radar_ekf.scenario.schema import Detector, Scenario


@dataclass(frozen=True)
class RunFigures:
    """What every figure of one run draws from: one track table per filter (columns of
    track.csv, the configured filter first), their display labels, the detector's settings and
    threshold; for a simulated run also the scenario (truth, tolerances), the target's
    manoeuvre intervals and convergence.csv. Recorded data (``radar-ekf track``) has none of
    those: ``scenario`` is None and the figures draw estimates with their 2-sigma bands."""

    name: str
    detector: Detector
    tracks: dict[str, pd.DataFrame]
    labels: dict[str, str]
    threshold: float
    scenario: Scenario | None = None
    maneuvers: list[tuple[float, float]] = field(default_factory=list)
    convergence: pd.DataFrame | None = None

    @property
    def has_truth(self) -> bool:
        return "tgt_x" in self.first.columns

    @property
    def first(self) -> pd.DataFrame:
        return next(iter(self.tracks.values()))

    def styled(self) -> list[tuple[dict[str, Any], str, pd.DataFrame]]:
        """(line style, filter name, table) per filter, in drawing order."""
        return [(style, name, table) for style, (name, table) in zip(FILTER_STYLES, self.tracks.items(), strict=False)]

    def set_time_axis(self, ax: Axes) -> None:
        ax.set_xlim(float(self.first["t"].iloc[0]), float(self.first["t"].iloc[-1]))


MAX_LABELLED_MANEUVERS = 6


def trajectory_figure(path: Path, run: RunFigures) -> None:
    """Observer, true and estimated target tracks in the local frame, km (paper Fig. 1)."""
    first = run.first
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    ax.plot(first["obs_x"] / 1e3, first["obs_y"] / 1e3, color="tab:green", linewidth=2.0, label="observer")
    if run.has_truth:
        ax.plot(first["tgt_x"] / 1e3, first["tgt_y"] / 1e3, **with_label(TRUTH_STYLE, "target, truth"))
    for style, name, table in run.styled():
        est_x = (table["obs_x"] + table["est_rx"]) / 1e3
        est_y = (table["obs_y"] + table["est_ry"]) / 1e3
        ax.plot(est_x, est_y, **with_label(style, f"target, {run.labels[name]} estimate"))
    ax.plot(first["obs_x"].iloc[0] / 1e3, first["obs_y"].iloc[0] / 1e3, "o", color="tab:green")
    if run.has_truth:
        ax.plot(first["tgt_x"].iloc[0] / 1e3, first["tgt_y"].iloc[0] / 1e3, "o", color="black")
        ax.annotate("start", (first["tgt_x"].iloc[0] / 1e3, first["tgt_y"].iloc[0] / 1e3), textcoords="offset points",
                    xytext=(6, 6))  # fmt: skip
    # A flight's found manoeuvres (and more than a few turns, whose labels would hide the tracks)
    # are drawn as red points along the truth; a scenario's few turns get a label each.
    recorded = run.scenario is not None and run.scenario.is_recorded
    labelled = not recorded and len(run.maneuvers) <= MAX_LABELLED_MANEUVERS
    for i, (start, end) in enumerate(run.maneuvers):  # the run's own (drawn, or found in a recording)
        times = first["t"].to_numpy()
        k = int(np.argmin(np.abs(times - start)))
        if not labelled:
            inside = (times >= start) & (times <= end)
            legend = "manoeuvring (found in the truth)" if recorded else "manoeuvring"
            ax.plot(first["tgt_x"][inside] / 1e3, first["tgt_y"][inside] / 1e3, "o", color="tab:red", markersize=2.5,
                    zorder=3, alpha=0.6, label=legend if i == 0 else None)  # fmt: skip
            continue
        ax.plot(first["tgt_x"].iloc[k] / 1e3, first["tgt_y"].iloc[k] / 1e3, "^", color="tab:red", markersize=8)
        ax.annotate(
            f"turn starts, {start:g} s" if float(start).is_integer() else f"turn starts, {start:.1f} s",
            (first["tgt_x"].iloc[k] / 1e3, first["tgt_y"].iloc[k] / 1e3),
            textcoords="offset points",
            xytext=(-8, 10),
            ha="right",
            color="tab:red",
        )
    ax.set_xlabel("East (km)")
    ax.set_ylabel("North (km)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    ax.set_title(f"{run.name}: observer and " + ("target tracks" if run.has_truth else "estimated target track"))
    save(fig, path)


def parameter_figure(path: Path, run: RunFigures, column: str, ylabel: str, title: str, pad: float) -> None:
    """True against estimated course, speed or elevation over time, turn shaded (paper Figs. 2-4),
    the configured filter's 2-sigma band (from P) around its estimate.

    With truth, estimates are drawn as truth + error, which for the course puts them on the
    branch of the circle nearest the truth (no 360 deg jumps when the estimate passes north).
    """
    t = run.first["t"].to_numpy()
    fig, ax = plt.subplots(figsize=(9, 4.8))
    shade_maneuvers(ax, run.maneuvers)
    curves = []
    truth = None
    if run.has_truth:
        truth = run.first[f"true_{column}"].to_numpy()
        ax.plot(t, truth, **TRUTH_STYLE)
        curves.append(truth)
    parameter = column.rsplit("_", 1)[0]
    for style, name, table in run.styled():
        estimate = truth + table[f"err_{column}"].to_numpy() if truth is not None else table[f"est_{column}"].to_numpy()
        if truth is None and parameter == "course":
            estimate = np.degrees(np.unwrap(np.radians(estimate)))  # no 360 deg jumps
        curves.append(estimate)
        ax.plot(t, estimate, **with_label(style, f"{run.labels[name]} estimate"))
        sigma_column = f"sigma_{column}"
        if table is run.first and sigma_column in table.columns:
            band = 2 * table[sigma_column].to_numpy()
            ax.fill_between(t, estimate - band, estimate + band, color=style["color"], alpha=0.18, linewidth=0,
                            label=f"{run.labels[name]} +-2 sigma (from P)")  # fmt: skip
    limits = settled_limits(t, curves, pad)
    if limits:
        ax.set_ylim(*limits)
    run.set_time_axis(ax)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{run.name}: {title}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    save(fig, path)


def _error_limits(run: RunFigures, column: str, tol: float) -> tuple[float, float]:
    """Symmetric y limits: the settled errors' extent, at least 1.5 and at most 10 tolerances
    (the early transient and the worst of a turn would otherwise flatten everything else)."""
    t = run.first["t"].to_numpy()
    extent = settled_limits(t, [table[column].to_numpy() for table in run.tracks.values()], pad=0.0)
    largest = max(abs(extent[0]), abs(extent[1])) if extent else tol
    half = float(np.clip(largest, 1.5 * tol, 10 * tol))
    return -half, half


def errors_figure(path: Path, run: RunFigures) -> None:
    """Course, speed and elevation errors with their tolerance bands and convergence times."""
    assert run.scenario is not None and run.convergence is not None, "errors need the truth"
    conv = run.scenario.convergence
    rows = [
        ("course", "err_course_deg", "Course error (deg)", conv.course_tol_deg),
        ("speed", "err_speed_mps", "Speed error (m/s)", conv.speed_tol_mps),
        ("elevation", "err_elevation_deg", "Elevation error (deg)", conv.elevation_tol_deg),
    ]
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    conv_table = run.convergence
    for ax, (parameter, column, ylabel, tol) in zip(axes, rows, strict=True):
        shade_maneuvers(ax, run.maneuvers, label=parameter == "course")
        ax.axhspan(-tol, tol, color="tab:green", alpha=0.12, label=f"tolerance +-{tol:g}")
        for style, name, table in run.styled():
            ax.plot(table["t"], table[column], **with_label(style, run.labels[name]))
            hits = conv_table[(conv_table["filter"] == name) & (conv_table["parameter"] == parameter)]
            for _, row in hits.iterrows():
                if pd.notna(row["converged_at_s"]):
                    ax.axvline(row["converged_at_s"], color=style["color"], linestyle=":", linewidth=1.0)
        ax.set_ylim(*_error_limits(run, column, tol))
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1].set_xlabel("Time (s); dotted lines: convergence times; y limited to 10 tolerances")
    run.set_time_axis(axes[-1])
    axes[0].set_title(f"{run.name}: estimation errors")
    save(fig, path)


def detector_figure(path: Path, run: RunFigures) -> None:
    """The window sum D(k) of the last L NIS values against the threshold, with the flags."""
    count = len(run.tracks)
    fig, axes = plt.subplots(count, 1, figsize=(9, 3.4 * count + 0.6), sharex=True, squeeze=False)
    det = run.detector
    threshold = run.threshold
    for ax, (style, name, table) in zip(axes[:, 0], run.styled(), strict=False):
        shade_maneuvers(ax, run.maneuvers)
        window = table["nis_window"].to_numpy()
        ax.semilogy(
            table["t"],
            np.clip(window, 1e-1, None),
            color=style["color"],
            linewidth=1.0,
            label=f"D(k), sum of last {det.window} NIS",
        )
        ax.axhline(threshold, color="tab:red", linestyle="--", label=f"threshold c = {threshold:.2f}")
        flagged = table["maneuver"].fillna(0).to_numpy().astype(bool)
        if flagged.any():
            ax.plot(
                table["t"][flagged],
                np.clip(window[flagged], 1e-1, None),
                "|",
                color="tab:red",
                markersize=8,
                label="manoeuvre declared",
            )
        ax.set_ylabel("NIS window sum")
        ax.set_title(f"{run.labels[name]}" + ("" if table is run.first else " (flags not acted on)"), fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("Time (s)")
    run.set_time_axis(axes[-1, 0])
    fig.suptitle(f"{run.name}: chi-square manoeuvre detector (L = {det.window}, alpha = {det.alpha:g})")
    save(fig, path)


PARAMETER_PANELS = (
    ("speed.png", "speed_mps", "Speed (m/s)", "speed"),
    ("course.png", "course_deg", "Course (deg)", "course"),
    ("elevation.png", "elevation_deg", "Elevation (deg)", "elevation"),
)


def draw_run_figures(folder: Path, run: RunFigures) -> None:
    """All figures of a run into ``folder``: with truth (a simulated run) also errors.png."""
    tolerances = {"speed": 1.0, "course": 3.0, "elevation": 1.0}
    if run.scenario is not None:
        tol = run.scenario.convergence
        tolerances = {"speed": tol.speed_tol_mps, "course": tol.course_tol_deg, "elevation": tol.elevation_tol_deg}
    trajectory_figure(folder / "trajectory.png", run)
    for file_name, column, ylabel, parameter in PARAMETER_PANELS:
        title = f"{'true and ' if run.has_truth else ''}estimated {parameter}"
        parameter_figure(folder / file_name, run, column, ylabel, title, pad=4 * tolerances[parameter])
    if run.has_truth:
        errors_figure(folder / "errors.png", run)
    detector_figure(folder / "detector.png", run)
