"""The equations of MODEL.md: Jacobian, residual wrap, Q, and the motion model."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.filters.models import (
    control_matrix,
    measurement_function,
    measurement_jacobian,
    measurement_residual,
    noise_gain,
    process_noise,
    transition_matrix,
)
from radar_ekf.geometry import (
    cartesian_to_polar,
    polar_to_cartesian,
    polar_to_cartesian_jacobian,
    wrap_pi,
)

EPS = np.finfo(float).eps


def central_difference_jacobian(x: np.ndarray, step: float) -> np.ndarray:
    """dh/dx by central differences, the bearing difference wrapped so that a step across
    +-180 deg is a small angle, not 2 pi."""
    jac = np.zeros((3, x.size))
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = step
        diff = measurement_function(x + dx) - measurement_function(x - dx)
        diff[1] = wrap_pi(diff[1])
        jac[:, j] = diff / (2 * step)
    return jac


# Relative positions (m): generic, bearing just either side of +-180 deg (target due south),
# elevation near 0 (Rz ~ 0), steep elevation, short and long range.
POSITIONS = [
    (1500.0, 2500.0, 300.0),
    (0.5, -3000.0, 10.0),  # bearing +179.99 deg
    (-0.5, -3000.0, -10.0),  # bearing -179.99 deg
    (0.0, -3000.0, 10.0),  # bearing exactly 180 deg: the difference steps across the wrap
    (2000.0, -1000.0, 0.0),  # Rz = 0
    (2000.0, -1000.0, 1e-3),  # Rz ~ 0
    (300.0, 400.0, 2000.0),  # elevation ~ 76 deg
    (80.0, -60.0, 5.0),  # 100 m
    (150_000.0, 120_000.0, 3000.0),  # 190 km
]


@pytest.mark.parametrize("rel", POSITIONS)
def test_jacobian_matches_central_difference(rel: tuple[float, float, float]) -> None:
    """Analytic H against a central difference with step h = 1e-4 R.

    Tolerance: the central difference's truncation error is h^2/6 |h'''|, of order
    (h/R)^2 = 1e-8 relative; its round-off is eps |h| / h, below 1e-11 relative here. A relative
    tolerance of 1e-6 with an absolute floor of 1e-12 (rad/m, smaller than any entry that is
    not exactly zero) therefore fails for any real error and never for floating point.
    """
    x = np.array([120.0, -340.0, 5.0, *rel])
    step = 1e-4 * np.linalg.norm(rel)
    numeric = central_difference_jacobian(x, step)
    analytic = measurement_jacobian(x)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-12)
    assert np.all(analytic[:, :3] == 0.0), "velocity columns of H are zero"


def test_jacobian_rows_are_the_horizontal_plane_elevation_form() -> None:
    """Row 3 is dE/dr for E above the horizontal plane (MODEL.md), not the paper's zenith form."""
    rx, ry, rz = 1200.0, -800.0, 500.0
    r2 = rx * rx + ry * ry + rz * rz
    rxy = np.hypot(rx, ry)
    expected = [-rx * rz / (r2 * rxy), -ry * rz / (r2 * rxy), rxy / r2]
    np.testing.assert_allclose(measurement_jacobian(np.array([0, 0, 0, rx, ry, rz]))[2, 3:], expected, rtol=1e-14)


def test_measurement_function_conventions() -> None:
    """Bearing from north clockwise, elevation above the horizon (MODEL.md, Frames and angles)."""
    east = measurement_function(np.array([0, 0, 0, 1000.0, 0.0, 0.0]))
    north_up = measurement_function(np.array([0, 0, 0, 0.0, 1000.0, 1000.0]))
    south = measurement_function(np.array([0, 0, 0, 0.0, -1000.0, 0.0]))
    np.testing.assert_allclose(east, [1000.0, np.pi / 2, 0.0], atol=1e-15)
    np.testing.assert_allclose(north_up, [np.sqrt(2) * 1000.0, 0.0, np.pi / 4], atol=1e-12)
    assert south[1] == pytest.approx(np.pi)


def test_polar_round_trip_and_jacobian() -> None:
    z = np.array([2500.0, np.radians(-170.0), np.radians(12.0)])
    back = cartesian_to_polar(polar_to_cartesian(*z))
    np.testing.assert_allclose(back, z, rtol=1e-13)
    jac = polar_to_cartesian_jacobian(*z)
    steps = np.array([1e-3, 1e-7, 1e-7])
    numeric = np.column_stack(
        [
            (polar_to_cartesian(*(z + d)) - polar_to_cartesian(*(z - d))) / (2 * s)
            for d, s in zip(np.diag(steps), steps, strict=True)
        ]
    )
    # Truncation error ~ (step)^2 relative; round-off ~ eps * 2500 / 1e-7 = 6e-6 m/rad absolute.
    np.testing.assert_allclose(jac, numeric, rtol=1e-6, atol=1e-4)


@pytest.mark.parametrize(
    ("z_deg", "zhat_deg", "expected_deg"),
    [(179.9, -179.9, -0.2), (-179.9, 179.9, 0.2), (10.0, 5.0, 5.0), (180.0, -180.0, 0.0), (-90.0, 90.0, 180.0)],
)
def test_residual_wraps_bearing(z_deg: float, zhat_deg: float, expected_deg: float) -> None:
    z = np.array([1000.0, np.radians(z_deg), 0.1])
    zhat = np.array([990.0, np.radians(zhat_deg), 0.05])
    y = measurement_residual(z, zhat)
    assert y[0] == pytest.approx(10.0)
    assert y[2] == pytest.approx(0.05)
    assert np.degrees(y[1]) == pytest.approx(expected_deg, abs=1e-9)


def test_wrap_pi_interval() -> None:
    """Wrapped angles lie in (-pi, pi]; -pi itself maps to +pi."""
    angles = np.linspace(-20.0, 20.0, 4001)
    wrapped = wrap_pi(angles)
    assert np.all(wrapped > -np.pi) and np.all(wrapped <= np.pi)
    np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-12)
    assert wrap_pi(-np.pi) == pytest.approx(np.pi)


@pytest.mark.parametrize("dt", [0.01, 1.0, 2.5, 10.0])
def test_process_noise_is_gamma_gamma_transpose(dt: float) -> None:
    """Q = sigma_w^2 Gamma Gamma^T, symmetric PSD of rank 3, with the blocks of MODEL.md."""
    sigma_w = 0.7
    q = process_noise(dt, sigma_w)
    gamma = noise_gain(dt)
    eye = np.eye(3)
    blocks = sigma_w**2 * np.block([[dt**2 * eye, dt**3 / 2 * eye], [dt**3 / 2 * eye, dt**4 / 4 * eye]])
    np.testing.assert_allclose(q, sigma_w**2 * gamma @ gamma.T, rtol=1e-15)
    np.testing.assert_allclose(q, blocks, rtol=1e-15)
    assert np.array_equal(q, q.T)
    eigenvalues = np.linalg.eigvalsh(q)
    # PSD up to round-off: eigenvalues >= -eps * largest eigenvalue * dim.
    assert eigenvalues.min() >= -6 * EPS * eigenvalues.max()
    assert np.sum(eigenvalues > 1e-9 * eigenvalues.max()) == 3


def test_motion_model_with_observer_displacement_is_exact_for_constant_velocities() -> None:
    """X(k+1) = Phi X(k) + B u with u = o(k+1) - o(k) propagates a constant-velocity target
    seen from a constant-velocity observer exactly (eq. 2-4 with the sign of eq. 4 corrected)."""
    dt = 2.0
    target_velocity = np.array([150.0, -200.0, 3.0])
    observer_velocity = np.array([20.0, 5.0, 0.0])
    relative = np.array([1000.0, 3000.0, 50.0])
    x = np.concatenate((target_velocity, relative))
    u = observer_velocity * dt
    x_next = transition_matrix(dt) @ x + control_matrix() @ u
    expected_relative = relative + (target_velocity - observer_velocity) * dt
    np.testing.assert_allclose(x_next, np.concatenate((target_velocity, expected_relative)), rtol=1e-15)


# --- the coordinated-turn model ------------------------------------------------------------

CT_STATES = [
    np.array([200.0, -150.0, 5.0, 30_000.0, -12_000.0, 2_000.0, w])
    for w in (0.0, 1e-9, 1e-4, np.radians(3.0), 0.5, -np.radians(6.0))
]


@pytest.mark.parametrize("x", CT_STATES, ids=["0", "1e-9", "1e-4", "3dps", "0.5", "-6dps"])
@pytest.mark.parametrize("dt", [0.1, 1.0, 5.0])
def test_ct_jacobian_matches_central_differences(x: np.ndarray, dt: float) -> None:
    """Each column against ``(f(x + h e_i) - f(x - h e_i)) / 2h``, h scaled to the component
    (1e-5 of it, 1e-7 rad/s for omega): truncation h^2 |f'''| / 6 and rounding eps |f| / h stay
    under 1e-6 of the column's scale, so rtol 1e-6 of it."""
    from radar_ekf.filters.models import DIM_CT, ct_jacobian, ct_transition

    jac = ct_jacobian(x, dt)
    for i in range(DIM_CT):
        h = 1e-7 if i == 6 else 1e-5 * max(abs(x[i]), 1.0)
        step = np.zeros(DIM_CT)
        step[i] = h
        numeric = (ct_transition(x + step, dt) - ct_transition(x - step, dt)) / (2 * h)
        scale = max(np.abs(numeric).max(), 1.0)
        np.testing.assert_allclose(jac[:, i], numeric, rtol=0, atol=1e-6 * scale, err_msg=f"column {i}")


def test_ct_at_zero_turn_rate_is_the_cv_model() -> None:
    """omega = 0 gives Phi X exactly (A = dt, B = 0 from the series), and the Jacobian's CV
    block is Phi; a turn rate of 1e-12 rad/s moves the prediction by the rotation's first order
    only: at most |omega dt| |v| on a velocity and dt |omega dt| |v| on a position (no 0/0)."""
    from radar_ekf.filters.models import ct_jacobian, ct_transition

    x = CT_STATES[0]
    for dt in (0.5, 1.0, 10.0):
        np.testing.assert_array_equal(ct_transition(x, dt)[:6], transition_matrix(dt) @ x[:6])
        np.testing.assert_array_equal(ct_jacobian(x, dt)[:6, :6], transition_matrix(dt))
        tiny = x.copy()
        tiny[6] = 1e-12
        moved = ct_transition(tiny, dt)[:6] - transition_matrix(dt) @ x[:6]
        first_order = abs(tiny[6] * dt) * np.linalg.norm(x[:2])
        assert np.all(np.abs(moved[:3]) <= first_order * (1 + 1e-6))
        assert np.all(np.abs(moved[3:]) <= dt * first_order * (1 + 1e-6) + 1e-11)  # + rounding of 1e4 m


def test_turn_coefficients_series_equals_the_closed_forms(monkeypatch: pytest.MonkeyPatch) -> None:
    """At the threshold |omega dt| = 0.1 and at 0.05, the series and the closed forms (forced
    by moving the threshold) agree to 1e-13 relative: the neglected series term is under 1e-16
    of the value, the closed forms' derivatives lose eps / theta^2 = 2e-14 (theta = 0.1) to
    cancellation; at 0.05, 9e-14."""
    import radar_ekf.filters.models as models

    for theta in (0.1, 0.05, -0.1):
        monkeypatch.setattr(models, "TURN_SERIES_BELOW", 1.0)
        series = models.turn_coefficients(theta, 1.0)
        monkeypatch.setattr(models, "TURN_SERIES_BELOW", 0.0)
        closed = models.turn_coefficients(theta, 1.0)
        np.testing.assert_allclose(series, closed, rtol=1e-13 if abs(theta) >= 0.1 else 4e-13, err_msg=str(theta))


def test_ct_propagates_a_noise_free_turn_exactly() -> None:
    """Scenario 2's 3 deg/s turn (the simulator's exact arc, truth/planned.Segment), propagated
    from its start with ct_transition at 1 s steps over its 41 s: position within 1e-6 m and
    velocity within 1e-9 m/s at every step (floating point over 41 steps of 10-km positions)."""
    from radar_ekf.filters.models import ct_transition
    from radar_ekf.truth.planned import Segment

    turn = Segment(300.0, 341.0, np.array([10_000.0, 20_000.0, 1_000.0]), np.radians(120.0), 300.0, 2.0,
                   np.radians(3.0))  # fmt: skip
    times = np.arange(300.0, 342.0)
    position, velocity = turn.evaluate(times)
    x = np.concatenate((velocity[0], position[0], [turn.omega]))
    for k in range(1, times.size):
        x = ct_transition(x, 1.0)
        np.testing.assert_allclose(x[3:6], position[k], rtol=0, atol=1e-6)
        np.testing.assert_allclose(x[:3], velocity[k], rtol=0, atol=1e-9)


def test_ct_process_noise_adds_the_turn_rate_walk_to_the_cv_noise() -> None:
    from radar_ekf.filters.models import ct_process_noise

    q = ct_process_noise(2.0, 0.5, 0.01)
    np.testing.assert_array_equal(q[:6, :6], process_noise(2.0, 0.5))
    assert q[6, 6] == pytest.approx((0.01 * 2.0) ** 2) and not q[6, :6].any() and not q[:6, 6].any()
