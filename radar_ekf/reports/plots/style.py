"""What every figure shares: line styles, the manoeuvre shading, y limits that leave out the
initial transient, and saving (Agg backend, fixed DPI, atomically)."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from radar_ekf.files.atomic import write_bytes_atomic
from radar_ekf.scenario.schema import Scenario

FILTER_STYLES: list[dict[str, Any]] = [
    {"color": "tab:blue", "linestyle": "-", "linewidth": 1.4},
    {"color": "tab:orange", "linestyle": "--", "linewidth": 1.2},
]


TRUTH_STYLE: dict[str, Any] = {"color": "black", "linewidth": 1.6, "label": "truth"}


MANOEUVRE_COLOR = "#d9d9d9"


DPI = 120


TURN_LABEL = "turn"


SPAN_LABEL = "turns (span over the runs)"  # a drawn turn: from the earliest start to the latest end


FOUND_LABEL = "manoeuvres (found in the truth)"  # a recorded flight's (truth/maneuvers.py)


def turn_text(scenario: Scenario) -> str:
    """The shading's legend: the turn, the span of the runs' drawn turns, or a flight's found manoeuvres."""
    if scenario.is_recorded:
        return FOUND_LABEL
    return SPAN_LABEL if scenario.is_random else TURN_LABEL


def shade_maneuvers(ax: Axes, maneuvers: list[tuple[float, float]], label: bool = True, text: str = TURN_LABEL) -> None:
    for i, (start, end) in enumerate(maneuvers):
        ax.axvspan(
            start, max(end, start + 1e-9), color=MANOEUVRE_COLOR, zorder=0, label=text if (label and i == 0) else None
        )


SETTLE_S = 10.0  # the first seconds after initialisation are left out of the y range


def settled_limits(t: np.ndarray, values: list[np.ndarray], pad: float) -> tuple[float, float] | None:
    """Y limits spanning every curve after its first SETTLE_S seconds of estimates, so the
    initialisation transient does not flatten the rest (it is drawn, only clipped)."""
    pieces = []
    for v in values:
        finite = np.isfinite(v)
        if finite.any():
            start = t[finite][0] + SETTLE_S
            pieces.append(v[finite & (t >= start)])
    data = np.concatenate(pieces) if pieces else np.array([])
    if data.size == 0:
        return None
    low, high = float(data.min()), float(data.max())
    span = max(high - low, pad)
    return float(low - 0.15 * span), float(high + 0.15 * span)


def save(fig: Any, path: Path, rect: tuple[float, float, float, float] | None = None) -> None:
    """Render to memory, then write whole: a sweep's figures are written in place, and a
    process killed mid-write must not leave a truncated PNG. ``rect``: the part of the figure
    the panels fill (room left for a legend below them)."""
    fig.tight_layout(rect=rect)
    image = io.BytesIO()
    fig.savefig(image, dpi=DPI, format=path.suffix.lstrip(".") or "png")
    plt.close(fig)
    write_bytes_atomic(path, image.getvalue())


def finish(fig: Any, path: Path | None) -> Any:
    """Save and close (``path`` given), or hand the figure back for a notebook (``None``)."""
    if path is None:
        fig.tight_layout()
        return fig
    save(fig, path)
    return None


def with_label(style: dict[str, Any], label: str) -> dict[str, Any]:
    """``style`` with a legend label (typed as matplotlib's keyword arguments are)."""
    return {**style, "label": label}
