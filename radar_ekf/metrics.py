"""Convergence times, errors and consistency statistics (MODEL.md, "Convergence" and
"Consistency checks"; Bar-Shalom, Li, Kirubarajan 2001, ch. 5.4 and 11).

Parameters of the target: course ``atan2(vx, vy)`` (deg, [0, 360)), speed ``|v|`` (m/s,
3-D) and elevation ``atan2(Rz, Rxy)`` (deg) of the target as seen from the observer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf.geometry import FloatArray, cartesian_to_polar, course_of, speed_of, wrap_180, wrap_360
from radar_ekf.stats import chi2_quantile

PARAMETERS: tuple[str, ...] = ("course", "speed", "elevation")
PHASES: tuple[str, ...] = ("before_maneuver", "after_maneuver")
UNITS = {"course": "deg", "speed": "m/s", "elevation": "deg"}


def target_parameters(state: FloatArray) -> dict[str, FloatArray]:
    """Course (deg, [0, 360)), speed (m/s) and elevation (deg) from states ``[..., 6]``."""
    return {
        "course": wrap_360(np.degrees(course_of(state[..., :3]))),
        "speed": speed_of(state[..., :3]),
        "elevation": np.degrees(cartesian_to_polar(state[..., 3:6])[..., 2]),
    }


def parameter_errors(estimate: dict[str, FloatArray], truth: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """Estimate minus truth; the course error wrapped to (-180, 180]."""
    return {
        "course": wrap_180(estimate["course"] - truth["course"]),
        "speed": estimate["speed"] - truth["speed"],
        "elevation": estimate["elevation"] - truth["elevation"],
    }


def convergence_time(t: FloatArray, error: FloatArray, tolerance: float, phase: np.ndarray) -> float | None:
    """The time from which ``|error| <= tolerance`` holds to the end of the phase.

    ``phase`` marks the phase's samples that carry an estimate. If the error never leaves
    tolerance in the phase the answer is the phase's first such sample (for the phase after
    the manoeuvre: the turn's start, MODEL.md); if it is out of tolerance at the phase's last
    sample the parameter has not converged and the answer is ``None``.
    """
    idx = np.flatnonzero(phase)
    if idx.size == 0:
        return None
    outside = np.abs(error[idx]) > tolerance
    if not outside.any():
        return float(t[idx[0]])
    last_bad = int(np.flatnonzero(outside)[-1])
    if last_bad == idx.size - 1:
        return None
    return float(t[idx[last_bad + 1]])


def phase_masks(t: FloatArray, estimated: np.ndarray, maneuvers: list[tuple[float, float]]) -> dict[str, np.ndarray]:
    """Samples before the first manoeuvre starts, and from its start to the end of the run.
    Without manoeuvres the whole run is the "before" phase and "after" is empty."""
    first_start = maneuvers[0][0] if maneuvers else np.inf
    return {
        "before_maneuver": estimated & (t < first_start),
        "after_maneuver": estimated & (t >= first_start),
    }


@dataclass(frozen=True)
class ConvergenceRow:
    filter: str
    phase: str
    parameter: str
    tolerance: float
    converged_at_s: float | None


def convergence_table(
    filter_name: str,
    t: FloatArray,
    errors: dict[str, FloatArray],
    tolerances: dict[str, float],
    phases: dict[str, np.ndarray],
) -> list[ConvergenceRow]:
    """Convergence per phase and parameter, then "solution": the latest of the parameters'
    times, or ``None`` if any of them has not converged (paper, Table 2)."""
    rows: list[ConvergenceRow] = []
    for phase_name, mask in phases.items():
        if not mask.any():
            continue
        times = []
        for name in PARAMETERS:
            at = convergence_time(t, errors[name], tolerances[name], mask)
            times.append(at)
            rows.append(ConvergenceRow(filter_name, phase_name, name, tolerances[name], at))
        solution = None if any(x is None for x in times) else max(x for x in times if x is not None)
        rows.append(ConvergenceRow(filter_name, phase_name, "solution", float("nan"), solution))
    return rows


def nees(error: FloatArray, covariance: FloatArray) -> FloatArray:
    """Normalised estimation error squared ``e^T P^-1 e`` per row (Bar-Shalom 5.4.2);
    NaN where there is no estimate."""
    out = np.full(error.shape[0], np.nan)
    ok = np.isfinite(error).all(axis=-1)
    if ok.any():
        solved = np.linalg.solve(covariance[ok], error[ok][..., None])[..., 0]
        out[ok] = np.einsum("ij,ij->i", error[ok], solved)
    return out


def mean_chi2_band(dof: int, samples: int, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided ``probability`` interval of the mean of ``samples`` independent chi-square
    values with ``dof`` degrees of freedom: ``[chi2.ppf(a/2, N dof)/N, chi2.ppf(1-a/2, N dof)/N]``
    (Bar-Shalom 5.4.2; MODEL.md, "Consistency checks")."""
    tail = (1.0 - probability) / 2.0
    return chi2_quantile(tail, samples * dof) / samples, chi2_quantile(1.0 - tail, samples * dof) / samples


@dataclass(frozen=True)
class DetectorRates:
    """Detector behaviour against the truth's manoeuvre intervals.

    ``false_alarm_rate``: share of decided steps before the first manoeuvre that are flagged
    (expect about alpha). ``false_alarm_episodes``: runs of consecutive flags among those (one
    excursion of the window sum raises several flags in a row). ``detection_rate``: share of steps
    inside the turns that are flagged. ``detection_delay_s``: first flag at or after the first
    turn's start, minus that start (None if never flagged). ``after_turn_flag_rate``: share of steps after the
    turns end that are flagged (the filter catching up, not false alarms in the strict sense).
    """

    decided_before: int
    false_alarm_rate: float
    false_alarm_episodes: int
    detection_rate: float
    detection_delay_s: float | None
    after_turn_flag_rate: float


def detector_rates(
    t: FloatArray, window_sum: FloatArray, maneuver: np.ndarray, maneuvers: list[tuple[float, float]]
) -> DetectorRates:
    decided = np.isfinite(window_sum)
    first_start = maneuvers[0][0] if maneuvers else np.inf
    before = decided & (t < first_start)
    inside = np.zeros(t.size, dtype=bool)
    for start, end in maneuvers:
        inside |= (t >= start) & (t <= end)
    after = decided & ~inside & (t >= first_start)
    delay = None
    if maneuvers:
        hits = np.flatnonzero(maneuver & (t >= first_start))
        delay = float(t[hits[0]] - first_start) if hits.size else None

    def share(mask: np.ndarray) -> float:
        return float(maneuver[mask].mean()) if mask.any() else float("nan")

    flagged_before = (maneuver & before).astype(int)
    episodes = int(np.count_nonzero(np.diff(np.concatenate(([0], flagged_before))) == 1))
    return DetectorRates(int(before.sum()), share(before), episodes, share(inside & decided), delay, share(after))
