"""Figures of a tuning study: the objective trial by trial with the best so far, and the
parameters' importances."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from radar_ekf.reports.plots.style import finish


def history_figure(path: Path | None, title: str, trials: pd.DataFrame, objective: str) -> Any:
    """Each finished trial's objective (log scale), the best so far, and the untuned trial 0;
    a trial that lost a run (inf) is marked at the top."""
    fig, ax = plt.subplots(figsize=(9, 5))
    done = trials[trials["state"] == "COMPLETE"]
    values = done["value"].to_numpy(dtype=float)
    finite = np.isfinite(values)
    ax.semilogy(done["number"][finite], values[finite], "o", markersize=3.5, alpha=0.6, label="trial")
    best = np.minimum.accumulate(np.where(finite, values, np.inf))
    shown = np.isfinite(best)
    ax.step(done["number"][shown], best[shown], where="post", color="black", linewidth=1.6, label="best so far")
    if (~finite).any() and finite.any():
        top = float(np.max(values[finite])) * 1.5
        ax.plot(done["number"][~finite], np.full(int((~finite).sum()), top), "x", color="tab:red",
                label="lost a run (inf)")  # fmt: skip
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
