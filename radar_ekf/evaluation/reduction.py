"""Bounded-memory reduction of Monte Carlo runs: per-step statistics that fill chunk by chunk.

A Monte Carlo batch goes through in chunks of runs; what survives a chunk is reduced here to
arrays of one row per sample (or one value per run), never runs x samples. Two rules make the
result independent of the chunk size:

- sums over runs are taken in run order, one run after the other (:func:`add_in_run_order`),
  so chunking cannot change a digit: the sum of runs 0..N-1 is the same float whether they
  came in one chunk or in a hundred;
- per-step quantiles over runs come from fixed-bin histograms (:class:`ProbabilityHistograms`),
  whose integer counts add exactly in any order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.evaluation.metrics import PARAMETERS, UNITS
from radar_ekf.evaluation.phases import PHASE_NAMES
from radar_ekf.geometry import FloatArray
from radar_ekf.stats import chi2_quantile_array


def add_in_run_order(total: FloatArray, rows: FloatArray) -> None:
    """``total += rows[0] + rows[1] + ...`` in place, the runs added one after the other:
    ``((total + r0) + r1) + ...``. ``rows`` (runs, T) is a temporary of the caller's; it is
    overwritten. numpy reduces axis 0 of a C-ordered array of two or more columns run by run
    (no pairwise blocking across rows), which tests/unit/evaluation/test_reduction.py checks against an
    explicit loop; a single column it sums pairwise, so that case is added row by row here."""
    if rows.shape[0] == 0:
        return
    if rows.ndim < 2 or rows.shape[1] < 2:  # a single column is reduced pairwise: add one by one
        for row in rows.reshape(rows.shape[0], -1):
            total += row
        return
    rows = np.ascontiguousarray(rows)
    rows[0] += total
    np.sum(rows, axis=0, out=total)


def squared_errors(truth_state: FloatArray, x: FloatArray, errors: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """Squared position and velocity errors (m^2, (m/s)^2) and squared parameter errors, (runs, T)."""
    d = x - truth_state  # summed as np.sum(d**2, axis=-1) would: ((d0^2 + d1^2) + d2^2)
    return {
        "position": d[..., 3] * d[..., 3] + d[..., 4] * d[..., 4] + d[..., 5] * d[..., 5],
        "velocity": d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2],
        **{name: errors[name] * errors[name] for name in PARAMETERS},
    }


def _mean_where(total: FloatArray, count: np.ndarray) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


@dataclass
class StepSums:
    """Running per-step sums over runs of squared errors, NEES and NIS, and flag counts:
    what :meth:`statistics` turns into RMSEs, ANEES/ANIS with their chi-square bands and the
    detector's flag rate (Bar-Shalom, Li, Kirubarajan 2001, sec. 5.4.2)."""

    steps: int
    runs: np.ndarray = field(init=False)  # runs with an estimate at each step
    squared: dict[str, FloatArray] = field(init=False)  # sum of squared errors where estimated
    consistency: dict[str, tuple[FloatArray, np.ndarray]] = field(init=False)  # (sum, count) of NEES, NIS
    flags: np.ndarray = field(init=False)

    SQUARED = ("position", "velocity", *PARAMETERS)

    def __post_init__(self) -> None:
        self.runs = np.zeros(self.steps, dtype=np.int64)
        self.squared = {name: np.zeros(self.steps) for name in self.SQUARED}
        self.consistency = {
            name: (np.zeros(self.steps), np.zeros(self.steps, dtype=np.int64)) for name in ("anees", "anis")
        }
        self.flags = np.zeros(self.steps, dtype=np.int64)

    def add(
        self,
        valid: np.ndarray,
        squared: dict[str, FloatArray],
        nees_values: FloatArray,
        nis_values: FloatArray,
        maneuver: np.ndarray,
    ) -> None:
        """Add a chunk of runs (axis 0 = runs, axis 1 = samples): which hold an estimate, their
        :func:`squared_errors`, NEES, NIS and the detector's flags."""
        self.runs += valid.sum(axis=0)
        for name in self.SQUARED:
            values = squared[name]
            add_in_run_order(self.squared[name], np.where(valid, values, 0.0))
        for name, values in (("anees", nees_values), ("anis", nis_values)):
            ok = valid & np.isfinite(values)
            total, count = self.consistency[name]
            add_in_run_order(total, np.where(ok, values, 0.0))
            count += ok.sum(axis=0)
        self.flags += (valid & maneuver).sum(axis=0)

    def pooled_rmse(self, name: str, mask: np.ndarray) -> float:
        """sqrt of the mean squared error over every run and the masked steps (runs without an
        estimate there, failed ones included, left out: they are counted as diverged)."""
        count = int(self.runs[mask].sum())
        return math.sqrt(float(self.squared[name][mask].sum()) / count) if count else float("nan")

    def statistics(self, probability: float = 0.95) -> dict[str, FloatArray]:
        """Per-step RMSE of position, velocity and the three parameters; ANEES and ANIS with
        their two-sided ``probability`` chi-square bounds for the number of runs that have a
        value at that step; the share of runs the detector flags."""
        runs = self.runs
        out: dict[str, FloatArray] = {
            "runs": runs.astype(float),
            "position_rmse_m": np.sqrt(_mean_where(self.squared["position"], runs)),
            "velocity_rmse_mps": np.sqrt(_mean_where(self.squared["velocity"], runs)),
        }
        for name in PARAMETERS:
            unit = "deg" if UNITS[name] == "deg" else "mps"
            out[f"{name}_rmse_{unit}"] = np.sqrt(_mean_where(self.squared[name], runs))
        tail = (1.0 - probability) / 2.0
        for label, dof in (("anees", 6), ("anis", 3)):
            total, count = self.consistency[label]
            out[label] = _mean_where(total, count)
            safe = np.maximum(count, 1)
            out[f"{label}_low"] = np.where(runs > 0, chi2_quantile_array(tail, safe * dof) / safe, np.nan)
            out[f"{label}_high"] = np.where(runs > 0, chi2_quantile_array(1 - tail, safe * dof) / safe, np.nan)
        out["flag_rate"] = np.where(runs > 0, self.flags / np.maximum(runs, 1), np.nan)
        return out


PROBABILITY_BINS = 1000  # histogram bins on [0, 1]: quantiles within half a bin, 0.0005


@dataclass
class ProbabilityHistograms:
    """Per step and model, the distribution over runs of a probability (an IMM's mode
    probabilities), in ``PROBABILITY_BINS`` equal bins on [0, 1], plus its running sum.

    Memory is steps x models x bins counts (4 kB per step and model: 6.4 MB for s2's two-model
    IMM, 86 MB for a 3-hour run at 1 s), whatever the number of runs. A quantile is numpy's
    default linear one between two order statistics, each read as the midpoint of the bin that
    holds it: within ``0.5 / PROBABILITY_BINS`` of the exact quantile."""

    steps: int
    models: int
    counts: np.ndarray = field(init=False)
    total: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        self.counts = np.zeros((self.steps, self.models, PROBABILITY_BINS), dtype=np.int32)  # <= 1e6 runs
        self.total = np.zeros((self.steps, self.models))

    def add(self, probability: FloatArray) -> None:
        """Add a chunk ``(runs, steps, models)``; NaN (no estimate yet) is left out."""
        ok = np.isfinite(probability)
        rows = np.where(ok, probability, 0.0)
        bins = np.minimum((np.clip(rows, 0.0, 1.0) * PROBABILITY_BINS).astype(np.int64), PROBABILITY_BINS - 1)
        cell = np.broadcast_to(np.arange(self.steps * self.models).reshape(self.steps, self.models), ok.shape)
        flat = cell[ok] * PROBABILITY_BINS + bins[ok]
        counts = self.counts.reshape(-1)
        if flat.size < counts.size // 8:  # a small chunk: touch only its bins (cost per value)
            np.add.at(counts, flat, 1)
        else:  # a large one: one pass over every bin (cost per bin, 5x less per value)
            counts += np.bincount(flat, minlength=counts.size).astype(np.int32)
        add_in_run_order(self.total.reshape(-1), rows.reshape(rows.shape[0], -1))  # overwrites rows

    @property
    def count(self) -> np.ndarray:
        return np.asarray(self.counts.sum(axis=-1))

    def mean(self) -> FloatArray:
        return _mean_where(self.total, self.count)

    def order_statistic(self, k: np.ndarray) -> FloatArray:
        """The ``k``-th smallest value (0-based, per step and model), as its bin's midpoint."""
        cumulative = np.cumsum(self.counts, axis=-1)
        index = np.argmax(cumulative > k[..., None], axis=-1)
        return np.asarray((index + 0.5) / PROBABILITY_BINS)

    def quantile(self, q: float) -> FloatArray:
        """Per step and model, numpy's default (linear) ``q`` quantile over the runs with a
        value: ``x(j) + (h - j) (x(j+1) - x(j))``, ``h = (n - 1) q``, ``j = floor(h)``, with the
        order statistics ``x`` read from the bins (NaN where no run has a value)."""
        count = self.count
        h = np.maximum(count - 1, 0) * q
        j = np.floor(h).astype(np.int64)
        low = self.order_statistic(j)
        high = self.order_statistic(np.minimum(j + 1, np.maximum(count - 1, 0)))
        return np.where(count > 0, low + (h - j) * (high - low), np.nan)


@dataclass
class PhaseSums:
    """Per phase (before, during, after the manoeuvre) and step, running sums over the runs in
    that phase at that step of the squared position and velocity errors, and of the same over
    the cells a bound covers beside the bound's own square: the pooled RMSE of a phase and its
    ratio to a bound (compare.csv) when each run has phases of its own (a drawn turn). Added in
    run order like :class:`StepSums`; with phases shared by every run the pooled RMSE is the
    same float as ``StepSums.pooled_rmse`` over the phase's steps."""

    steps: int
    bound_names: tuple[str, ...] = ()
    in_phase: dict[str, np.ndarray] = field(init=False)  # steps where some run is in the phase
    count: dict[str, np.ndarray] = field(init=False)  # runs estimated and in the phase, per step
    squared: dict[tuple[str, str], FloatArray] = field(init=False)  # (phase, position|velocity)
    covered: dict[tuple[str, str], np.ndarray] = field(init=False)  # (phase, bound): cells it covers
    bounded: dict[tuple[str, str, str], FloatArray] = field(init=False)  # (phase, bound, error|bound_quantity)

    QUANTITIES = ("position", "velocity")

    def __post_init__(self) -> None:
        self.in_phase = {p: np.zeros(self.steps, dtype=bool) for p in PHASE_NAMES}
        self.count = {p: np.zeros(self.steps, dtype=np.int64) for p in PHASE_NAMES}
        self.squared = {(p, q): np.zeros(self.steps) for p in PHASE_NAMES for q in self.QUANTITIES}
        self.covered = {(p, b): np.zeros(self.steps, dtype=np.int64) for p in PHASE_NAMES for b in self.bound_names}
        self.bounded = {(p, b, f"{w}_{q}"): np.zeros(self.steps) for p in PHASE_NAMES for b in self.bound_names
                        for w in ("error", "bound") for q in self.QUANTITIES}  # fmt: skip

    def add(
        self,
        valid: np.ndarray,
        squared: dict[str, FloatArray],
        phases: dict[str, np.ndarray],
        bounds: dict[str, tuple[FloatArray, FloatArray]],
    ) -> None:
        """A chunk: which cells hold an estimate (runs, T), their :func:`squared_errors`, each
        run's phase masks (runs, T) and each bound's (position, velocity) per cell (runs, T)."""
        for phase in PHASE_NAMES:
            cells = valid & phases[phase]
            self.in_phase[phase] |= phases[phase].any(axis=0)
            self.count[phase] += cells.sum(axis=0)
            for q in self.QUANTITIES:
                add_in_run_order(self.squared[(phase, q)], np.where(cells, squared[q], 0.0))
            for name in self.bound_names:
                position, velocity = bounds[name]
                inside = cells & np.isfinite(position) & np.isfinite(velocity)
                self.covered[(phase, name)] += inside.sum(axis=0)
                for q, bound in zip(self.QUANTITIES, (position, velocity), strict=True):
                    add_in_run_order(self.bounded[(phase, name, f"error_{q}")], np.where(inside, squared[q], 0.0))
                    add_in_run_order(self.bounded[(phase, name, f"bound_{q}")], np.where(inside, bound * bound, 0.0))

    def pooled_rmse(self, phase: str, quantity: str) -> float:
        """sqrt of the mean squared error over every cell (run, step) in ``phase``; NaN if none."""
        steps = self.in_phase[phase]
        count = int(self.count[phase][steps].sum())
        return math.sqrt(float(self.squared[(phase, quantity)][steps].sum()) / count) if count else float("nan")

    def over_bound(self, phase: str, bound: str, quantity: str) -> float:
        """The pooled RMSE over the pooled bound, both over the cells of ``phase`` the bound covers."""
        steps = self.in_phase[phase]
        if not int(self.covered[(phase, bound)][steps].sum()):
            return float("nan")
        error = float(self.bounded[(phase, bound, f"error_{quantity}")][steps].sum())
        limit = float(self.bounded[(phase, bound, f"bound_{quantity}")][steps].sum())
        return math.sqrt(error / limit) if limit > 0.0 else float("nan")

    def whole_steps(self, phase: str, runs: np.ndarray) -> np.ndarray:
        """Steps where every run estimated there is in ``phase`` (``runs``: StepSums.runs): where a
        per-step average over the runs (the ANEES) belongs to the phase alone."""
        return np.asarray(self.in_phase[phase] & (self.count[phase] == runs) & (runs > 0))


RUN_PHASE_COLUMNS = ("position_squared", "velocity_squared", "steps")  # the last axis of run_phase_sums


def run_phase_sums(valid: np.ndarray, squared: dict[str, FloatArray], phases: dict[str, np.ndarray]) -> FloatArray:
    """(runs, phases, 3): per run and phase (:data:`PHASE_NAMES`), the sums over that run's
    steps in the phase that hold an estimate of the squared position and velocity errors, and
    how many steps those are. A run's row is its own (the same in any chunk); pooled over runs,
    ``sqrt(sum squared / sum steps)`` is compare.csv's phase RMSE, and over a group of runs
    (those that drew a fast turn, say) the same figure for that group."""
    out = np.zeros((valid.shape[0], len(PHASE_NAMES), len(RUN_PHASE_COLUMNS)))
    for j, phase in enumerate(PHASE_NAMES):
        cells = valid & phases[phase]
        out[:, j, 0] = np.where(cells, squared["position"], 0.0).sum(axis=1)
        out[:, j, 1] = np.where(cells, squared["velocity"], 0.0).sum(axis=1)
        out[:, j, 2] = cells.sum(axis=1)
    return out
