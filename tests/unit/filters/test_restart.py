"""A track restarted after a gap, and the climb-rate bound (models.restart_estimate, the climb
row of models.constrain_estimate): what each must do, and that both engines do it alike."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from radar_ekf.filters.base import ImmSettings, TurnModel
from radar_ekf.filters.fast import steps
from radar_ekf.filters.fast.ekf import run_fast_ekf
from radar_ekf.filters.fast.ukf import run_fast_ukf
from radar_ekf.filters.initialise import positions_and_covariances
from radar_ekf.filters.models import DIM_CT, constrain_estimate, measurement_noise, restart_estimate
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.filters.reference.ukf import run_filterpy_ukf
from tests.unit.filters.engine_agreement import assert_engines_agree
from tests.unit.filters.test_bounds import random_covariance
from tests.unit.filters.test_ct import batch_and_setups, imm_engines_agree, reference_batch

R = measurement_noise(50.0, math.radians(0.1), math.radians(0.5))
NO_ROW = np.full(3, np.nan)
HOLE = slice(200, 231)  # s2's scans 200-230 missed: 31 s without a detection, before its turn at 300 s
RESTART_AFTER = 20.0  # s: the hole restarts the track, the odd missed scan of p_detect 0.9 does not
MAX_SPEED, MAX_CLIMB = 450.0, 2.0  # s2's target flies level at 400 m/s: the climb bound acts on noise


def test_a_restart_puts_the_track_at_the_detection() -> None:
    """Position p(z) with J R J^T + sigma_o^2 I (initialise.positions_and_covariances, the
    two-point start's map); velocity kept, of variance max^2 / 3 per axis (the vertical one's
    from the climb bound); no correlation; omega kept with its prior's variance."""
    rng = np.random.default_rng(11)
    x = np.array([120.0, -80.0, 4.0, 3e4, -2e4, 900.0, 0.02])
    P = random_covariance(rng, DIM_CT)
    z = np.array([25_000.0, 1.1, 0.03])
    restart_estimate(x, P, z, R, NO_ROW, 10.0, MAX_SPEED, MAX_CLIMB, 1e-4)
    position, covariance = positions_and_covariances(z[None], R)
    np.testing.assert_allclose(x[3:6], position[0], rtol=1e-14)  # floating point: libm against numpy
    np.testing.assert_array_equal(x[[0, 1, 2, 6]], [120.0, -80.0, 4.0, 0.02])
    np.testing.assert_allclose(P[3:6, 3:6], covariance[0] + 100.0 * np.eye(3), rtol=1e-12)
    variances = [MAX_SPEED**2 / 3, MAX_SPEED**2 / 3, MAX_CLIMB**2 / 3, 1e-4]
    np.testing.assert_array_equal(np.diag(P)[[0, 1, 2, 6]], variances)
    off_blocks = P.copy()
    off_blocks[3:6, 3:6] = 0.0
    np.testing.assert_array_equal(off_blocks, np.diag(np.diag(off_blocks)))
    row = np.array([100.0, np.nan, np.nan])  # a row's own range sigma
    y = np.zeros(6)
    Q = np.zeros((6, 6))
    restart_estimate(y, Q, z, R, row, 0.0, MAX_SPEED, math.inf, 0.0)
    _, own = positions_and_covariances(z[None], np.diag([1e4, R[1, 1], R[2, 2]]))
    np.testing.assert_allclose(Q[3:6, 3:6], own[0], rtol=1e-12)


def test_the_compiled_restart_and_climb_projection_are_the_python_ones() -> None:
    rng = np.random.default_rng(12)
    for _ in range(20):
        P = random_covariance(rng, DIM_CT)
        x = rng.normal(size=DIM_CT) * np.array([300, 300, 30, 1e4, 1e4, 1e3, 0.2])
        a, b = x.copy(), x.copy()
        assert constrain_estimate(a, P, 200.0, 0.05, 5.0) == steps.constrain_estimate(b, P, 200.0, 0.05, 5.0)
        np.testing.assert_array_equal(a, b)
        z = np.array([rng.uniform(1e3, 1e5), rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.3)])
        Pa, Pb = P.copy(), P.copy()
        restart_estimate(a, Pa, z, R, NO_ROW, 5.0, 300.0, 20.0, 1e-4)
        steps.restart_estimate(b, Pb, z, R, NO_ROW, 5.0, 300.0, 20.0, 1e-4)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(Pa, Pb)


def reference_projection(x: np.ndarray, P: np.ndarray, speed: float, rate: float, climb: float) -> np.ndarray:
    """models.constrain_estimate's passes written again with numpy's solve of the active rows
    (no cofactors): the linear rows first, then the speed's (linearised at each iterate)."""
    x = x.copy()
    rows = {6: math.copysign(rate, x[6])} if abs(x[6]) > rate else {}
    if abs(x[2]) > climb:
        rows[2] = math.copysign(climb, x[2])
    speed_on = not rows and np.linalg.norm(x[:3]) > speed
    for first in range(10):
        speed_on = speed_on or (first > 0 and np.linalg.norm(x[:3]) > speed)
        D = [np.eye(7)[i] for i in rows]
        r = [x[i] - b for i, b in rows.items()]
        if speed_on:
            d = np.zeros(7)
            d[:3] = x[:3] / np.linalg.norm(x[:3])
            D.append(d)
            r.append(np.linalg.norm(x[:3]) - speed)
        if abs(r[-1]) <= 1e-12 * speed and not any(r[:-1]) if speed_on else not any(r):
            break
        D_ = np.array(D)
        x = x - P @ D_.T @ np.linalg.solve(D_ @ P @ D_.T, np.array(r))
        for i, b in rows.items():
            x[i] = b
    return x


def test_the_three_bounds_project_as_numpy_solves_them() -> None:
    """The cofactor solves against numpy's on random covariances, all three bounds active: the
    same iterates to rounding (1e-9 relative: a few passes of 1e-15 each, floating point)."""
    rng = np.random.default_rng(14)
    for _ in range(20):
        P = random_covariance(rng, DIM_CT)
        x = np.array([300.0, 400.0, -60.0, 1e4, 2e4, 500.0, 0.3])
        expected = reference_projection(x, P, 250.0, 0.1, 20.0)
        constrain_estimate(x, P, 250.0, 0.1, 20.0)
        np.testing.assert_allclose(x, expected, rtol=1e-9)


def test_a_climb_rate_past_its_bound_ends_on_it_with_the_other_bounds() -> None:
    """Alone, the climb row is linear: vz lands on the bound and every state moves by
    P[i, vz] / P[vz, vz] times the excess (Simon 2010, W = P^-1). With the speed and turn-rate
    bounds active too, all three end on their bounds (the speed within 1e-9: its passes)."""
    rng = np.random.default_rng(13)
    P = random_covariance(rng, 6)
    x = np.array([100.0, -50.0, 30.0, 1e4, 2e4, 500.0])
    expected = x - P[:, 2] / P[2, 2] * (x[2] - 10.0)
    assert constrain_estimate(x, P, math.inf, math.inf, 10.0) == 1
    assert x[2] == 10.0
    np.testing.assert_allclose(x, expected, rtol=1e-14)  # floating point: one product and a sum
    for _ in range(20):
        general = random_covariance(rng, DIM_CT)
        y = np.array([300.0, 400.0, -60.0, 1e4, 2e4, 500.0, 0.3])
        assert constrain_estimate(y, general, 250.0, 0.1, 20.0) == 3
        assert y[2] == -20.0 and y[6] == 0.1
        np.testing.assert_allclose(np.linalg.norm(y[:3]), 250.0, rtol=1e-9)


def holed_batch(overrides: list[str], runs: range, sigma_w: float, turn: TurnModel | None):  # type: ignore[no-untyped-def]
    """s2's runs with the hole HOLE, each setup restarting after RESTART_AFTER under both bounds."""
    batch, setups = batch_and_setups(overrides, runs, sigma_w, turn)
    batch.z[:, HOLE] = np.nan
    bounds = {"max_speed": MAX_SPEED, "restart_after": RESTART_AFTER, "max_climb_rate": MAX_CLIMB}
    return batch, [dataclasses.replace(s, **bounds) for s in setups]


def assert_restarted_after_the_hole(batch, track) -> None:  # type: ignore[no-untyped-def]
    """Each run's first detection after the hole, and no other, holds no NIS (a restart: p_detect
    0.9 misses no 20 s here) and the detection's own position; the updates after it hold the
    climb rate to its bound (an IMM's combination of estimates on it: to a few ulps, floating
    point)."""
    detected = np.isfinite(batch.z).all(axis=-1)
    restarted = detected & np.isnan(track.nis) & np.isfinite(track.x[..., 0])
    for n in range(batch.z.shape[0]):
        k = HOLE.stop + int(np.argmax(detected[n, HOLE.stop :]))
        assert np.flatnonzero(restarted[n]).tolist() == [k]
        position, _ = positions_and_covariances(batch.z[n, k][None], R)
        np.testing.assert_allclose(track.x[n, k, 3:6], position[0], rtol=0, atol=1e-6)  # floating point, 1e-6 m
    updated = np.isfinite(track.nis)
    assert np.nanmax(np.where(updated, np.abs(track.x[:, :, 2]), np.nan)) <= MAX_CLIMB * (1 + 1e-14)


@pytest.mark.parametrize("turn", [None, TurnModel(math.radians(0.3), math.radians(3.0), time_constant=20.0)])
def test_the_ekf_engines_agree_on_a_restart(turn: TurnModel | None) -> None:
    batch, setups = holed_batch(["radar.p_detect=0.9"], range(3), 0.1 if turn is None else 5.0, turn)
    fast = run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, len(setups))
    ref = reference_batch(
        batch, [run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], s) for i, s in enumerate(setups)]
    )
    assert (fast.failed_at == -1).all() and np.array_equal(fast.failed_at, ref.failed_at)
    assert_engines_agree(fast, ref)
    assert_restarted_after_the_hole(batch, fast)


def test_the_imm_engines_agree_on_a_restart() -> None:
    """Every model restarts: CV, CT and a fixed-rate turn (their mixing states' omega rows)."""
    ct = TurnModel(math.radians(0.3), math.radians(3.0), time_constant=20.0)
    right = TurnModel(0.0, math.radians(2.0), fixed_rate=math.radians(3.0))  # its prior sigma unused: omega held
    imm = ImmSettings(
        (0.1, 5.0, 1.0), ((0.98, 0.01, 0.01), (0.05, 0.9, 0.05), (0.05, 0.05, 0.9)), (0.8, 0.1, 0.1),
        turns=(None, ct, right),
    )  # fmt: skip
    batch, setups = holed_batch(["radar.p_detect=0.9"], range(2), 0.1, None)
    fast = imm_engines_agree(batch, setups, imm)
    assert_restarted_after_the_hole(batch, fast)


@pytest.mark.slow
def test_the_ukf_engines_agree_on_a_restart() -> None:
    batch, setups = holed_batch([], range(2), 1.0, None)
    fast = run_fast_ukf(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, store_covariance_runs=2)
    ref = reference_batch(
        batch, [run_filterpy_ukf(batch.t, batch.z[i], batch.observer_used[i], s) for i, s in enumerate(setups)]
    )
    assert np.array_equal(fast.failed_at, ref.failed_at)
    assert_engines_agree(fast, ref)
    assert_restarted_after_the_hole(batch, fast)


def test_the_start_is_held_to_the_bounds_too() -> None:
    """A two-point start (its climb rate hundreds of m/s at long range) followed by a gap would
    coast on its unbounded velocity: filter_setups projects X(0|0) as an update's estimate."""
    from radar_ekf.experiments.single import filter_setups
    from radar_ekf.scenario.loading import load_scenario
    from tests.conftest import SCENARIOS

    scenario = load_scenario(SCENARIOS / "s2.yaml")
    batch, free = batch_and_setups([], range(20), 0.1, None)
    held = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=True, max_speed=MAX_SPEED,
                         max_climb_rate=0.5)  # fmt: skip
    climbs = np.array([s.x0[2] for s in free])
    assert (np.abs(climbs) > 0.5).any()  # s2's starts climb at noise's rate: the bound acts
    for before, after in zip(free, held, strict=True):
        assert abs(after.x0[2]) <= 0.5 and np.linalg.norm(after.x0[:3]) <= MAX_SPEED * (1 + 1e-9)
        if abs(before.x0[2]) <= 0.5 and np.linalg.norm(before.x0[:3]) <= MAX_SPEED:
            np.testing.assert_array_equal(after.x0, before.x0)  # inside the bounds: left as it is


def test_a_climb_rate_that_brings_the_speed_inside_leaves_the_speed_free() -> None:
    """A two-point start at 72 km climbing at 438 m/s (a run of flights-compare): the climb rate
    clamped to 40 m/s brings the speed inside 350 m/s, so the speed's row is not held, and the
    horizontal velocity moves only by its correlation with the climb rate (here none)."""
    P = np.diag([900.0, 900.0, 90_000.0, 2e4, 2e4, 4e5])
    x = np.array([-87.6, -70.9, 437.9, 5e4, 4e4, 2e3])
    assert constrain_estimate(x, P, 350.0, math.inf, 40.0) == 1
    np.testing.assert_array_equal(x[[0, 1, 2]], [-87.6, -70.9, 40.0])
    assert np.linalg.norm(x[:3]) < 350.0
