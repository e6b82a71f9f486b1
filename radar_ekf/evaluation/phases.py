"""The phases of a run (before, during and after its manoeuvres) as sample masks, and runs
grouped by their manoeuvre times: one group when the scenario fixes the target, one per run
when its turn is drawn (scenario/random_fields.py). Pure functions of arrays."""

from __future__ import annotations

import typing

import numpy as np

from radar_ekf.geometry import FloatArray

Intervals = list[tuple[float, float]]  # (start, end) of each manoeuvre of a run


PHASE_NAMES = ("before", "during", "after")  # of phase_step_masks (compare.csv's phases)


SETTLE_STEPS = 20  # phase RMSEs and consistency start after the first 20 estimates (initial transient)


def phase_step_masks(t: FloatArray, t0: float, maneuvers: Intervals) -> dict[str, np.ndarray]:
    """Samples of the three phases after the first ``SETTLE_STEPS`` estimates: ``before`` the
    first manoeuvre starts, ``during`` any manoeuvre, ``after`` the first one started and
    outside every manoeuvre. Without manoeuvres everything is ``before``."""
    settled = settled_steps(t, t0)
    inside = np.zeros(t.size, dtype=bool)
    for start, end in maneuvers:
        inside |= (t >= start) & (t <= end)
    first = maneuvers[0][0] if maneuvers else np.inf
    return {
        "before": settled & (t < first),
        "during": settled & inside,
        "after": settled & ~inside & (t >= first),
    }


def settled_steps(t: FloatArray, t0: float) -> np.ndarray:
    """Samples after the first ``SETTLE_STEPS`` estimates from ``t0`` on."""
    started = t > t0
    return started & (np.cumsum(started) > SETTLE_STEPS)


def maneuver_groups(run_maneuvers: typing.Sequence[Intervals]) -> list[tuple[Intervals, np.ndarray]]:
    """The runs grouped by their manoeuvre times, each group's rows in run order: one group when
    the scenario fixes the target, one per run when its turn is drawn (random_fields.py)."""
    groups: dict[tuple[tuple[float, float], ...], list[int]] = {}
    for n, intervals in enumerate(run_maneuvers):
        groups.setdefault(tuple(intervals), []).append(n)
    return [(list(key), np.asarray(rows, dtype=np.int64)) for key, rows in groups.items()]


def run_phase_masks(t: FloatArray, t0: float, run_maneuvers: typing.Sequence[Intervals]) -> dict[str, np.ndarray]:
    """:func:`phase_step_masks` of each run (runs, T), from its own manoeuvre times."""
    out = {name: np.zeros((len(run_maneuvers), t.size), dtype=bool) for name in PHASE_NAMES}
    for intervals, rows in maneuver_groups(run_maneuvers):
        for name, mask in phase_step_masks(t, t0, intervals).items():
            out[name][rows] = mask
    return out
