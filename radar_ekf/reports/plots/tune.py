"""Figures of a tuning study: the objective trial by trial with the best so far, the
parameters' importances, the objective over the two most important parameters, and a Pareto
study's front over its first two objectives."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from radar_ekf.reports.plots.style import finish


def history_figure(path: Path | None, title: str, trials: pd.DataFrame, column: str, objective: str) -> Any:
    """Each finished trial's objective (``column``; log scale), the best so far, and the
    untuned trial 0; a trial scoring inf (a run lost; for `reference`, a median not converged) is
    marked at the top."""
    fig, ax = plt.subplots(figsize=(9, 5))
    done = trials[trials["state"] == "COMPLETE"]
    values = done[column].to_numpy(dtype=float)
    finite = np.isfinite(values)
    ax.semilogy(done["number"][finite], values[finite], "o", markersize=3.5, alpha=0.6, label="trial")
    best = np.minimum.accumulate(np.where(finite, values, np.inf))
    shown = np.isfinite(best)
    ax.step(done["number"][shown], best[shown], where="post", color="black", linewidth=1.6, label="best so far")
    if (~finite).any() and finite.any():
        top = float(np.max(values[finite])) * 1.5
        ax.plot(done["number"][~finite], np.full(int((~finite).sum()), top), "x", color="tab:red",
                label="inf: lost a run, or not converged")  # fmt: skip
    if len(done) and done["number"].iloc[0] == 0 and finite[0]:
        ax.axhline(values[0], color="tab:gray", linestyle="--", linewidth=1.0, label="untuned (trial 0)")
    ax.set_xlabel("Trial")
    ax.set_ylabel(f"Objective: {objective} (lower is better)")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8)
    fig.suptitle(title)
    return finish(fig, path)


def importance_figure(path: Path | None, title: str, importances: dict[str, float]) -> Any:
    """The parameters' importances (PED-ANOVA over the finished trials), largest on top."""
    fig, ax = plt.subplots(figsize=(8, 0.55 * max(len(importances), 2) + 1.6))
    names = sorted(importances, key=importances.__getitem__)
    ax.barh(names, [importances[n] for n in names], color="tab:blue")
    for i, name in enumerate(names):
        value = importances[name]
        ax.text(value, i, f" {value:.2f}" if math.isfinite(value) else " –", va="center", fontsize=8)
    ax.set_xlabel("Importance (PED-ANOVA, normalised to sum to 1)")
    ax.set_xlim(0, max([*importances.values(), 0.1]) * 1.15)
    ax.grid(True, axis="x", alpha=0.25)
    fig.suptitle(title)
    return finish(fig, path)


def _axis_values(trials: pd.DataFrame, name: str) -> tuple[np.ndarray, list[str] | None]:
    """A parameter's values as numbers; a choice's options as 0, 1, ... with their labels."""
    values = trials[name]
    if pd.api.types.is_numeric_dtype(values):
        return values.to_numpy(dtype=float), None
    labels = sorted({str(v) for v in values})
    return np.array([labels.index(str(v)) for v in values], dtype=float), labels


def parameters_figure(
    path: Path | None,
    title: str,
    trials: pd.DataFrame,
    names: list[str],
    logs: list[bool],
    objective: str,
    best: int | None,
) -> Any:
    """Every complete trial at its values of the two most important parameters, coloured by its
    objective (log colour scale; the trials themselves, no surrogate fitted), the best ringed."""
    from matplotlib.colors import LogNorm

    fig, ax = plt.subplots(figsize=(8.5, 6.5))
    done = trials[trials["state"] == "COMPLETE"]
    values = done["value"].to_numpy(dtype=float)
    finite = np.isfinite(values) & (values > 0)
    (x, x_labels), (y, y_labels) = (_axis_values(done, n) for n in names)
    if finite.any():
        shown = ax.scatter(x[finite], y[finite], c=values[finite], cmap="viridis_r", s=28, edgecolors="none",
                           norm=LogNorm(vmin=values[finite].min(), vmax=values[finite].max()))  # fmt: skip
        fig.colorbar(shown, ax=ax, label=f"{objective} (lower is better)")
    if (~finite).any():
        ax.scatter(x[~finite], y[~finite], marker="x", color="tab:red", s=24, label="inf: lost a run, or not converged")
    mine = (done["number"] == best).to_numpy()
    if mine.any():
        ax.scatter(x[mine], y[mine], s=160, facecolors="none", edgecolors="black", linewidths=1.6,
                   label=f"best (trial {best})")  # fmt: skip
    for setter, scale, labels in ((ax.set_xscale, logs[0], x_labels), (ax.set_yscale, logs[1], y_labels)):
        if scale and labels is None:
            setter("log")
    if x_labels is not None:
        ax.set_xticks(range(len(x_labels)), x_labels)
    if y_labels is not None:
        ax.set_yticks(range(len(y_labels)), y_labels)
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.grid(True, which="both", alpha=0.25)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")
    fig.suptitle(title)
    return finish(fig, path)


def pareto_figure(path: Path | None, title: str, trials: pd.DataFrame, objectives: list[str], chosen: list[int]) -> Any:
    """Every complete trial over the first two objectives (log scales), the Pareto front (no
    trial better in both) joined, and the validated ones ringed."""
    fig, ax = plt.subplots(figsize=(8.5, 6.5))
    done = trials[trials["state"] == "COMPLETE"]
    a, b = done["value_0"].to_numpy(dtype=float), done["value_1"].to_numpy(dtype=float)
    finite = np.isfinite(a) & np.isfinite(b) & (a > 0) & (b > 0)
    ax.scatter(a[finite], b[finite], s=18, color="tab:gray", alpha=0.6, label="trial")
    order = np.argsort(a[finite], kind="stable")
    xs, ys = a[finite][order], b[finite][order]
    front = ys <= np.minimum.accumulate(ys)  # no trial before it (smaller first objective) is lower
    ax.step(xs[front], ys[front], where="post", color="tab:blue", linewidth=1.4)
    ax.scatter(xs[front], ys[front], s=30, color="tab:blue", label="Pareto front (first two objectives)")
    mine = done["number"].isin(chosen).to_numpy() & finite
    ax.scatter(a[mine], b[mine], s=150, facecolors="none", edgecolors="black", linewidths=1.5, label="validated")
    if finite.any():
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(f"{objectives[0]} (lower is better)")
    ax.set_ylabel(f"{objectives[1]} (lower is better)")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8)
    fig.suptitle(title + ("" if len(objectives) == 2 else f" (first two of {len(objectives)} objectives)"))
    return finish(fig, path)
