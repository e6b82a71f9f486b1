"""What every results folder shares: filter and phase labels, and the versions of the
libraries that made the numbers (recorded in run.json and compare.json)."""

from __future__ import annotations

import math
import platform
from importlib import metadata

import pandas as pd

from radar_ekf.experiments.single import ADAPTIVE, FIXED
from radar_ekf.scenario.random_fields import Value, draw_values, idle_paths
from radar_ekf.scenario.schema import Scenario
from radar_ekf.scenario.seeds import run_seed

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


def compare_head(name: str, source: str, command: list[str], runs: int, seed: int, engine: str) -> dict[str, object]:
    """The first keys of a compare.json, of one target or of a picture: what made the folder
    (results_folder.py reads ``kind`` and the scenario's name), from which file and how."""
    return {"kind": "compare", "scenario": {"name": name, "file": source}, "command": command, "runs": runs,
            "seed": seed, "engine": engine}  # fmt: skip


def recordings_json(scenario: Scenario) -> dict[str, object]:
    """``{"recordings": [...]}`` for a recorded target (each file, the format read and the
    columns of an open format read past, truth/recorded.recordings_read), else nothing."""
    from radar_ekf.scenario.recording import RecordedTarget
    from radar_ekf.truth.recorded import recordings_read

    target = scenario.target
    return {"recordings": recordings_read(target)} if isinstance(target, RecordedTarget) else {}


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


def fmt_seconds(x: float) -> str:
    """A time in s: whole seconds as they are (``5``, ``787``), others to 3 significant digits
    below 100 s (``5.74``) and to the second above (``271``)."""
    if float(x).is_integer():
        return f"{x:g}"
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}"


def randomness_sentence(scenario: Scenario) -> str:
    """What a random scenario draws for each run (empty for a fixed one), for a report's opening."""
    if not scenario.is_random:
        return ""
    drawn = "; ".join(f"`{f.dotted}` ~ {f.describe()}" for f in scenario.random_fields)
    turns = ", from its own turn" if scenario.target.maneuvers else ""
    return (f" **The scenario is random:** each run draws {drawn} (from a stream of its own seed; runs.csv or "
            f"draws.csv lists the values). Phases, convergence times, detection delays and bounds are each "
            f"run's own{turns}.")  # fmt: skip


def fmt_drawn(values: dict[str, Value]) -> str:
    """``target.maneuvers[0].start_s = 274.5, ...``: one run's draws."""
    return ", ".join(f"`{path}` = {v:.4g}" if isinstance(v, float) else f"`{path}` = {v}" for path, v in values.items())


def draws_frame(scenario: Scenario, runs: int, prefix: tuple[int, ...] = ()) -> pd.DataFrame:
    """One row per run, one column per drawn field (its dotted path): each run's draws, made
    again from its seed (random_fields.draw_values: the values its simulation used); empty
    (NaN) where the run does not use its draw (the window of a flight it does not fly)."""
    fields = scenario.random_fields
    columns: dict[str, list[Value]] = {f.dotted: [] for f in fields}
    flight = getattr(scenario.target, "flight", None)
    for i in range(runs):
        values = draw_values(fields, run_seed(scenario.seed, i, prefix))
        idle = idle_paths(values, flight)
        for f in fields:
            columns[f.dotted].append(math.nan if f.path in idle else values[f.path])
    return pd.DataFrame({"run": range(runs), **columns})
