"""The reference engine's filter steps of the MHT's leaves (filters/mht_tracker.LeafSteps): one
filterpy EKF (the CV model, or reference/ekf.py's TurningEKF for the CT model), loaded with each
leaf's estimate in turn, predicting with Q fixed and updating with our HJacobian/Hx and wrapped
residual (reference/update.py, whose checks fail an update); or, for an IMM per hypothesis, one
filterpy EKF per model loaded with the leaf's models, driven through reference/imm.py's cycle as
reference/track_imm.py drives a GNN track's. The gate's NIS against ``S = H P H^T + R`` of the
leaf's (combined) prior, in numpy, as reference/gnn_tracker.py's."""

from __future__ import annotations

import numpy as np

from radar_ekf.filters.base import NIS_IMPLAUSIBLE, ImmSettings, TurnModel
from radar_ekf.filters.models import DIM_X, measurement_function, measurement_jacobian
from radar_ekf.filters.reference.ekf import base_process_noise, make_ekf, set_transition
from radar_ekf.filters.reference.imm import mix, mix_and_predict, mixing_estimates, mode_posterior, model_update
from radar_ekf.filters.reference.track_imm import process_noises
from radar_ekf.filters.reference.update import update_with
from radar_ekf.geometry import FloatArray, wrap_pi

State = tuple[FloatArray, ...]


def gate_priors(xs: FloatArray, Ps: FloatArray, z: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Every detection's NIS (L, M) against each prior and ``ln |S|`` (L,); a leaf whose S is
    singular gates nothing (infinite, as the fast engine)."""
    d2 = np.empty((xs.shape[0], z.shape[0]))
    log_det_s = np.empty(xs.shape[0])
    for i in range(xs.shape[0]):  # a CT leaf's omega does not enter h: H P H^T is that of [v, r]
        H = measurement_jacobian(xs[i, :DIM_X])
        S = H @ Ps[i, :DIM_X, :DIM_X] @ H.T + R
        sign, log_det = np.linalg.slogdet(S) if np.isfinite(S).all() else (0.0, np.nan)
        if not (sign > 0.0 and np.isfinite(log_det)):
            d2[i], log_det_s[i] = np.inf, np.inf
            continue
        y = z - measurement_function(xs[i, :DIM_X])
        y[:, 1] = wrap_pi(y[:, 1])
        d2[i] = np.einsum("mi,mi->m", y, np.linalg.solve(S, y.T).T)
        log_det_s[i] = float(log_det)
    return d2, log_det_s


class ReferenceLeaves:
    """filters/mht_tracker.LeafSteps over one filterpy EKF; a leaf's state is ``(x, P)``."""

    def __init__(self, sigma_w: float, R: FloatArray, turn: TurnModel | None) -> None:
        self.sigma_w, self.R, self.turn = sigma_w, R, turn
        self.ekf = make_ekf(np.zeros(DIM_X), np.eye(DIM_X), R, turn)

    def _load(self, x: FloatArray, P: FloatArray) -> None:
        self.ekf.x = x.reshape(-1, 1).copy()
        self.ekf.P = P.copy()

    def start(self, x0: FloatArray, P0: FloatArray) -> State:
        return (x0, P0) if self.turn is None else self.turn.augmented_start(x0, P0)

    def predict(self, batch: State, dt: float, shift: FloatArray) -> State:
        xs, Ps = batch
        Q = base_process_noise(dt, self.sigma_w, self.turn)
        priors_x, priors_P = np.empty_like(xs), np.empty_like(Ps)
        for i in range(xs.shape[0]):
            self._load(xs[i], Ps[i])
            set_transition(self.ekf, dt, self.turn)  # Phi(dt), or the CT Jacobian at the leaf's state
            self.ekf.Q = Q
            self.ekf.predict(u=shift.reshape(3, 1))
            priors_x[i], priors_P[i] = self.ekf.x[:, 0], self.ekf.P
        return priors_x, priors_P

    def gate(self, batch: State, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        return gate_priors(batch[0], batch[1], z, self.R)

    def update(self, batch: State, z: FloatArray) -> tuple[State, np.ndarray]:
        xs, Ps = batch
        posterior_x, posterior_P = np.empty_like(xs), np.empty_like(Ps)
        failed = np.zeros(xs.shape[0], dtype=bool)
        for g in range(xs.shape[0]):
            self._load(xs[g], Ps[g])
            failed[g] = update_with(self.ekf, z[g], self.R)[0] != 0
            posterior_x[g], posterior_P[g] = self.ekf.x[:, 0], self.ekf.P
        return (posterior_x, posterior_P), failed


class ReferenceImmLeaves:
    """filters/mht_tracker.LeafSteps with an IMM per hypothesis; a leaf's state is ``(x, P,
    models' x (M, n), models' P (M, n, n), mu (M,))``, the first two the models' mix with ``mu``
    (in the mixing states, n: six, or seven with a CT model), the models' estimates in the mixing
    states too (a CV model's omega 0 of variance 0). The cycle is the GNN-IMM track's: mixing and
    prediction, the gate and the score by the combined prior, every model updated with the
    leaf's detection and ``mu`` from their likelihoods; a missed scan keeps the predicted ``c``."""

    def __init__(self, imm: ImmSettings, R: FloatArray) -> None:
        self.imm, self.R = imm, R
        self.turns = [imm.turn(j) for j in range(imm.models)]
        self.filters = [make_ekf(np.zeros(DIM_X), np.eye(DIM_X), R, turn) for turn in self.turns]
        self.transition = np.asarray(imm.transition, dtype=float)
        self.initial = np.asarray(imm.initial_probability, dtype=float)

    def _load(self, models_x: FloatArray, models_P: FloatArray) -> None:
        for j, ekf in enumerate(self.filters):
            own = ekf.dim_x  # a CV model takes the six states of its mixing-state estimate
            ekf.x = models_x[j, :own].reshape(own, 1).copy()
            ekf.P = models_P[j, :own, :own].copy()

    def _state(self, mu: FloatArray) -> State:
        means, covariances = mixing_estimates(self.filters, self.imm.state_dim)
        return (*mix(means, covariances, mu), np.stack(means), np.stack(covariances), mu)

    def start(self, x0: FloatArray, P0: FloatArray) -> State:
        for j, ekf in enumerate(self.filters):  # every model at the two-point estimate (a CT one's omega its prior)
            started = make_ekf(x0, P0, self.R, self.turns[j])
            ekf.x, ekf.P = started.x, started.P
        return self._state(self.initial.copy())

    def predict(self, batch: State, dt: float, shift: FloatArray) -> State:
        q_models = process_noises(self.imm, dt)
        priors = []
        for i in range(batch[0].shape[0]):
            self._load(batch[2][i], batch[3][i])
            predicted = mix_and_predict(self.filters, batch[4][i], self.transition, self.imm.state_dim, dt,
                                        self.turns, q_models, shift.reshape(3, 1))  # fmt: skip
            priors.append(self._state(predicted))
        return tuple(np.stack(member) for member in zip(*priors, strict=True))

    def gate(self, batch: State, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        return gate_priors(batch[0], batch[1], z, self.R)

    def update(self, batch: State, z: FloatArray) -> tuple[State, np.ndarray]:
        failed = np.zeros(batch[0].shape[0], dtype=bool)
        posteriors = []
        for g in range(batch[0].shape[0]):
            nis = gate_priors(batch[0][g : g + 1], batch[1][g : g + 1], z[g : g + 1], self.R)[0][0, 0]
            self._load(batch[2][g], batch[3][g])
            log_likelihood = np.zeros(len(self.filters))
            for j, ekf in enumerate(self.filters):
                code, log_likelihood[j] = model_update(ekf, z[g], self.R)
                if code:
                    failed[g] = True
                    break
            mu = batch[4][g] if failed[g] else mode_posterior(batch[4][g], log_likelihood)
            failed[g] = failed[g] or not nis <= NIS_IMPLAUSIBLE  # the combined prior's NIS, as the GNN-IMM's check
            posteriors.append(self._state(mu))
        return tuple(np.stack(member) for member in zip(*posteriors, strict=True)), failed
