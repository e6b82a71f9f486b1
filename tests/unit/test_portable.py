"""portable.py computes what NumPy and LAPACK do, to floating-point order, and the same floats on
every CPU: libm's functions bit for bit, sums in a fixed order; and the numerical path
(simulation, initialisation, bounds, metrics, the reference EKF) calls none of NumPy's
SIMD-dispatched transcendental functions, whose AVX-512 code differs in the last bit
(docs/numerical-contract.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from radar_ekf import portable
from radar_ekf.scenario.loading import load_scenario
from tests.conftest import SCENARIOS


def test_the_functions_are_libms_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    x, y = rng.uniform(-8, 8, 2000), rng.uniform(-1e4, 1e4, 2000)
    assert portable.sin(x).tolist() == [math.sin(v) for v in x]
    assert portable.cos(x).tolist() == [math.cos(v) for v in x]
    assert portable.exp(x).tolist() == [math.exp(v) for v in x]
    assert portable.arctan2(x, y).tolist() == [math.atan2(a, b) for a, b in zip(x, y, strict=True)]
    assert portable.arctan2(x[:, None], y[:3]).shape == (2000, 3)  # broadcasting, as NumPy's
    assert portable.sin(np.empty((0, 3))).shape == (0, 3)
    assert float(portable.cos(0.0)) == 1.0
    edges = np.array([np.inf, -np.inf, np.nan, 710.0, -1e308, 0.5])
    with np.errstate(invalid="ignore", over="ignore"):
        for ours, numpys in ((portable.sin, np.sin), (portable.cos, np.cos), (portable.exp, np.exp)):
            np.testing.assert_array_equal(ours(edges)[:5], numpys(edges)[:5])  # NaN, inf and 0 where NumPy has them
    assert portable.exp(edges)[5] == math.exp(0.5)


def test_products_and_factors_match_numpy_to_rounding() -> None:
    """Floating-point order only: 1e-13 relative to the entries' scale."""
    rng = np.random.default_rng(8)
    a, b = rng.normal(size=(50, 6, 3)), rng.normal(size=(50, 3, 7))
    np.testing.assert_allclose(portable.matmul(a, b), a @ b, rtol=0, atol=1e-13)
    np.testing.assert_allclose(portable.matmul(a[0], b), a[0] @ b, rtol=0, atol=1e-13)  # broadcast
    m = rng.normal(size=(40, 3, 3))
    spd = m @ np.swapaxes(m, -1, -2) + 0.1 * np.eye(3)
    np.testing.assert_allclose(portable.cholesky3(spd), np.linalg.cholesky(spd), rtol=1e-12, atol=1e-13)
    big = rng.normal(size=(40, 7, 7))
    P = big @ np.swapaxes(big, -1, -2) + np.eye(7)
    e = rng.normal(size=(40, 7))
    expected = np.einsum("ij,ij->i", e, np.linalg.solve(P, e[..., None])[..., 0])
    np.testing.assert_allclose(portable.inverse_quadratic(P, e), expected, rtol=1e-11)


def test_a_matrix_that_is_not_positive_definite() -> None:
    with pytest.raises(np.linalg.LinAlgError):
        portable.cholesky3(np.array([[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]]))
    with pytest.raises(np.linalg.LinAlgError):
        portable.cholesky3(np.full((1, 3, 3), np.nan))
    quadratic = portable.inverse_quadratic(np.array([np.eye(2), -np.eye(2)]), np.ones((2, 2)))
    assert quadratic[0] == 2.0 and np.isnan(quadratic[1])


DISPATCHED = ("sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh", "exp", "expm1",
              "exp2", "log", "log1p", "log2", "log10", "power", "cbrt")  # fmt: skip


def test_the_numerical_path_calls_no_dispatched_transcendental(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each of NumPy's float64 functions with an AVX-512 implementation of its own
    (numpy.lib.introspect.opt_func_info) made to raise: a run of the paper's scenario 2
    (simulation, initialisation, the reference EKF with and without adaptive Q, metrics,
    both bounds) and a Monte Carlo chunk's simulation, bounds and metrics still go through."""
    from radar_ekf.evaluation.metrics import nees, target_parameters
    from radar_ekf.experiments.bound_sums import BoundSums
    from radar_ekf.experiments.simulation import jittered_times, simulate_batch
    from radar_ekf.experiments.single import run_single

    scenario = load_scenario(SCENARIOS / "s2-random-turn.yaml")
    t = jittered_times(scenario)
    for name in DISPATCHED:

        def refuse(*args: object, _name: str = name, **kwargs: object) -> None:
            raise AssertionError(f"np.{_name} called on the numerical path")

        monkeypatch.setattr(np, name, refuse)
    result = run_single(load_scenario(SCENARIOS / "s2.yaml"))
    assert set(result.filters) == {"adaptive_q", "fixed_q"} and {b.name for b in result.bounds} == {"cv", "truth"}
    batch = simulate_batch(scenario, range(3))
    assert np.isfinite(target_parameters(batch.true_state)["course"]).all()
    errors = batch.filter_truth[0, 1:] - batch.filter_truth[0, :-1]
    assert np.isfinite(nees(errors, np.broadcast_to(np.eye(6), (t.size - 1, 6, 6)))).all()
    sums = BoundSums(scenario, t)
    sums.chunk(batch)
    assert len(sums.bounds()) == 2
