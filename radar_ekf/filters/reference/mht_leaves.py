"""The reference engine's filter steps of the MHT's leaves (filters/mht_tracker.LeafSteps): one
filterpy EKF (the CV model, or reference/ekf.py's TurningEKF for the CT model), loaded with each
leaf's estimate in turn, predicting with Q fixed and updating with our HJacobian/Hx and wrapped
residual (reference/update.py, whose checks fail an update); the gate's NIS against
``S = H P H^T + R`` in numpy, as reference/gnn_tracker.py's."""

from __future__ import annotations

import numpy as np

from radar_ekf.filters.base import TurnModel
from radar_ekf.filters.models import DIM_X, measurement_function, measurement_jacobian
from radar_ekf.filters.reference.ekf import base_process_noise, make_ekf, set_transition
from radar_ekf.filters.reference.update import update_with
from radar_ekf.geometry import FloatArray, wrap_pi


class ReferenceLeaves:
    """filters/mht_tracker.LeafSteps over one filterpy EKF."""

    def __init__(self, sigma_w: float, R: FloatArray, turn: TurnModel | None) -> None:
        self.sigma_w, self.R, self.turn = sigma_w, R, turn
        self.ekf = make_ekf(np.zeros(DIM_X), np.eye(DIM_X), R, turn)

    def _load(self, x: FloatArray, P: FloatArray) -> None:
        self.ekf.x = x.reshape(-1, 1).copy()
        self.ekf.P = P.copy()

    def predict(self, xs: FloatArray, Ps: FloatArray, dt: float, shift: FloatArray) -> tuple[FloatArray, FloatArray]:
        Q = base_process_noise(dt, self.sigma_w, self.turn)
        priors_x, priors_P = np.empty_like(xs), np.empty_like(Ps)
        for i in range(xs.shape[0]):
            self._load(xs[i], Ps[i])
            set_transition(self.ekf, dt, self.turn)  # Phi(dt), or the CT Jacobian at the leaf's state
            self.ekf.Q = Q
            self.ekf.predict(u=shift.reshape(3, 1))
            priors_x[i], priors_P[i] = self.ekf.x[:, 0], self.ekf.P
        return priors_x, priors_P

    def gate(self, xs: FloatArray, Ps: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        d2 = np.empty((xs.shape[0], z.shape[0]))
        log_det_s = np.empty(xs.shape[0])
        for i in range(xs.shape[0]):  # a CT leaf's omega does not enter h: H P H^T is that of [v, r]
            H = measurement_jacobian(xs[i, :DIM_X])
            S = H @ Ps[i, :DIM_X, :DIM_X] @ H.T + self.R
            sign, log_det = np.linalg.slogdet(S) if np.isfinite(S).all() else (0.0, np.nan)
            if not (sign > 0.0 and np.isfinite(log_det)):  # S singular: no detection in its gate (as the fast engine)
                d2[i], log_det_s[i] = np.inf, np.inf
                continue
            y = z - measurement_function(xs[i, :DIM_X])
            y[:, 1] = wrap_pi(y[:, 1])
            d2[i] = np.einsum("mi,mi->m", y, np.linalg.solve(S, y.T).T)
            log_det_s[i] = float(log_det)
        return d2, log_det_s

    def update(self, xs: FloatArray, Ps: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray, np.ndarray]:
        posterior_x, posterior_P = np.empty_like(xs), np.empty_like(Ps)
        failed = np.zeros(xs.shape[0], dtype=bool)
        for g in range(xs.shape[0]):
            self._load(xs[g], Ps[g])
            failed[g] = update_with(self.ekf, z[g], self.R)[0] != 0
            posterior_x[g], posterior_P[g] = self.ekf.x[:, 0], self.ekf.P
        return posterior_x, posterior_P, failed
