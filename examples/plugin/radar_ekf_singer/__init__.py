"""A Singer-model EKF as a radar-ekf plugin (docs/plugins.md).

Singer (IEEE TAES 6(4), 1970): each axis's acceleration is a first-order Markov process,
``da/dt = -a / tau + w``, ``w`` white with spectral density ``2 sigma_m^2 / tau``, so that the
acceleration has standard deviation ``sigma_m`` and correlation time ``tau``. Per axis the state
is ``[r, v, a]`` with ``A = [[0, 1, 0], [0, 0, 1], [0, 0, -1/tau]]``; ``F = expm(A dt)`` and
``Q`` follow by Van Loan's method (exact for the continuous model). The measurement model is
radar-ekf's own (range, bearing, elevation, the bearing innovation wrapped), and the update is
the Joseph form. radar-ekf reads the six states ``[vx, vy, vz, Rx, Ry, Rz]``.

``params``: ``tau_s`` (default 20 s), ``sigma_m_mps2`` (default 10 m/s^2).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from radar_ekf.filters.models import measurement_function, measurement_jacobian, measurement_residual

# MODEL.md order of the first six states, then the accelerations: index of each (axis, [r, v, a]).
ORDER = [(axis, 1) for axis in range(3)] + [(axis, 0) for axis in range(3)] + [(axis, 2) for axis in range(3)]


def singer_axis(dt: float, tau: float, sigma_m: float) -> tuple[np.ndarray, np.ndarray]:
    """F and Q of one axis ``[r, v, a]`` over ``dt`` (Van Loan, 1978)."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / tau]])
    G = np.array([[0.0], [0.0], [1.0]])
    q = 2.0 * sigma_m**2 / tau
    block = np.zeros((6, 6))
    block[:3, :3] = -A
    block[:3, 3:] = q * (G @ G.T)
    block[3:, 3:] = A.T
    E = expm(block * dt)
    F = E[3:, 3:].T
    Q = F @ E[:3, 3:]
    return F, 0.5 * (Q + Q.T)


def spread(axis_matrix: np.ndarray) -> np.ndarray:
    """A per-axis 3 x 3 matrix as the 9 x 9 one of the state in ORDER (axes independent)."""
    out = np.zeros((9, 9))
    for i, (ai, ki) in enumerate(ORDER):
        for j, (aj, kj) in enumerate(ORDER):
            if ai == aj:
                out[i, j] = axis_matrix[ki, kj]
    return out


class SingerEKF:
    def __init__(self, x0: np.ndarray, P0: np.ndarray, tau: float, sigma_m: float) -> None:
        self.x = np.concatenate((x0, np.zeros(3)))
        self.P = np.zeros((9, 9))
        self.P[:6, :6] = P0
        self.P[6:, 6:] = sigma_m**2 * np.eye(3)  # the acceleration's stationary spread
        self.tau, self.sigma_m = tau, sigma_m
        self.cached: tuple[float, np.ndarray, np.ndarray] | None = None

    def predict(self, dt: float, observer_shift: np.ndarray) -> None:
        if self.cached is None or self.cached[0] != dt:
            F, Q = singer_axis(dt, self.tau, self.sigma_m)
            self.cached = (dt, spread(F), spread(Q))
        _, F, Q = self.cached
        self.x = F @ self.x
        self.x[3:6] -= observer_shift  # the position is relative to the moving observer
        self.P = F @ self.P @ F.T + Q

    def update(self, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        H = np.zeros((3, 9))
        H[:, :6] = measurement_jacobian(self.x[:6])
        y = measurement_residual(z, measurement_function(self.x[:6]))
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T
        self.x = self.x + K @ y
        IKH = np.eye(9) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ R @ K.T
        self.P = 0.5 * (self.P + self.P.T)
        nis = float(y @ np.linalg.solve(S, y))
        x, P = self.estimate()
        return x, P, nis

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        return self.x[:6].copy(), self.P[:6, :6].copy()


def make_filter(setup):  # type: ignore[no-untyped-def]
    """The factory radar-ekf calls per run (entry point ``singer``)."""
    params = dict(setup.params)
    unknown = set(params) - {"tau_s", "sigma_m_mps2"}
    if unknown:
        raise ValueError(f"unknown params {sorted(unknown)}; expected tau_s, sigma_m_mps2")
    return SingerEKF(setup.x0, setup.P0, float(params.get("tau_s", 20.0)), float(params.get("sigma_m_mps2", 10.0)))
