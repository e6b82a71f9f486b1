"""Convergence times, errors and consistency statistics (MODEL.md, "Convergence" and
"Consistency checks"; Bar-Shalom, Li, Kirubarajan 2001, ch. 5.4 and 11).

Parameters of the target: course ``atan2(vx, vy)`` (deg, [0, 360)), speed ``|v|`` (m/s,
3-D) and elevation ``atan2(Rz, Rxy)`` (deg) of the target as seen from the observer.
"""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass

import numpy as np

from radar_ekf.geometry import FloatArray, cartesian_to_polar, course_of, speed_of, wrap_180, wrap_360
from radar_ekf.stats import chi2_quantile, chi2_quantile_array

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


def parameter_sigmas(state: FloatArray, covariance: FloatArray) -> dict[str, FloatArray]:
    """1-sigma of course (deg), speed (m/s) and elevation (deg) from P, to first order:
    ``sigma^2 = J P J^T`` with ``d|v|/dv = v / |v|``, ``dc/d(vx, vy) = (vy, -vx) / vxy^2`` and
    ``dE/dr`` as the third row of H (MODEL.md)."""
    v, r = state[..., :3], state[..., 3:6]
    jac = np.zeros((*state.shape[:-1], 3, 6))
    with np.errstate(invalid="ignore", divide="ignore"):
        vxy2 = v[..., 0] ** 2 + v[..., 1] ** 2
        jac[..., 0, 0] = v[..., 1] / vxy2
        jac[..., 0, 1] = -v[..., 0] / vxy2
        jac[..., 1, :3] = v / np.linalg.norm(v, axis=-1, keepdims=True)
        rxy2 = r[..., 0] ** 2 + r[..., 1] ** 2
        rxy = np.sqrt(rxy2)
        r2 = rxy2 + r[..., 2] ** 2
        jac[..., 2, 3] = -r[..., 0] * r[..., 2] / (r2 * rxy)
        jac[..., 2, 4] = -r[..., 1] * r[..., 2] / (r2 * rxy)
        jac[..., 2, 5] = rxy / r2
        variance = np.einsum("...ij,...jk,...ik->...i", jac, covariance, jac)
    sigma = np.sqrt(np.maximum(variance, 0.0))
    return {"course": np.degrees(sigma[..., 0]), "speed": sigma[..., 1], "elevation": np.degrees(sigma[..., 2])}


def parameter_errors(estimate: dict[str, FloatArray], truth: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """Estimate minus truth; the course error wrapped to (-180, 180]."""
    return {
        "course": wrap_180(estimate["course"] - truth["course"]),
        "speed": estimate["speed"] - truth["speed"],
        "elevation": estimate["elevation"] - truth["elevation"],
    }


def convergence_times(t: FloatArray, errors: FloatArray, tolerance: float, phase: np.ndarray) -> FloatArray:
    """Convergence time of each row of ``errors`` (runs x samples) in the samples ``phase``
    marks: the time from which ``|error| <= tolerance`` holds to the end of the phase.

    If the error never leaves tolerance in the phase the answer is the phase's first sample
    (for the phase after the manoeuvre: the turn's start, MODEL.md); if it is out of tolerance
    at the phase's last sample the parameter has not converged: NaN. A NaN error (no
    estimate, a failed filter) counts as out of tolerance.
    """
    idx = np.flatnonzero(phase)
    out = np.full(errors.shape[0], np.nan)
    if idx.size == 0:
        return out
    outside = ~(np.abs(errors[:, idx]) <= tolerance)
    any_outside = outside.any(axis=1)
    last_bad = idx.size - 1 - np.argmax(outside[:, ::-1], axis=1)
    after_last_bad = t[idx[np.minimum(last_bad + 1, idx.size - 1)]]
    out[:] = np.where(any_outside, after_last_bad, t[idx[0]])
    out[any_outside & (last_bad == idx.size - 1)] = np.nan
    return out


def phase_masks(t: FloatArray, t0: float, maneuvers: list[tuple[float, float]]) -> dict[str, np.ndarray]:
    """Samples after the filter's start ``t0`` and before the first manoeuvre starts, and
    from its start to the end of the run. Without manoeuvres the whole run is the "before"
    phase and "after" is empty."""
    first_start = maneuvers[0][0] if maneuvers else np.inf
    started = t > t0
    return {
        "before_maneuver": started & (t < first_start),
        "after_maneuver": started & (t >= first_start),
    }


@dataclass(frozen=True)
class ConvergenceRow:
    filter: str
    phase: str
    parameter: str
    tolerance: float
    converged_at_s: float | None


def convergence_arrays(
    t: FloatArray,
    errors: dict[str, FloatArray],
    tolerances: dict[str, float],
    phases: dict[str, np.ndarray],
) -> dict[tuple[str, str], FloatArray]:
    """Convergence times (runs,) per (phase, parameter) for errors of shape (runs, T), then
    "solution": the latest of the parameters' times, NaN if any has not converged (Table 2).
    Phases with no sample are left out."""
    out: dict[tuple[str, str], FloatArray] = {}
    for phase_name, mask in phases.items():
        if not mask.any():
            continue
        times = [convergence_times(t, errors[name], tolerances[name], mask) for name in PARAMETERS]
        for name, values in zip(PARAMETERS, times, strict=True):
            out[(phase_name, name)] = values
        stacked = np.stack(times)
        # np.max propagates NaN: a solution needs every parameter converged.
        out[(phase_name, "solution")] = np.max(stacked, axis=0)
    return out


def convergence_table(
    filter_name: str,
    t: FloatArray,
    errors: dict[str, FloatArray],
    tolerances: dict[str, float],
    phases: dict[str, np.ndarray],
) -> list[ConvergenceRow]:
    """:func:`convergence_arrays` of one run as rows; ``None`` = not converged."""
    arrays = convergence_arrays(t, {k: v[None, :] for k, v in errors.items()}, tolerances, phases)
    rows = []
    for (phase_name, name), values in arrays.items():
        value = float(values[0])
        rows.append(
            ConvergenceRow(
                filter_name, phase_name, name, tolerances.get(name, float("nan")), None if np.isnan(value) else value
            )
        )
    return rows


def time_quantiles(values: np.ndarray) -> dict[str, float | None]:
    """Median, p10 and p90 of times over runs where NaN = "never" (not converged, not
    detected) ranks above every time, so a quantile that lands on such a run is ``None``;
    and the share of runs with a time. ``inverted_cdf``: every quantile is an observed time."""
    ranked = np.where(np.isnan(values), np.inf, values)
    p10, p50, p90 = np.quantile(ranked, [0.1, 0.5, 0.9], method="inverted_cdf")

    def finite(x: float) -> float | None:
        return None if math.isinf(x) else float(x)

    return {
        "median_s": finite(p50),
        "p10_s": finite(p10),
        "p90_s": finite(p90),
        "converged_fraction": float(np.mean(np.isfinite(values))),
    }


def nees(error: FloatArray, covariance: FloatArray) -> FloatArray:
    """Normalised estimation error squared ``e^T P^-1 e`` per row (Bar-Shalom 5.4.2);
    NaN where there is no estimate."""
    out = np.full(error.shape[0], np.nan)
    ok = np.isfinite(error).all(axis=-1) & np.isfinite(covariance).all(axis=(-2, -1))
    if not ok.any():
        return out
    try:
        solved = np.linalg.solve(covariance[ok], error[ok][..., None])[..., 0]
        out[ok] = np.einsum("ij,ij->i", error[ok], solved)
    except np.linalg.LinAlgError:  # a singular P somewhere: NaN there, the rest as usual
        for k in np.flatnonzero(ok):
            try:
                out[k] = float(error[k] @ np.linalg.solve(covariance[k], error[k]))
            except np.linalg.LinAlgError:
                out[k] = np.nan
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
    turn's start, minus that start (None if never flagged); ``flagged_at_start``: a false alarm
    was already up when the turn started (the delay is then 0 and says nothing of the
    detector's speed: compare leaves such runs out of its delay statistics).
    ``after_turn_flag_rate``: share of steps after the turns end that are flagged (the filter
    catching up, not false alarms in the strict sense).
    """

    decided_before: int
    false_alarm_rate: float
    false_alarm_episodes: int
    detection_rate: float
    detection_delay_s: float | None
    after_turn_flag_rate: float
    flagged_at_start: bool = False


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
    flagged_at_start = False
    if maneuvers:
        hits = np.flatnonzero(maneuver & (t >= first_start))
        delay = float(t[hits[0]] - first_start) if hits.size else None
        # The decision in force when the turn starts: that of the last sample before it.
        before_start = np.flatnonzero(t < first_start)
        flagged_at_start = bool(before_start.size and maneuver[before_start[-1]])

    def share(mask: np.ndarray) -> float:
        return float(maneuver[mask].mean()) if mask.any() else float("nan")

    flagged_before = (maneuver & before).astype(int)
    episodes = int(np.count_nonzero(np.diff(np.concatenate(([0], flagged_before))) == 1))
    return DetectorRates(
        int(before.sum()), share(before), episodes, share(inside & decided), delay, share(after), flagged_at_start
    )


def _mean_over_runs(values: FloatArray, valid: np.ndarray) -> FloatArray:
    count = valid.sum(axis=0)
    total = np.where(valid, values, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def step_statistics(
    truth_state: FloatArray,
    x: FloatArray,
    nees_values: FloatArray,
    nis_values: FloatArray,
    maneuver: np.ndarray,
    errors: dict[str, FloatArray],
    probability: float = 0.95,
) -> dict[str, FloatArray]:
    """Per-step statistics over runs (axis 0 = runs, axis 1 = samples): RMSE of position,
    velocity and of the three parameters, ANEES and ANIS with their two-sided chi-square
    bounds for the number of runs that have an estimate at that step (Bar-Shalom 5.4.2), and
    the share of runs the detector flags."""
    valid = np.isfinite(x[..., 0])
    runs = valid.sum(axis=0)
    position = np.sum((x[..., 3:] - truth_state[..., 3:]) ** 2, axis=-1)
    velocity = np.sum((x[..., :3] - truth_state[..., :3]) ** 2, axis=-1)
    out: dict[str, FloatArray] = {
        "runs": runs.astype(float),
        "position_rmse_m": np.sqrt(_mean_over_runs(position, valid)),
        "velocity_rmse_mps": np.sqrt(_mean_over_runs(velocity, valid)),
    }
    for name in PARAMETERS:
        unit = "deg" if UNITS[name] == "deg" else "mps"
        out[f"{name}_rmse_{unit}"] = np.sqrt(_mean_over_runs(errors[name] ** 2, valid))
    tail = (1.0 - probability) / 2.0
    safe_runs = np.maximum(runs, 1)
    for label, values, dof in (("anees", nees_values, 6), ("anis", nis_values, 3)):
        ok = valid & np.isfinite(values)
        out[label] = _mean_over_runs(values, ok)
        count = np.maximum(ok.sum(axis=0), 1)
        out[f"{label}_low"] = np.where(runs > 0, chi2_quantile_array(tail, count * dof) / count, np.nan)
        out[f"{label}_high"] = np.where(runs > 0, chi2_quantile_array(1 - tail, count * dof) / count, np.nan)
    out["flag_rate"] = np.where(runs > 0, np.where(valid, maneuver, False).sum(axis=0) / safe_runs, np.nan)
    return out


def detection_delays(rates: typing.Sequence[DetectorRates]) -> tuple[FloatArray, float]:
    """Delays (s; NaN = never flagged) of the runs not already flagged when the turn started,
    and the share of runs that were: a false alarm still up at the start would read as a
    delay of 0, which says nothing of how fast the detector sees the turn."""
    fresh = [r for r in rates if not r.flagged_at_start]
    delays = np.array([np.nan if r.detection_delay_s is None else r.detection_delay_s for r in fresh])
    return delays, 1.0 - len(fresh) / len(rates) if rates else float("nan")
