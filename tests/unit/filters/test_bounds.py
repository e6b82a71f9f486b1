"""The estimate's bounds and the turn rate's relaxation (models.constrain_estimate,
models.turn_rate_decay): what the projection must do, and that both engines do it alike."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from radar_ekf.filters.base import ImmSettings, TurnModel
from radar_ekf.filters.fast import steps
from radar_ekf.filters.fast.ekf import run_fast_ekf
from radar_ekf.filters.fast.ukf import run_fast_ukf
from radar_ekf.filters.models import DIM_CT, constrain_estimate, ct_jacobian, ct_transition, turn_rate_decay
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.filters.reference.ukf import run_filterpy_ukf
from tests.unit.filters.engine_agreement import assert_engines_agree
from tests.unit.filters.test_ct import batch_and_setups, imm_engines_agree, reference_batch

# Bounds s2 breaks: its target flies at 400 m/s and turns at 3 deg/s, so both are active.
TIGHT = TurnModel(math.radians(0.3), math.radians(3.0), time_constant=20.0, max_turn_rate=math.radians(1.0))
MAX_SPEED = 380.0


def random_covariance(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


def test_an_estimate_inside_the_bounds_is_left_bit_for_bit() -> None:
    rng = np.random.default_rng(1)
    x = np.array([100.0, -50.0, 3.0, 1e4, 2e4, 500.0, 0.01])
    P = random_covariance(rng, DIM_CT)
    before = x.copy()
    assert constrain_estimate(x, P, 200.0, 0.02) == 0
    assert np.array_equal(x, before)
    assert constrain_estimate(x[:6].copy(), P[:6, :6], math.inf, math.inf) == 0


def test_a_turn_rate_past_its_bound_ends_on_it_and_moves_what_correlates_with_it() -> None:
    """x_c = x - P e (e^T P e)^-1 (omega - bound) (Simon 2010, W = P^-1): omega lands on the
    bound exactly and every other state moves by P[i, omega] / P[omega, omega] times the excess."""
    rng = np.random.default_rng(2)
    P = random_covariance(rng, DIM_CT)
    x = np.array([100.0, -50.0, 3.0, 1e4, 2e4, 500.0, -0.3])
    expected = x - P[:, 6] / P[6, 6] * (x[6] + 0.1)
    assert constrain_estimate(x, P, math.inf, 0.1) == 1
    assert x[6] == -0.1
    np.testing.assert_allclose(x[:6], expected[:6], rtol=1e-14)  # floating point: one product and a sum


def test_a_speed_past_its_bound_is_projected_onto_it() -> None:
    """With the velocity block isotropic (P_vv = s I) the projection keeps the direction, so the
    first-order step lands exactly on |v| = max (to rounding); with any P the passes bring the
    speed to its bound within 1e-9 (models.PROJECTION_PASSES: each pass squares the relative
    error of the linearisation, here 0.07 after the first)."""
    rng = np.random.default_rng(3)
    P = random_covariance(rng, 6)
    P[:3, :3] = 40.0 * np.eye(3)
    P[:3, 3:] = 0.0
    P[3:, :3] = 0.0
    x = np.array([300.0, 400.0, 0.0, 1e4, 2e4, 500.0])
    assert constrain_estimate(x, P, 250.0, math.inf) == 1
    np.testing.assert_allclose(np.linalg.norm(x[:3]), 250.0, rtol=1e-14)
    np.testing.assert_allclose(x[:2] / np.linalg.norm(x[:2]), [0.6, 0.8], rtol=1e-14)
    np.testing.assert_array_equal(x[3:], [1e4, 2e4, 500.0])  # uncorrelated with v: untouched
    for _ in range(20):
        general = random_covariance(rng, 7)
        y = np.array([300.0, 400.0, 0.0, 1e4, 2e4, 500.0, 0.3])
        assert constrain_estimate(y, general, 250.0, 0.1) >= 2
        np.testing.assert_allclose(np.linalg.norm(y[:3]), 250.0, rtol=1e-9)


def test_the_compiled_projection_is_the_python_one() -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        P = random_covariance(rng, DIM_CT)
        x = rng.normal(size=DIM_CT) * np.array([300, 300, 30, 1e4, 1e4, 1e3, 0.2])
        a, b = x.copy(), x.copy()
        assert constrain_estimate(a, P, 200.0, 0.05) == steps.constrain_estimate(b, P, 200.0, 0.05)
        np.testing.assert_array_equal(a, b)


def test_the_turn_rate_relaxes_by_exp_minus_dt_over_tau() -> None:
    assert turn_rate_decay(4.0, math.inf) == 1.0
    assert turn_rate_decay(4.0, 60.0) == math.exp(-4.0 / 60.0)
    x = np.array([100.0, 50.0, 0.0, 1e4, 2e4, 0.0, 0.05])
    a = turn_rate_decay(4.0, 60.0)
    coasted = x
    for _ in range(15):  # a minute's hole: omega to exp(-1) of itself
        coasted = ct_transition(coasted, 4.0, a)
    np.testing.assert_allclose(coasted[6], 0.05 * math.exp(-1.0), rtol=1e-14)
    np.testing.assert_allclose(np.hypot(coasted[0], coasted[1]), np.hypot(100.0, 50.0), rtol=1e-14)
    F = ct_jacobian(x, 4.0, a)
    assert F[6, 6] == a and not F[6, :6].any()
    h = 1e-7  # the omega column against a central difference (truncation ~h^2, rounding ~eps/h)
    numeric = (ct_transition(x + h * np.eye(7)[6], 4.0, a) - ct_transition(x - h * np.eye(7)[6], 4.0, a)) / (2 * h)
    np.testing.assert_allclose(F[:, 6], numeric, rtol=1e-6, atol=1e-6)


def test_the_ct_ekf_engines_agree_with_both_bounds_active() -> None:
    batch, setups = batch_and_setups(["radar.p_detect=0.9"], range(3), 5.0, TIGHT)
    setups = [dataclasses.replace(s, max_speed=MAX_SPEED) for s in setups]
    fast = run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, len(setups))
    ref = reference_batch(
        batch, [run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], s) for i, s in enumerate(setups)]
    )
    assert (fast.failed_at == -1).all() and np.array_equal(fast.failed_at, ref.failed_at)
    assert_engines_agree(fast, ref)
    detected = np.isfinite(batch.z[:, :, 0])
    for i, s in enumerate(setups):
        detected[i, : s.start_index + 1] = False  # the two-point start is no update: not projected
    speed = np.linalg.norm(fast.x[:, :, :3], axis=2)
    # the speed bound is met after every update (Newton's passes: 1e-9 relative), and it acts
    assert np.nanmax(np.where(detected, speed, np.nan)) <= MAX_SPEED * (1 + 1e-9)
    unbounded = run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth,
                             [dataclasses.replace(s, max_speed=math.inf) for s in setups], 1)  # fmt: skip
    assert np.nanmax(np.linalg.norm(unbounded.x[:, :, :3], axis=2)) > MAX_SPEED


def test_the_imm_engines_agree_with_both_bounds_active() -> None:
    imm = ImmSettings((0.1, 5.0), ((0.99, 0.01), (0.05, 0.95)), (0.9, 0.1), turns=(None, TIGHT))
    batch, setups = batch_and_setups([], range(2), 0.1, None)
    setups = [dataclasses.replace(s, max_speed=MAX_SPEED) for s in setups]
    fast = imm_engines_agree(batch, setups, imm)
    after_start = batch.t > 10.0  # the two-point start is no update; every scan of these runs is detected
    assert np.nanmax(np.linalg.norm(fast.x[:, after_start, :3], axis=2)) <= MAX_SPEED * (1 + 1e-9)


@pytest.mark.slow
def test_the_ukf_engines_agree_with_the_speed_bound_active() -> None:
    batch, setups = batch_and_setups([], range(2), 1.0, None)
    setups = [dataclasses.replace(s, max_speed=MAX_SPEED) for s in setups]
    fast = run_fast_ukf(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, store_covariance_runs=2)
    ref = reference_batch(
        batch, [run_filterpy_ukf(batch.t, batch.z[i], batch.observer_used[i], s) for i, s in enumerate(setups)]
    )
    assert np.array_equal(fast.failed_at, ref.failed_at)
    assert_engines_agree(fast, ref)
    assert np.nanmax(np.linalg.norm(fast.x[:, batch.t > 10.0, :3], axis=2)) <= MAX_SPEED * (1 + 1e-9)


LEFT = TurnModel(0.0, 0.0, fixed_rate=math.radians(-3.0))
RIGHT = TurnModel(0.0, 0.0, fixed_rate=math.radians(3.0))


def test_an_imm_of_cv_and_left_and_right_fixed_turns_agrees_on_both_engines() -> None:
    """Bar-Shalom et al. 2001, sec. 11.7.3: CV with two turns of known rate. s2 turns clockwise at
    3 deg/s from 300 to 341.7 s, so the right turn's model must take over there."""
    imm = ImmSettings(
        (0.1, 1.0, 1.0), ((0.98, 0.01, 0.01), (0.05, 0.9, 0.05), (0.05, 0.05, 0.9)), (0.8, 0.1, 0.1),
        turns=(None, LEFT, RIGHT),
    )  # fmt: skip
    assert imm.state_dim == 7
    batch, setups = batch_and_setups(["radar.p_detect=0.9"], range(3), 0.1, None)
    fast = imm_engines_agree(batch, setups, imm)
    assert fast.mode_probability is not None
    turn = (batch.t > 310) & (batch.t < 340)
    quiet = (batch.t > 150) & (batch.t < 290)
    right, left = fast.mode_probability[:, turn, 2].mean(), fast.mode_probability[:, turn, 1].mean()
    assert right > 0.5 > left
    assert fast.mode_probability[:, quiet, 0].mean() > 0.5


def test_a_fixed_turn_model_is_the_ct_model_held_at_its_rate() -> None:
    """The 6-state fixed-rate prediction is the CT model's at omega = rate with omega's variance 0:
    the same x and the same 6 x 6 block of F P F^T (to rounding: 1e-12 relative)."""
    from radar_ekf.filters.models import measurement_noise
    from radar_ekf.filters.reference.ekf import make_ekf, set_transition

    rng = np.random.default_rng(5)
    P = random_covariance(rng, 6)
    x = np.array([100.0, -250.0, 3.0, 1e4, -2e4, 500.0])
    R = measurement_noise(50.0, 1e-3, 1e-3)
    fixed = make_ekf(x, P, R, RIGHT)
    set_transition(fixed, 4.0, RIGHT)
    fixed.Q = np.zeros((6, 6))
    fixed.predict(u=np.zeros((3, 1)))
    x7 = np.append(x, math.radians(3.0))
    expected = ct_transition(x7, 4.0)
    F = ct_jacobian(x7, 4.0)[:6, :6]
    np.testing.assert_allclose(fixed.x[:, 0], expected[:6], rtol=1e-14)
    np.testing.assert_allclose(fixed.P, F @ P @ F.T, rtol=1e-12)
