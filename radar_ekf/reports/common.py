"""What every results folder shares: filter and phase labels, and the versions of the
libraries that made the numbers (recorded in run.json and compare.json)."""

from __future__ import annotations

import math
import platform
from importlib import metadata

from radar_ekf.experiments.single import ADAPTIVE, FIXED

FILTER_LABELS = {ADAPTIVE: "Adaptive Q", FIXED: "Fixed Q"}


PHASE_LABELS = {"before_maneuver": "Before the manoeuvre", "after_maneuver": "After the manoeuvre starts"}


LIBRARIES = ("filterpy", "numpy", "scipy", "pandas", "matplotlib", "pydantic", "PyYAML", "click")


def library_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def fmt_num(x: float, digits: int = 3) -> str:
    """A number for a Markdown cell: thousands separated from 1000 on, else `digits` significant digits."""
    if x is None or not math.isfinite(x):
        return "–"
    if abs(x) >= 1000:
        return f"{x:,.0f}"
    return f"{x:.{digits}g}"


def fmt_pct(x: float) -> str:
    """A share as a percentage: one decimal, or two significant digits below 1 %."""
    if not math.isfinite(x):
        return "–"
    return f"{100 * x:.2g} %" if 0 < 100 * x < 1 else f"{100 * x:.1f} %"
