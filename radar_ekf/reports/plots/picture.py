"""Figures of a picture of many targets: GOSPA over time stacked into its parts, the truths and
the confirmed tracks of run 0 on the map, and the number of confirmed tracks against the number
of targets in coverage."""

from __future__ import annotations

import math
import typing
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from radar_ekf.geometry import FloatArray
from radar_ekf.reports.plots.style import save

PART_COLOURS = {"localisation": "tab:blue", "missed": "tab:red", "false": "tab:orange"}
TRACK_COLOURS = plt.get_cmap("tab10")


def gospa_figure(path: Path, title: str, t: FloatArray, parts: dict[str, dict[str, FloatArray]], order: float) -> None:
    """Per tracker a panel: the mean parts of GOSPA^p over the runs, stacked, scan by scan."""
    fig, axes = plt.subplots(len(parts), 1, figsize=(9, 2.6 * len(parts) + 0.6), sharex=True, squeeze=False)
    for ax, (name, part) in zip(axes[:, 0], parts.items(), strict=True):
        ax.stackplot(t, *(part[p] / 1e3**order for p in PART_COLOURS), labels=list(PART_COLOURS),
                     colors=list(PART_COLOURS.values()), alpha=0.85)  # fmt: skip
        ax.set_title(name, fontsize=10, loc="left")
        ax.set_ylabel(f"mean GOSPA$^{order:g}$ (km$^{order:g}$)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=11)
    save(fig, path)


def map_figure(path: Path, title: str, truth_positions: FloatArray, names: typing.Sequence[str],
               ids: np.ndarray, confirmed: np.ndarray, positions: FloatArray, radar: FloatArray) -> None:  # fmt: skip
    """Run 0: each truth grey (named at its start), each confirmed track its own colour, a
    circle where it was confirmed and a cross where it was last held."""
    fig, ax = plt.subplots(figsize=(8, 7.5))
    for n, name in enumerate(names):
        xy = truth_positions[:, n, :2] / 1e3
        ax.plot(xy[:, 0], xy[:, 1], color="0.6", linewidth=3.0, zorder=1)
        first = np.flatnonzero(np.isfinite(xy[:, 0]))
        if first.size:
            ax.annotate(name, xy[first[0]], fontsize=8, color="0.3", xytext=(3, 3), textcoords="offset points")
    ax.plot([], [], color="0.6", linewidth=3.0, label="truth")
    for c, ident in enumerate(np.unique(ids[confirmed])):
        k, slot = np.nonzero((ids == ident) & confirmed)
        xy = positions[k, slot, :2] / 1e3
        colour = TRACK_COLOURS(c % 10)
        ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=1.1, zorder=2)
        ax.plot(*xy[0], "o", color=colour, markersize=4, zorder=3)
        ax.plot(*xy[-1], "x", color=colour, markersize=6, zorder=3)
    ax.plot([], [], "o", color="k", markersize=4, label="track confirmed")
    ax.plot([], [], "x", color="k", markersize=6, label="track last confirmed")
    ax.plot(*(radar[:2] / 1e3), "^", color="k", markersize=8, label="radar")
    ax.set_xlabel("east (km)")
    ax.set_ylabel("north (km)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=11)
    save(fig, path)


def track_count_figure(path: Path, title: str, t: FloatArray, in_coverage: FloatArray | None,
                       confirmed: dict[str, FloatArray], mean: bool = True) -> None:  # fmt: skip
    """The number of confirmed tracks of each tracker (the mean over runs, or one run's)
    against the targets in coverage (when the truth is known)."""
    fig, ax = plt.subplots(figsize=(9, 3.6))
    if in_coverage is not None:
        ax.step(t, in_coverage, where="mid", color="black", linewidth=1.6, label="targets in coverage")
    for c, (name, counts) in enumerate(confirmed.items()):  # dashed after the first: equal curves stay visible
        label = f"{name}: confirmed tracks" + (" (mean)" if mean else "")
        ax.plot(t, counts, color=TRACK_COLOURS(c % 10), linewidth=2.0 if c == 0 else 1.2,
                linestyle="-" if c == 0 else "--", label=label)  # fmt: skip
    ax.set_xlabel("time (s)")
    ax.set_ylabel("count")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title, fontsize=11)
    save(fig, path)


SWEEP_PANELS = (("gospa", "mean GOSPA (m)"), ("swaps", "identity swaps a run (all targets)"),
                ("completeness", "completeness (mean over targets)"),
                ("false_tracks_per_hour", "false confirmed tracks an hour"))  # fmt: skip


def picture_sweep_figure(path: Path, title: str, frame: typing.Any, axis: str, other: str | None) -> None:
    """Four panels against the sweep's ``axis`` key: mean GOSPA, swaps, completeness and false
    tracks an hour; one colour a tracker, one line style a value of the ``other`` key."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.8), sharex=True)
    styles = ("-", "--", ":", "-.")
    levels = list(dict.fromkeys(frame[other])) if other is not None else [None]
    trackers = list(dict.fromkeys(frame["tracker"]))
    for ax, (quantity, label) in zip(axes.flat, SWEEP_PANELS, strict=True):
        for c, tracker in enumerate(trackers):
            for s, level in enumerate(levels):
                part = frame[(frame["tracker"] == tracker) & (frame["quantity"] == quantity)]
                if other is not None:
                    part = part[part[other] == level]
                shown = f"{level:g}" if isinstance(level, int | float) and not isinstance(level, bool) else str(level)
                name = tracker if other is None else f"{tracker}, {other.rsplit('.', 1)[-1]} {shown}"
                ax.plot(part[axis], part["value"], color=TRACK_COLOURS(c % 10), linestyle=styles[s % len(styles)],
                        marker="o", markersize=3, label=name)  # fmt: skip
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(axis)
    handles, labels = axes.flat[0].get_legend_handles_labels()  # below the panels: over none of their lines
    fig.legend(handles, labels, loc="lower center", fontsize=7, ncol=min(len(labels), 5), frameon=False)
    fig.suptitle(title, fontsize=11)
    save(fig, path, rect=(0.0, 0.02 + 0.022 * math.ceil(len(labels) / 5), 1.0, 1.0))
