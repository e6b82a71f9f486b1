"""Convergence times, errors and consistency statistics (MODEL.md, "Convergence" and
"Consistency checks"; Bar-Shalom, Li, Kirubarajan 2001, ch. 5.4 and 11).

Parameters of the target: course ``atan2(vx, vy)`` (deg, [0, 360)), speed ``|v|`` (m/s,
3-D) and elevation ``atan2(Rz, Rxy)`` (deg) of the target as seen from the observer.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass

import numpy as np

from radar_ekf import portable
from radar_ekf.evaluation.phases import Intervals, maneuver_groups
from radar_ekf.geometry import FloatArray, wrap_180, wrap_360
from radar_ekf.stats import chi2_quantile

PARAMETERS: tuple[str, ...] = ("course", "speed", "elevation")
PHASES: tuple[str, ...] = ("before_maneuver", "after_maneuver")
UNITS = {"course": "deg", "speed": "m/s", "elevation": "deg"}


def target_parameters(state: FloatArray) -> dict[str, FloatArray]:
    """Course (deg, [0, 360)), speed (m/s) and elevation (deg) from states ``[..., 6]``:
    ``atan2(vx, vy)``, ``|v|`` and ``atan2(Rz, Rxy)`` written out component by component (the
    same floats as ``np.linalg.norm`` and geometry.cartesian_to_polar give, at half the cost: no
    range or bearing is computed, no strided reductions)."""
    vx, vy, vz = state[..., 0], state[..., 1], state[..., 2]
    rx, ry, rz = state[..., 3], state[..., 4], state[..., 5]
    return {
        "course": wrap_360(np.degrees(portable.arctan2(vx, vy))),
        "speed": np.sqrt(vx * vx + vy * vy + vz * vz),
        "elevation": np.degrees(portable.arctan2(rz, np.hypot(rx, ry))),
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
    estimate, a failed filter) counts as out of tolerance. ``phase`` (T,) marks the same
    samples for every run, (runs, T) each run's own (a drawn turn).
    """
    mask = np.broadcast_to(phase, errors.shape)
    steps = np.arange(t.size)
    has = mask.any(axis=1)
    bad = mask & ~(np.abs(errors) <= tolerance)
    any_bad = bad.any(axis=1)
    last_bad = t.size - 1 - np.argmax(bad[:, ::-1], axis=1)
    last_in = t.size - 1 - np.argmax(mask[:, ::-1], axis=1)
    # the first sample of the phase after its last out-of-tolerance one, else the phase's first
    after_bad = np.argmax(mask & (steps > last_bad[:, None]), axis=1)
    out = np.where(any_bad, t[after_bad], t[np.argmax(mask, axis=1)])
    out[(any_bad & (last_bad == last_in)) | ~has] = np.nan
    return np.asarray(out, dtype=float)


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


def convergence_by_run(
    t: FloatArray,
    errors: dict[str, FloatArray],
    tolerances: dict[str, float],
    t0: float,
    run_maneuvers: typing.Sequence[Intervals],
) -> dict[tuple[str, str], FloatArray]:
    """:func:`convergence_arrays` with each run's phases (:func:`phase_masks`) from its own
    manoeuvre times; NaN for a run whose phase has no sample."""
    groups = maneuver_groups(run_maneuvers)
    if len(groups) == 1:
        return convergence_arrays(t, errors, tolerances, phase_masks(t, t0, groups[0][0]))
    runs = len(run_maneuvers)
    phases = {name: np.zeros((runs, t.size), dtype=bool) for name in PHASES}
    for intervals, rows in groups:
        for name, mask in phase_masks(t, t0, intervals).items():
            phases[name][rows] = mask
    return convergence_arrays(t, errors, tolerances, phases)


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
    NaN where there is no estimate or P is not positive definite."""
    out = np.full(error.shape[0], np.nan)
    ok = np.isfinite(error).all(axis=-1) & np.isfinite(covariance).all(axis=(-2, -1))
    if ok.any():  # by Cholesky factors in a fixed order (portable.py): the same floats on any CPU
        out[ok] = portable.inverse_quadratic(covariance[ok], error[ok])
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


def detector_columns(
    t: FloatArray, window_sum: FloatArray, maneuver: np.ndarray, maneuvers: list[tuple[float, float]]
) -> DetectorColumns:
    """:class:`DetectorRates` of every run of ``window_sum`` and ``maneuver`` (runs, T) at once,
    all with the manoeuvres ``maneuvers``."""
    return detector_columns_by_run(t, window_sum, maneuver, [maneuvers] * window_sum.shape[0])


def detector_columns_by_run(
    t: FloatArray, window_sum: FloatArray, maneuver: np.ndarray, run_maneuvers: typing.Sequence[Intervals]
) -> DetectorColumns:
    """:class:`DetectorRates` of every run at once, each with its own manoeuvre times (a drawn
    turn: the delay is from its own start): before its first turn, inside any, after them."""
    runs = window_sum.shape[0]
    decided = np.isfinite(window_sum)
    first_start = np.array([intervals[0][0] if intervals else np.inf for intervals in run_maneuvers])[:, None]
    inside = np.zeros(window_sum.shape, dtype=bool)
    for intervals, rows in maneuver_groups(run_maneuvers):
        mask = np.zeros(t.size, dtype=bool)
        for start, end in intervals:
            mask |= (t >= start) & (t <= end)
        inside[rows] = mask
    before = decided & (t < first_start)
    after = decided & ~inside & (t >= first_start)
    delay = np.full(runs, np.nan)
    flagged_at_start = np.zeros(runs, dtype=bool)
    turning = np.isfinite(first_start[:, 0])
    hits = maneuver & (t >= first_start) & turning[:, None]
    hit = hits.any(axis=1)
    delay[hit] = t[np.argmax(hits[hit], axis=1)] - first_start[hit, 0]
    # The decision in force when the turn starts: that of the last sample before it.
    last_before = np.searchsorted(t, first_start[:, 0], side="left") - 1
    known = turning & (last_before >= 0)
    flagged_at_start[known] = maneuver[np.flatnonzero(known), last_before[known]]

    def share(mask: np.ndarray) -> FloatArray:
        count = mask.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, (maneuver & mask).sum(axis=1) / np.maximum(count, 1), np.nan)

    flagged_before = maneuver & before
    rises = np.diff(flagged_before.astype(np.int8), axis=1, prepend=0) == 1
    return DetectorColumns(
        decided_before=before.sum(axis=1),
        flagged_before=flagged_before.sum(axis=1),
        false_alarm_episodes=rises.sum(axis=1),
        detection_rate=share(inside & decided),
        detection_delay_s=delay,
        after_turn_flag_rate=share(after),
        flagged_at_start=flagged_at_start,
    )


@dataclass(frozen=True)
class DetectorColumns:
    """The :class:`DetectorRates` of many runs, one array (runs,) per field; a delay of NaN
    = never flagged."""

    decided_before: np.ndarray
    flagged_before: np.ndarray
    false_alarm_episodes: np.ndarray
    detection_rate: FloatArray
    detection_delay_s: FloatArray
    after_turn_flag_rate: FloatArray
    flagged_at_start: np.ndarray

    @property
    def runs(self) -> int:
        return int(self.decided_before.size)

    @property
    def false_alarm_rate(self) -> FloatArray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.decided_before > 0, self.flagged_before / np.maximum(self.decided_before, 1), np.nan)

    def pooled_false_alarm_rate(self) -> float:
        """Flagged share of the decided steps before the first manoeuvre, pooled over runs."""
        decided = int(self.decided_before.sum())
        return int(self.flagged_before.sum()) / decided if decided else float("nan")

    def row(self, i: int) -> DetectorRates:
        delay = float(self.detection_delay_s[i])
        return DetectorRates(
            int(self.decided_before[i]), float(self.false_alarm_rate[i]), int(self.false_alarm_episodes[i]),
            float(self.detection_rate[i]), None if math.isnan(delay) else delay, float(self.after_turn_flag_rate[i]),
            bool(self.flagged_at_start[i]),
        )  # fmt: skip

    @classmethod
    def concatenate(cls, parts: typing.Sequence[DetectorColumns]) -> DetectorColumns:
        names = [f.name for f in dataclasses.fields(cls)]
        return cls(**{n: np.concatenate([getattr(p, n) for p in parts]) for n in names})


def detector_rates(
    t: FloatArray, window_sum: FloatArray, maneuver: np.ndarray, maneuvers: list[tuple[float, float]]
) -> DetectorRates:
    """The :class:`DetectorRates` of one run."""
    return detector_columns(t, window_sum[None], maneuver[None], maneuvers).row(0)


def detection_delays(rates: DetectorColumns) -> tuple[FloatArray, float]:
    """Delays (s; NaN = never flagged) of the runs not already flagged when the turn started,
    and the share of runs that were: a false alarm still up at the start would read as a
    delay of 0, which says nothing of how fast the detector sees the turn."""
    fresh = ~rates.flagged_at_start
    share = 1.0 - int(fresh.sum()) / rates.runs if rates.runs else float("nan")
    return rates.detection_delay_s[fresh], share
