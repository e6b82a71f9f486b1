"""Bounded-memory reduction: sums in run order whatever the chunking, histogram quantiles
within half a bin of the exact ones."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from radar_ekf.evaluation.metrics import PARAMETERS
from radar_ekf.evaluation.reduction import (
    PROBABILITY_BINS,
    PhaseSums,
    ProbabilityHistograms,
    StepSums,
    add_in_run_order,
)


@pytest.mark.parametrize("steps", [1, 2, 3, 8, 801])
@pytest.mark.parametrize("chunk", [1, 7, 100, 1000])
def test_sums_in_run_order_do_not_depend_on_the_chunk(chunk: int, steps: int) -> None:
    """Values spread over ten orders of magnitude make every change of summation order show
    in the last bits; the chunked sum equals the explicit run-by-run loop exactly, for any
    number of steps (numpy sums a single column pairwise: that case is handled apart)."""
    rows = np.random.default_rng(3).lognormal(0.0, 5.0, size=(1000, steps))
    expected = np.zeros(steps)
    for row in rows:
        expected = expected + row
    total = np.zeros(steps)
    for first in range(0, rows.shape[0], chunk):
        add_in_run_order(total, rows[first : first + chunk].copy())
    np.testing.assert_array_equal(total, expected)
    assert not np.array_equal(np.sort(rows, axis=0).sum(axis=0), expected), "the data is order-sensitive"


@pytest.mark.parametrize("chunk", [50, 10_000], ids=["bins-touched", "all-bins"])
@pytest.mark.parametrize("runs", [1, 9, 100, 2345])
def test_histogram_quantiles_are_within_half_a_bin(runs: int, chunk: int) -> None:
    """Against numpy's (linear) quantile of the same values, per step and model, with
    NaN (no estimate) left out; the mean exact to floating point."""
    rng = np.random.default_rng(runs)
    probability = rng.beta(0.5, 0.5, size=(runs, 40, 2))
    probability[:, :3] = np.nan  # the steps before the filter starts
    probability[rng.random(probability.shape) < 0.1] = np.nan
    histograms = ProbabilityHistograms(40, 2)
    for first in range(0, runs, chunk):  # both ways of counting (few values, or many)
        histograms.add(probability[first : first + chunk])
    for q in (0.1, 0.5, 0.9):
        ours = histograms.quantile(q)
        for k in range(40):
            for m in range(2):
                values = probability[:, k, m][np.isfinite(probability[:, k, m])]
                if values.size == 0:
                    assert np.isnan(ours[k, m])
                    continue
                exact = np.quantile(values, q)
                assert abs(ours[k, m] - exact) <= 0.5 / PROBABILITY_BINS + 1e-12, (q, k, m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # steps no run has a value at
        expected = np.nanmean(probability, axis=0)
    np.testing.assert_allclose(histograms.mean(), expected, rtol=1e-12)


def test_phase_sums_pool_each_runs_own_phases() -> None:
    """PhaseSums over chunks: with the same phases for every run, the pooled RMSE is the very
    float StepSums gives over the phase's steps; with phases of each run's own, it is the RMSE
    over exactly those cells, and the ratio to a bound is over the cells the bound covers."""
    rng = np.random.default_rng(3)
    runs, steps = 13, 40
    squared = {"position": rng.gamma(2.0, 50.0, (runs, steps)), "velocity": rng.gamma(2.0, 1.0, (runs, steps))}
    valid = rng.random((runs, steps)) > 0.1
    bound = rng.uniform(5.0, 9.0, (runs, steps))
    bound[:, :4] = np.nan
    shared = np.zeros((runs, steps), dtype=bool)
    shared[:, 10:30] = True
    own = np.zeros((runs, steps), dtype=bool)
    for n in range(runs):
        own[n, 5 + n : 20 + n] = True
    for mask in (shared, own):
        phases = {"before": mask, "during": ~mask, "after": np.zeros_like(mask)}
        whole = PhaseSums(steps, ("truth",))
        chunked = PhaseSums(steps, ("truth",))
        whole.add(valid, squared, phases, {"truth": (bound, bound)})
        for first in range(0, runs, 4):
            rows = slice(first, first + 4)
            chunked.add(valid[rows], {k: v[rows] for k, v in squared.items()}, {k: v[rows] for k, v in phases.items()},
                        {"truth": (bound[rows], bound[rows])})  # fmt: skip
        cells = valid & mask
        want = np.sqrt(squared["position"][cells].sum() / cells.sum())
        assert whole.pooled_rmse("before", "position") == pytest.approx(want, rel=1e-12)
        assert chunked.pooled_rmse("before", "position") == whole.pooled_rmse("before", "position")
        covered = cells & np.isfinite(bound)
        ratio = np.sqrt(squared["position"][covered].sum() / (bound[covered] ** 2).sum())
        assert whole.over_bound("before", "truth", "position") == pytest.approx(ratio, rel=1e-12)
        assert np.isnan(whole.pooled_rmse("after", "position"))
    sums = StepSums(steps)
    nees = np.ones((runs, steps))
    sums.add(valid, {**squared, **{p: squared["velocity"] for p in PARAMETERS}}, nees, nees, np.zeros_like(valid))
    phases = {"before": shared, "during": ~shared, "after": np.zeros_like(shared)}
    same = PhaseSums(steps)
    same.add(valid, squared, phases, {})
    assert same.pooled_rmse("before", "position") == sums.pooled_rmse("position", shared[0])
    np.testing.assert_array_equal(same.whole_steps("before", sums.runs), shared[0] & (sums.runs > 0))
