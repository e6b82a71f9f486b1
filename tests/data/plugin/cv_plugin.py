"""Test plugins for radar-ekf (tests/integration/test_plugins.py, tests/unit/filters/test_plugin.py):
``make_cv`` is MODEL.md's constant-velocity EKF with fixed Q written against the plugin
protocol, so it must reproduce the built-in fixed-Q EKF; ``make_flaky`` raises in the update of
the runs whose initial vz estimate is negative (about half: the true vz is 0)
at the 50th update, and ``make_nan`` returns NaN there."""

from __future__ import annotations

import numpy as np

from radar_ekf.filters.models import (
    control_matrix,
    measurement_function,
    measurement_jacobian,
    measurement_residual,
    transition_matrix,
)


class ConstantVelocityEKF:
    def __init__(self, setup, fail: str = "") -> None:  # type: ignore[no-untyped-def]
        self.x, self.P, self.setup = setup.x0.copy(), setup.P0.copy(), setup
        self.fail, self.updates = fail, 0
        self.sigma_w = float(setup.params.get("sigma_w_mps2", setup.sigma_w))

    def predict(self, dt: float, observer_shift: np.ndarray) -> None:
        F = transition_matrix(dt)
        self.x = F @ self.x + control_matrix() @ observer_shift
        self.P = F @ self.P @ F.T + self.setup.process_noise(dt) * (self.sigma_w / self.setup.sigma_w) ** 2

    def update(self, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        self.updates += 1
        if self.fail and self.updates == 50 and self.setup.x0[2] < 0:
            if self.fail == "raise":
                raise RuntimeError("the plugin's own bug")
            return np.full(6, np.nan), self.P, 1.0
        H = measurement_jacobian(self.x)
        y = measurement_residual(z, measurement_function(self.x))
        S = H @ self.P @ H.T + R
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ y
        IKH = np.eye(6) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ R @ K.T
        self.P = 0.5 * (self.P + self.P.T)
        return self.x.copy(), self.P.copy(), float(y @ np.linalg.solve(S, y))

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        return self.x.copy(), self.P.copy()


def make_cv(setup):  # type: ignore[no-untyped-def]
    return ConstantVelocityEKF(setup)


def make_flaky(setup):  # type: ignore[no-untyped-def]
    return ConstantVelocityEKF(setup, "raise")


def make_nan(setup):  # type: ignore[no-untyped-def]
    return ConstantVelocityEKF(setup, "nan")
