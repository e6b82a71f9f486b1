"""GOSPA (evaluation/gospa.py) against the paper's definition computed by brute force, and the
metric's axioms (Rahmathullah, Garcia-Fernandez and Svensson 2017, Proposition 1: for p >= 1
and alpha = 2 it is a metric on finite sets).

Tolerances are floating point: the brute force and the assignment add the same few terms in
other orders, so they agree to a few units of the last place of the sum (1e-12 relative)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from radar_ekf.evaluation.gospa import distances, gospa_scan
from radar_ekf.evaluation.picture import scan_scores

RELATIVE = 1e-12  # floating point: sums of at most a dozen terms, in another order


def brute_force_gospa_p(truths: np.ndarray, tracks: np.ndarray, cutoff: float, order: float) -> float:
    """eq. (1) of the paper with alpha = 2, every partial assignment enumerated: GOSPA^p."""
    n, m = truths.shape[0], tracks.shape[0]
    d = distances(truths, tracks)
    best = math.inf
    for size in range(min(n, m) + 1):
        for rows in itertools.combinations(range(n), size):
            for cols in itertools.permutations(range(m), size):
                assigned = sum(d[i, j] ** order for i, j in zip(rows, cols, strict=True))
                best = min(best, assigned + cutoff**order / 2 * (n + m - 2 * size))
    return best


@pytest.mark.parametrize("seed", range(40))
def test_gospa_equals_the_definition_by_brute_force(seed: int) -> None:
    """Random small sets, sizes 0 to 4 each, points spread so that some pairs fall past the cutoff."""
    rng = np.random.default_rng(seed)
    n, m = rng.integers(0, 5, size=2)
    truths, tracks = rng.normal(0.0, 60.0, (n, 3)), rng.normal(0.0, 60.0, (m, 3))
    cutoff, order = float(rng.uniform(20.0, 150.0)), float(rng.choice([1.0, 2.0, 3.0]))
    scan = gospa_scan(truths, tracks, cutoff, order)
    expected = brute_force_gospa_p(truths, tracks, cutoff, order)
    assert scan.gospa**order == pytest.approx(expected, rel=RELATIVE, abs=1e-300)
    assert scan.localisation + scan.missed + scan.false == pytest.approx(expected, rel=RELATIVE, abs=1e-300)


def test_the_parts_count_what_they_name() -> None:
    """Two truths, three tracks: one pair 3 m apart, one pair 200 m apart (past c = 100: a miss
    and a false track), one track with no truth at all."""
    truths = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]])
    tracks = np.array([[3.0, 0.0, 0.0], [1200.0, 0.0, 0.0], [5000.0, 0.0, 0.0]])
    scan = gospa_scan(truths, tracks, cutoff=100.0, order=2.0)
    assert scan.localisation == pytest.approx(9.0, rel=RELATIVE)
    assert scan.missed == pytest.approx(100.0**2 / 2 * 1, rel=RELATIVE)
    assert scan.false == pytest.approx(100.0**2 / 2 * 2, rel=RELATIVE)
    assert scan.truth_of_track.tolist() == [0, -1, -1]
    assert scan.gospa == pytest.approx(math.sqrt(9.0 + 3 * 5000.0), rel=RELATIVE)


def test_empty_sets_and_bad_parameters() -> None:
    none = np.zeros((0, 3))
    two = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    assert gospa_scan(none, none, 50.0).gospa == 0.0
    assert gospa_scan(two, none, 50.0).missed == pytest.approx(2 * 50.0**2 / 2, rel=RELATIVE)
    assert gospa_scan(none, two, 50.0).false == pytest.approx(2 * 50.0**2 / 2, rel=RELATIVE)
    for cutoff, order in ((0.0, 2.0), (-1.0, 2.0), (math.nan, 2.0), (10.0, 0.5)):
        with pytest.raises(ValueError, match="cutoff c > 0 and an order p >= 1"):
            gospa_scan(two, two, cutoff, order)


def test_scans_padded_with_nan_rows_count_only_their_real_rows() -> None:
    truths = np.full((2, 3, 3), np.nan)
    tracks = np.full((2, 2, 3), np.nan)
    truths[0, :2] = [[0.0, 0.0, 0.0], [500.0, 0.0, 0.0]]
    tracks[0, 0] = [4.0, 0.0, 0.0]
    truths[1, 0] = [0.0, 0.0, 0.0]  # scan 1: one truth, no track
    table, _ = scan_scores(truths, tracks, np.array([[0, 1], [2, 3]]), cutoff=100.0)  # the ids do not matter here
    first = gospa_scan(truths[0, :2], tracks[0, :1], 100.0)
    assert table[0].tolist() == [first.gospa, first.localisation, first.missed, first.false]
    assert table[1].tolist() == [math.sqrt(5000.0), 0.0, 5000.0, 0.0]


# points on a quarter-metre grid: two different points are never so close that their squared
# distance underflows to 0, which would make the identity axiom fail for a reason of its own
def same_set(x: np.ndarray, y: np.ndarray) -> bool:
    """Whether the rows of x and y are the same points, in any order."""
    return x.shape == y.shape and np.array_equal(x[np.lexsort(x.T)], y[np.lexsort(y.T)])


POINT_SETS = st.integers(0, 4).flatmap(
    lambda n: arrays(np.float64, (n, 3), elements=st.integers(-1200, 1200).map(lambda k: k / 4.0))
)
ORDERS = st.sampled_from([1.0, 2.0, 3.0])
CUTOFFS = st.floats(1.0, 400.0)


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(POINT_SETS, POINT_SETS, POINT_SETS, CUTOFFS, ORDERS)
def test_gospa_is_a_metric(x: np.ndarray, y: np.ndarray, z: np.ndarray, cutoff: float, order: float) -> None:
    """Identity, symmetry, the triangle inequality, independence of the order of the elements,
    and gospa^p = localisation + missed + false. The triangle's slack is floating point: three
    p-th roots of sums of squares of numbers up to 600, each within a few ulps (1e-9 m)."""
    d_xy, d_yx = gospa_scan(x, y, cutoff, order), gospa_scan(y, x, cutoff, order)
    assert gospa_scan(x, x, cutoff, order).gospa == 0.0
    assert d_xy.gospa == pytest.approx(d_yx.gospa, rel=RELATIVE, abs=1e-9)
    assert (d_xy.gospa == 0.0) == same_set(x, y)
    d_xz, d_yz = gospa_scan(x, z, cutoff, order).gospa, gospa_scan(y, z, cutoff, order).gospa
    assert d_xz <= d_xy.gospa + d_yz + 1e-9
    shuffled = gospa_scan(x[::-1], y[::-1], cutoff, order)
    assert shuffled.gospa == pytest.approx(d_xy.gospa, rel=RELATIVE, abs=1e-9)
    parts = d_xy.localisation + d_xy.missed + d_xy.false
    assert parts == pytest.approx(d_xy.gospa**order, rel=RELATIVE, abs=1e-9)


def test_scan_scores_are_gospa_scan_scan_by_scan() -> None:
    """evaluation/picture.scan_scores (every scan's distances at once, disjoint near pairs
    paired without the assignment) against gospa_scan scan by scan: the same floats and the
    same pairs, on 400 scans from sparse (the shortcut) to crowded (several tracks near a
    truth, the assignment), with NaN slots."""
    rng = np.random.default_rng(11)
    steps, truths_n, tracks_n, cutoff = 400, 5, 6, 100.0
    truths = rng.uniform(-300.0, 300.0, (steps, truths_n, 3))
    spread = np.repeat(rng.choice([5.0, 60.0, 150.0], steps), tracks_n).reshape(steps, tracks_n, 1)
    tracks = truths[:, rng.integers(0, truths_n, tracks_n)] + rng.normal(0.0, 1.0, (steps, tracks_n, 3)) * spread
    truths[rng.random((steps, truths_n)) < 0.2] = np.nan
    tracks[rng.random((steps, tracks_n)) < 0.3] = np.nan
    ids = np.arange(steps * tracks_n).reshape(steps, tracks_n)
    table, held = scan_scores(truths, tracks, ids, cutoff, 2.0)
    shortcut = 0
    for k in range(steps):
        real_truths = np.flatnonzero(np.isfinite(truths[k]).all(axis=1))
        real_tracks = np.flatnonzero(np.isfinite(tracks[k]).all(axis=1))
        scan = gospa_scan(truths[k, real_truths], tracks[k, real_tracks], cutoff, 2.0)
        assert table[k].tolist() == [scan.gospa, scan.localisation, scan.missed, scan.false], k
        expected = np.full(truths_n, -1)
        paired = scan.truth_of_track != -1
        expected[real_truths[scan.truth_of_track[paired]]] = ids[k, real_tracks[paired]]
        assert held[k].tolist() == expected.tolist(), k
        near = np.linalg.norm(truths[k, real_truths][:, None] - tracks[k, real_tracks][None], axis=-1) < cutoff
        shortcut += int((near.sum(axis=0) <= 1).all() and (near.sum(axis=1) <= 1).all())
    assert 50 < shortcut < steps - 50  # both ways of pairing were taken
