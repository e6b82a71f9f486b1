"""Figures over Monte Carlo runs: RMSE and ANEES per step with their bands, and the
convergence-time histograms."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from radar_ekf.reports.plots.style import FILTER_STYLES, TURN_LABEL, save, shade_maneuvers, turn_text, with_label
from radar_ekf.scenario.schema import Scenario


def _per_filter(table: pd.DataFrame, labels: dict[str, str]) -> list[tuple[dict[str, Any], str, pd.DataFrame]]:
    return [(style, name, table[table["filter"] == name]) for style, name in zip(FILTER_STYLES, labels, strict=False)]


def _over_runs_figure(
    path: Path,
    consistency: pd.DataFrame,
    maneuvers: list[tuple[float, float]],
    labels: dict[str, str],
    panels: list[tuple[str, str, int | None]],
    title: str,
    turn_label: str = TURN_LABEL,
) -> None:
    """Per-step statistics over the runs against time, one log-scale panel per (column, y
    label, degrees of freedom); with degrees of freedom the 95 % chi-square band and the
    consistent value are drawn too. Turn shaded."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 3.5 * len(panels)), sharex=True, squeeze=False)
    first = consistency[consistency["filter"] == next(iter(labels))]
    for ax, (column, ylabel, dof) in zip(axes[:, 0], panels, strict=True):
        shade_maneuvers(ax, maneuvers, text=turn_label)
        if dof is not None:
            ax.fill_between(first["t"], first[f"{column}_low"], first[f"{column}_high"], color="tab:green",
                            alpha=0.2, label="95 % band")  # fmt: skip
            ax.axhline(dof, color="tab:green", linewidth=0.8)
        for style, name, part in _per_filter(consistency, labels):
            ax.semilogy(part["t"], part[column], **with_label(style, labels[name]))
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlim(float(first["t"].iloc[0]), float(first["t"].iloc[-1]))
    axes[-1, 0].set_xlabel("Time (s)")
    axes[0, 0].set_title(f"{title} over {int(first['runs'].max())} runs")
    save(fig, path)


def rmse_figure(path: Path, scenario: Scenario, consistency: pd.DataFrame, maneuvers: list[tuple[float, float]],
                labels: dict[str, str]) -> None:  # fmt: skip
    """Position and velocity RMSE over the runs against time (log scale), turn shaded."""
    panels: list[tuple[str, str, int | None]] = [
        ("position_rmse_m", "Position RMSE (m)", None),
        ("velocity_rmse_mps", "Velocity RMSE (m/s)", None),
    ]
    _over_runs_figure(path, consistency, maneuvers, labels, panels, f"{scenario.name}: RMSE", turn_text(scenario))


def nees_figure(path: Path, scenario: Scenario, consistency: pd.DataFrame, maneuvers: list[tuple[float, float]],
                labels: dict[str, str]) -> None:  # fmt: skip
    """ANEES (n = 6) and ANIS (n = 3) against their 95 % chi-square bands, turn shaded."""
    panels: list[tuple[str, str, int | None]] = [
        ("anees", "ANEES (consistent: 6)", 6),
        ("anis", "ANIS (consistent: 3)", 3),
    ]
    title = f"{scenario.name}: average NEES and NIS"
    _over_runs_figure(path, consistency, maneuvers, labels, panels, title, turn_text(scenario))


def _diverged_text(runs: pd.DataFrame, labels: dict[str, str]) -> str:
    """'Adaptive Q 2, Fixed Q 0' when any run diverged, else ''."""
    if "diverged" not in runs.columns or not runs["diverged"].any():
        return ""
    counts = runs[runs["diverged"]].groupby("filter")["run"].nunique()
    return ", ".join(f"{labels[name]} {int(counts.get(name, 0))}" for name in labels)


def convergence_histogram_figure(path: Path, scenario: Scenario, runs: pd.DataFrame, labels: dict[str, str]) -> None:
    """Distribution of convergence times per phase and parameter, the paper's value marked;
    non-converged runs are counted in the panel title, not drawn."""
    phases = [p for p in ("before_maneuver", "after_maneuver") if p in set(runs["phase"])]
    parameters = ["course", "speed", "elevation", "solution"]
    fig, axes = plt.subplots(len(phases), len(parameters), figsize=(13, 3.3 * len(phases) + 0.5), squeeze=False)
    for r, phase in enumerate(phases):
        for c, parameter in enumerate(parameters):
            ax = axes[r, c]
            part = runs[(runs["phase"] == phase) & (runs["parameter"] == parameter)]
            finite = part["converged_at_s"].dropna()
            bins = np.histogram_bin_edges(finite, bins=25) if not finite.empty else 10
            notes = []
            for style, name in zip(FILTER_STYLES, labels, strict=False):
                values = part[part["filter"] == name]["converged_at_s"]
                ax.hist(
                    values.dropna(), bins=bins, histtype="step", color=style["color"], linewidth=1.4, label=labels[name]
                )
                notes.append(f"{100 * values.isna().mean():.0f} %")
            paper = None
            if scenario.reference is not None:
                paper = getattr(getattr(scenario.reference, phase), f"{parameter}_s")
            if paper is not None:
                ax.axvline(paper, color="tab:red", linestyle="--", label=f"paper {paper:g} s")
            ax.set_title(f"{phase.replace('_', ' ')}: {parameter}\nnot converged: " + " / ".join(notes), fontsize=9)
            ax.set_xlabel("Converged at (s)")
            if c == 0:
                ax.set_ylabel("Runs")
            ax.grid(True, alpha=0.25)
            if r == 0 and c == 0:
                ax.legend(fontsize=7)
    fig.suptitle(
        f"{scenario.name}: convergence times over {runs['run'].nunique()} runs "
        "('not converged' per filter, in legend order"
        + (f"; diverged runs: {diverged}" if (diverged := _diverged_text(runs, labels)) else "")
        + ")"
    )
    save(fig, path)


def draw_monte_carlo_figures(
    folder: Path,
    scenario: Scenario,
    consistency: pd.DataFrame,
    runs: pd.DataFrame,
    maneuvers: list[tuple[float, float]],
    labels: dict[str, str],
) -> None:
    rmse_figure(folder / "rmse.png", scenario, consistency, maneuvers, labels)
    nees_figure(folder / "nees.png", scenario, consistency, maneuvers, labels)
    convergence_histogram_figure(folder / "convergence_hist.png", scenario, runs, labels)
