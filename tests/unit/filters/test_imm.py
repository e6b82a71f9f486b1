"""The IMM: one model is the EKF exactly, the fast engine equals the reference, and on
scenario 2 the high-noise model's probability rises in the turn and falls after it."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.filters.base import ImmSettings
from radar_ekf.filters.fast.ekf import run_fast_ekf
from radar_ekf.filters.fast.imm import run_fast_imm
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.filters.reference.imm import mix, mode_posterior, run_filterpy_imm
from radar_ekf.scenario.loading import load_scenario
from tests.conftest import SCENARIOS

ONE_MODEL = ImmSettings(sigma_w=(0.1,), transition=((1.0,),), initial_probability=(1.0,))
TWO_LEVELS = ImmSettings(sigma_w=(0.1, 10.0), transition=((0.95, 0.05), (0.05, 0.95)), initial_probability=(0.9, 0.1))


@pytest.fixture(scope="module")
def s2_batch():  # type: ignore[no-untyped-def]
    scenario = load_scenario(SCENARIOS / "s2.yaml", ["observer.gps_sigma_m=0", "radar.p_detect=0.9"])
    batch = simulate_batch(scenario, range(5))
    return scenario, batch, filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=False)


def test_mixing_one_model_of_weight_one_is_exact() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=6) * 1e4
    a = rng.normal(size=(6, 6))
    P = a @ a.T
    mean, cov = mix([x], [P], np.array([1.0]))
    assert np.array_equal(mean, x) and np.array_equal(cov, P)
    assert np.array_equal(mode_posterior(np.array([1.0]), np.array([-1234.5])), np.array([1.0]))


def test_mode_posterior_survives_likelihoods_that_underflow() -> None:
    """NIS of 1e5 (the quiet model in the turn): exp(-NIS / 2) is 0.0 in floating point; the
    log-likelihood route keeps the ratio, here e^-10 between the two models."""
    posterior = mode_posterior(np.array([0.5, 0.5]), np.array([-50_000.0, -49_990.0]))
    assert posterior[1] == pytest.approx(1.0 / (1.0 + np.exp(-10.0)), rel=1e-12)


def test_imm_with_one_model_is_the_ekf(s2_batch) -> None:  # type: ignore[no-untyped-def]
    """Bit for bit in x and P (every weight exactly 1, every spread term exactly 0), with
    missed detections in the data; the NIS is computed another way (from the combined prior),
    so it agrees to rounding: 1e-12 relative."""
    _, batch, setups = s2_batch
    for i in range(3):
        ekf = run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], setups[i])
        imm = run_filterpy_imm(batch.t, batch.z[i], batch.observer_used[i], setups[i], ONE_MODEL)
        ok = ekf.estimated
        assert ok.sum() > 700 and np.array_equal(ok, imm.estimated)
        assert np.array_equal(ekf.x[ok], imm.x[ok])
        assert np.array_equal(ekf.P[ok], imm.P[ok])
        np.testing.assert_allclose(imm.nis, ekf.nis, rtol=1e-12, equal_nan=True)
        assert imm.mode_probability is not None and np.all(imm.mode_probability[ok] == 1.0)


def test_fast_imm_with_one_model_is_the_fast_ekf(s2_batch) -> None:  # type: ignore[no-untyped-def]
    """The fast IMM runs the fast EKF's own predict and update kernels: with one model the
    estimates are equal to the last bit as well."""
    _, batch, setups = s2_batch
    args = (batch.t, batch.z, batch.observer_used, batch.filter_truth, setups)
    ekf = run_fast_ekf(*args)
    imm = run_fast_imm(*args, ONE_MODEL)
    assert np.array_equal(ekf.x, imm.x, equal_nan=True)
    np.testing.assert_allclose(imm.nees, ekf.nees, rtol=1e-12, equal_nan=True)


def test_fast_imm_equals_the_reference(s2_batch) -> None:  # type: ignore[no-untyped-def]
    """Two models, missed detections: the same algorithm in another order of floating-point
    operations (cofactor 3x3 inverse where numpy uses LU). Positions agree within 1e-6 m and
    velocities within 1e-8 m/s (measured: about 1e-9 m and 1e-10 m/s over 800 steps), mode
    probabilities within 1e-9, and the manoeuvre flags are identical."""
    _, batch, setups = s2_batch
    fast = run_fast_imm(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, TWO_LEVELS)
    assert fast.mode_probability is not None
    for i in range(batch.runs):
        ref = run_filterpy_imm(batch.t, batch.z[i], batch.observer_used[i], setups[i], TWO_LEVELS)
        assert ref.mode_probability is not None
        ok = ref.estimated
        np.testing.assert_allclose(fast.x[i, ok, 3:], ref.x[ok, 3:], rtol=0, atol=1e-6)
        np.testing.assert_allclose(fast.x[i, ok, :3], ref.x[ok, :3], rtol=0, atol=1e-8)
        np.testing.assert_allclose(fast.mode_probability[i, ok], ref.mode_probability[ok], rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.nis[i], ref.nis, rtol=1e-8, equal_nan=True)
        assert np.array_equal(fast.maneuver[i], ref.maneuver)
        assert fast.failed_at[i] == ref.failed_at == -1


def test_high_noise_mode_rises_in_the_turn_and_falls_after() -> None:
    """Scenario 2, 60 runs, models 0.1 and 10 m/s^2. Per run, the mean probability of the
    high-noise model over the turn's last 30 s (300 + 12 to 341.7 s: the detector needs a few
    samples) against the straight leg before it (100 to 290 s) and the leg after it
    (400 to 800 s). The runs are independent, so the mean of the per-run differences has a
    standard error of sd / sqrt(60); the rise and the fall must each exceed 10 standard errors
    (a chance result is then out of the question) and 0.3 in probability (a real effect)."""
    scenario = load_scenario(SCENARIOS / "s2.yaml")
    batch = simulate_batch(scenario, range(60))
    setups = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=False)
    track = run_fast_imm(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, TWO_LEVELS)
    assert track.mode_probability is not None
    high = track.mode_probability[..., 1]
    t = batch.t
    before = high[:, (t >= 100) & (t <= 290)].mean(axis=1)
    turn = high[:, (t >= 312) & (t <= 341.7)].mean(axis=1)
    after = high[:, (t >= 400) & (t <= 800)].mean(axis=1)
    for rise in (turn - before, turn - after):
        se = rise.std(ddof=1) / np.sqrt(rise.size)
        assert rise.mean() > max(10 * se, 0.3), (rise.mean(), se)


def independent_imm(t, z, observer, x0, P0, R, sigma_w, transition, initial):  # type: ignore[no-untyped-def]
    """The IMM cycle written again from Bar-Shalom, Li and Kirubarajan (2001), sec. 11.6.6,
    with plain numpy and models.py's equations only (no filterpy, no radar_ekf.filters):
    c_j = sum_i p_ij mu_i; mu_i|j = p_ij mu_i / c_j; x0_j, P0_j mixed with the spread term;
    each model's EKF (Joseph form); Lambda_j = N(y_j; 0, S_j); mu_j ~ c_j Lambda_j; combined
    x, P. Missed detections (NaN rows) predict only."""
    from radar_ekf.filters.models import (
        control_matrix,
        measurement_function,
        measurement_jacobian,
        measurement_residual,
        process_noise,
        transition_matrix,
    )

    T = np.asarray(transition)
    m = len(sigma_w)
    xs = [x0.copy() for _ in range(m)]
    Ps = [P0.copy() for _ in range(m)]
    mu = np.asarray(initial, dtype=float)
    B = control_matrix()
    out_x = np.full((t.size, 6), np.nan)
    out_mu = np.full((t.size, m), np.nan)
    for k in range(1, t.size):
        dt = t[k] - t[k - 1]
        F = transition_matrix(dt)
        c = T.T @ mu
        new_x, new_P = [], []
        for j in range(m):
            w = T[:, j] * mu / c[j]
            xm = sum(w[i] * xs[i] for i in range(m))
            Pm = sum(w[i] * (Ps[i] + np.outer(xs[i] - xm, xs[i] - xm)) for i in range(m))
            new_x.append(F @ xm + B @ (observer[k] - observer[k - 1]))
            new_P.append(F @ Pm @ F.T + process_noise(dt, sigma_w[j]))
        xs, Ps = new_x, new_P
        if np.isfinite(z[k]).all():
            log_l = np.zeros(m)
            for j in range(m):
                H = measurement_jacobian(xs[j])
                S = H @ Ps[j] @ H.T + R
                K = Ps[j] @ H.T @ np.linalg.inv(S)
                y = measurement_residual(z[k], measurement_function(xs[j]))
                xs[j] = xs[j] + K @ y
                A = np.eye(6) - K @ H
                Ps[j] = A @ Ps[j] @ A.T + K @ R @ K.T
                Ps[j] = 0.5 * (Ps[j] + Ps[j].T)
                log_l[j] = -0.5 * (y @ np.linalg.solve(S, y) + np.log(np.linalg.det(S)) + 3 * np.log(2 * np.pi))
            weights = c * np.exp(log_l - log_l.max())
            mu = weights / weights.sum()
        else:
            mu = c
        out_x[k] = sum(mu[j] * xs[j] for j in range(m))
        out_mu[k] = mu
    return out_x, out_mu


def test_reference_imm_equals_an_independent_one_with_an_asymmetric_matrix(s2_batch) -> None:  # type: ignore[no-untyped-def]
    """Three models and an asymmetric transition matrix (a transposed p_ij, or mixing weights
    normalised over the wrong index, would change every step after the first), missed
    detections in the data. Same algorithm, other code and order of operations: positions
    within 1e-6 m, mode probabilities within 1e-8 over 800 steps (measured: about 1e-10)."""
    _, batch, setups = s2_batch
    imm = ImmSettings(
        sigma_w=(0.1, 2.0, 10.0),
        transition=((0.90, 0.07, 0.03), (0.10, 0.80, 0.10), (0.30, 0.20, 0.50)),
        initial_probability=(0.6, 0.3, 0.1),
    )
    setup = setups[0]
    start = setup.start_index
    ref = run_filterpy_imm(batch.t, batch.z[0], batch.observer_used[0], setup, imm)
    x, mu = independent_imm(
        batch.t[start:], batch.z[0, start:], batch.observer_used[0, start:], setup.x0, setup.P0, setup.R,
        imm.sigma_w, imm.transition, imm.initial_probability,
    )  # fmt: skip
    assert ref.mode_probability is not None
    ok = ref.estimated[start:]
    np.testing.assert_allclose(ref.x[start:][ok, 3:], x[ok, 3:], rtol=0, atol=1e-6)
    np.testing.assert_allclose(ref.mode_probability[start:][ok], mu[ok], rtol=0, atol=1e-8)
    swing = mu[ok].max(axis=0) - mu[ok].min(axis=0)
    assert (swing > 0.2).all(), f"every model's probability moves (the test exercises all three): {swing}"


def test_zeros_in_the_transition_matrix() -> None:
    """Models that can never switch ([[1, 0], [0, 1]]) starting surely in the quiet one: the IMM
    is the quiet model's EKF, exactly, through the turn of s2 (the manoeuvre model's far better
    likelihood there must not make the probabilities 0/0)."""
    scenario = load_scenario(SCENARIOS / "s2.yaml")
    batch = simulate_batch(scenario, range(2))
    setups = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=False)
    stuck = ImmSettings(sigma_w=(0.1, 10.0), transition=((1.0, 0.0), (0.0, 1.0)), initial_probability=(1.0, 0.0))
    for i in range(2):
        ekf = run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], setups[i])
        imm = run_filterpy_imm(batch.t, batch.z[i], batch.observer_used[i], setups[i], stuck)
        assert imm.failed_at == -1 and np.array_equal(ekf.x, imm.x, equal_nan=True)
    args = (batch.t, batch.z, batch.observer_used, batch.filter_truth, setups)
    fast = run_fast_imm(*args, stuck)
    assert (fast.failed_at == -1).all()
    np.testing.assert_array_equal(fast.x, run_fast_ekf(*args).x)
