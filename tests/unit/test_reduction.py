"""Bounded-memory reduction: sums in run order whatever the chunking, histogram quantiles
within half a bin of the exact ones."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from radar_ekf.reduction import PROBABILITY_BINS, ProbabilityHistograms, add_in_run_order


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
