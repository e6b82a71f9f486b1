"""The fast engine's filter steps of the MHT's leaves (filters/mht_tracker.LeafSteps): every leaf
of a scan in one compiled call, with the EKF steps the other kernels share (steps.py: the CV or
CT prediction with Q fixed, the innovation with its wrapped bearing, the Joseph-form update and
its checks), or with an IMM per hypothesis the IMM cycle's (imm_cycle.py: mixing and prediction,
every model's update and the mode probabilities), so the hypotheses' states are the reference
engine's to rounding. The hypotheses themselves (tracking/mht.py) are the same Python in both
engines.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radar_ekf.filters.base import NIS_IMPLAUSIBLE, ImmSettings, TurnModel
from radar_ekf.filters.fast.imm_cycle import mix_and_predict_into, models_update
from radar_ekf.filters.fast.linalg import mix_into, quadratic3
from radar_ekf.filters.fast.marshal import imm_arrays
from radar_ekf.filters.fast.steps import (
    ct_predict,
    ct_process_noise_into,
    innovation,
    predict,
    process_noise_into,
    update,
)
from radar_ekf.filters.models import DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray

State = tuple[FloatArray, ...]


@njit(cache=True, error_model="numpy")
def predict_leaves(xs: FloatArray, Ps: FloatArray, dt: float, shift: FloatArray, sigma_w: float, turn: bool,
                   turn_rate_noise: float, out_x: FloatArray, out_P: FloatArray) -> None:  # fmt: skip
    """Each leaf's prior into ``out_x``, ``out_P`` (steps.predict or steps.ct_predict, Q fixed)."""
    n_x = xs.shape[1]
    Q, F, tmp = np.zeros((n_x, n_x)), np.zeros((n_x, n_x)), np.empty((n_x, n_x))
    if turn:
        ct_process_noise_into(Q, dt, sigma_w, turn_rate_noise)
    else:
        process_noise_into(Q, dt, sigma_w)
    for i in range(xs.shape[0]):
        out_P[i] = Ps[i]
        if turn:
            ct_predict(xs[i], out_P[i], Q, 1.0, dt, shift, out_x[i], F, tmp, 1.0)  # a random walk (tau inf)
        else:
            predict(xs[i], out_P[i], Q, 1.0, dt, shift, out_x[i], tmp)


@njit(cache=True, error_model="numpy")
def gate_leaves(xs: FloatArray, Ps: FloatArray, z: FloatArray, R: FloatArray, d2: FloatArray,
                log_det_s: FloatArray) -> None:  # fmt: skip
    """Every detection's NIS against each prior into ``d2`` (L, M; infinite where S is singular)
    and ``ln |S|`` into ``log_det_s`` (as the picture's kernel, gnn_tracker.track_run)."""
    n_x = xs.shape[1]
    H, PHT = np.zeros((DIM_Z, n_x)), np.empty((n_x, DIM_Z))
    S, SI, R_k, y = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(DIM_Z)
    no_sigma = np.full(3, np.nan)
    for i in range(xs.shape[0]):
        log_det_s[i] = 0.0
        for j in range(z.shape[0]):
            det = innovation(xs[i], Ps[i], z[j], R, no_sigma, 0.0, H, PHT, S, SI, R_k, y, n_x)
            d2[i, j] = quadratic3(SI, y) if det > 0.0 else np.inf
            log_det_s[i] = math.log(det) if det > 0.0 else np.inf


@njit(cache=True, error_model="numpy")
def update_leaves(xs: FloatArray, Ps: FloatArray, z: FloatArray, R: FloatArray, out_x: FloatArray,
                  out_P: FloatArray, failed: np.ndarray) -> None:  # fmt: skip
    """Each prior updated with its detection (steps.update, Joseph form) into ``out_x``,
    ``out_P``; ``failed`` where S is singular, the update fails or its NIS is implausible."""
    n_x = xs.shape[1]
    H, PHT = np.zeros((DIM_Z, n_x)), np.empty((n_x, DIM_Z))
    S, SI, R_k, y = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(DIM_Z)
    K, KR, IKH, tmp = np.empty((n_x, DIM_Z)), np.empty((n_x, DIM_Z)), np.zeros((n_x, n_x)), np.empty((n_x, n_x))
    chol, scratch, zero = np.zeros((n_x, n_x)), np.empty(n_x), np.zeros(n_x)
    no_sigma = np.full(3, np.nan)
    for g in range(xs.shape[0]):
        det = innovation(xs[g], Ps[g], z[g], R, no_sigma, 0.0, H, PHT, S, SI, R_k, y, n_x)
        if not (det > 0.0 and np.isfinite(det)):
            failed[g] = True
            continue
        nis = quadratic3(SI, y)
        out_P[g] = Ps[g]
        code = update(xs[g], out_P[g], out_x[g], H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, zero, n_x)
        failed[g] = code != 0 or not nis <= NIS_IMPLAUSIBLE


@njit(cache=True, error_model="numpy")
def predict_imm_leaves(models_x: FloatArray, models_P: FloatArray, mus: FloatArray, transition: FloatArray,
                       imm_models: FloatArray, dt: float, shift: FloatArray, out_x: FloatArray, out_P: FloatArray,
                       out_models_x: FloatArray, out_models_P: FloatArray, out_mu: FloatArray) -> None:  # fmt: skip
    """Each IMM leaf's mixing and models' predictions (imm_cycle.mix_and_predict_into; Q_j of
    ``imm_models``' rows, marshal.imm_arrays) into ``out_models_*``, its predicted ``c`` into
    ``out_mu`` and the combined prior into ``out_x``, ``out_P``."""
    models, n_x = models_x.shape[1], models_x.shape[2]
    turn_models = imm_models[:, 1] > 0.5
    Qs = np.zeros((models, n_x, n_x))
    for j in range(models):
        if turn_models[j]:
            ct_process_noise_into(Qs[j], dt, imm_models[j, 0], imm_models[j, 2])
        else:
            process_noise_into(Qs[j], dt, imm_models[j, 0])
    predicted, weights = np.zeros(models), np.zeros(models)
    mixed_x, mixed_P = np.zeros((models, n_x)), np.zeros((models, n_x, n_x))
    F, tmp = np.zeros((n_x, n_x)), np.empty((n_x, n_x))
    for i in range(models_x.shape[0]):
        out_models_x[i], out_models_P[i] = models_x[i], models_P[i]
        mix_and_predict_into(out_models_x[i], out_models_P[i], mus[i], transition, Qs, turn_models, dt, shift,
                             predicted, weights, mixed_x, mixed_P, F, tmp, np.ones(models),
                             np.full(models, np.nan))  # fmt: skip
        for j in range(models):
            out_mu[i, j] = predicted[j]
        mix_into(out_models_x[i], out_models_P[i], out_mu[i], out_x[i], out_P[i])


@njit(cache=True, error_model="numpy")
def update_imm_leaves(xs: FloatArray, Ps: FloatArray, models_x: FloatArray, models_P: FloatArray, mus: FloatArray,
                      z: FloatArray, R: FloatArray, imm_models: FloatArray, out_x: FloatArray, out_P: FloatArray,
                      out_models_x: FloatArray, out_models_P: FloatArray, out_mu: FloatArray,
                      failed: np.ndarray) -> None:  # fmt: skip
    """Each IMM leaf's models updated with its detection and ``mu`` to their posterior
    (imm_cycle.models_update), the combined posterior into ``out_x``, ``out_P``; ``failed`` where
    the combined prior's S is singular, a model's update fails or the combined prior's NIS is
    implausible (the GNN-IMM track's checks, gnn_tracker.track_run)."""
    models, n_x = models_x.shape[1], models_x.shape[2]
    turn_models = imm_models[:, 1] > 0.5
    H, PHT = np.zeros((DIM_Z, n_x)), np.empty((n_x, DIM_Z))
    S, SI, R_k, y = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(DIM_Z)
    K, KR, IKH, tmp = np.empty((n_x, DIM_Z)), np.empty((n_x, DIM_Z)), np.zeros((n_x, n_x)), np.empty((n_x, n_x))
    chol, scratch, zero, zero_cv = np.zeros((n_x, n_x)), np.empty(n_x), np.zeros(n_x), np.zeros(DIM_X)
    x_prior, x_post, log_likelihood = np.empty(n_x), np.empty(n_x), np.zeros(models)
    no_sigma = np.full(3, np.nan)
    for g in range(xs.shape[0]):
        out_models_x[g], out_models_P[g] = models_x[g], models_P[g]
        for j in range(models):
            out_mu[g, j] = mus[g, j]
        det = innovation(xs[g], Ps[g], z[g], R, no_sigma, 0.0, H, PHT, S, SI, R_k, y, n_x)
        if not (det > 0.0 and np.isfinite(det)):
            failed[g] = True
            continue
        nis = quadratic3(SI, y)
        code = models_update(out_models_x[g], out_models_P[g], out_mu[g], z[g], R, no_sigma, turn_models,
                             log_likelihood, x_prior, x_post, H, PHT, S, SI, R_k, y, K, KR, IKH, tmp, chol, scratch,
                             zero, zero_cv)  # fmt: skip
        failed[g] = code != 0 or not nis <= NIS_IMPLAUSIBLE
        mix_into(out_models_x[g], out_models_P[g], out_mu[g], out_x[g], out_P[g])


class FastLeaves:
    """filters/mht_tracker.LeafSteps over the compiled kernels above; a leaf's state is ``(x, P)``."""

    def __init__(self, sigma_w: float, R: FloatArray, turn: TurnModel | None) -> None:
        self.sigma_w, self.R, self.turn = sigma_w, np.ascontiguousarray(R, dtype=float), turn

    def start(self, x0: FloatArray, P0: FloatArray) -> State:
        return (x0, P0) if self.turn is None else self.turn.augmented_start(x0, P0)

    def predict(self, batch: State, dt: float, shift: FloatArray) -> State:
        xs, Ps = batch
        out_x, out_P = np.empty_like(xs), np.empty_like(Ps)
        noise = self.turn.turn_rate_noise if self.turn is not None else 0.0
        predict_leaves(np.ascontiguousarray(xs), np.ascontiguousarray(Ps), dt, np.ascontiguousarray(shift, dtype=float),
                       self.sigma_w, self.turn is not None, noise, out_x, out_P)  # fmt: skip
        return out_x, out_P

    def gate(self, batch: State, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        xs, Ps = batch[0], batch[1]
        d2, log_det_s = np.empty((xs.shape[0], z.shape[0])), np.empty(xs.shape[0])
        gate_leaves(np.ascontiguousarray(xs), np.ascontiguousarray(Ps), np.ascontiguousarray(z, dtype=float), self.R,
                    d2, log_det_s)  # fmt: skip
        return d2, log_det_s

    def update(self, batch: State, z: FloatArray) -> tuple[State, np.ndarray]:
        xs, Ps = batch
        out_x, out_P = np.empty_like(xs), np.empty_like(Ps)
        failed = np.zeros(xs.shape[0], dtype=np.bool_)
        update_leaves(np.ascontiguousarray(xs), np.ascontiguousarray(Ps), np.ascontiguousarray(z, dtype=float),
                      self.R, out_x, out_P, failed)  # fmt: skip
        return (out_x, out_P), failed


class FastImmLeaves(FastLeaves):
    """filters/mht_tracker.LeafSteps with an IMM per hypothesis over the compiled kernels above;
    a leaf's state is reference/mht_leaves.ReferenceImmLeaves' (combined x, P, the models' x and
    P in the mixing states, mu)."""

    def __init__(self, imm: ImmSettings, R: FloatArray) -> None:
        super().__init__(1.0, R, None)
        self.imm_models, self.transition, self.initial = imm_arrays(imm)
        self.dim = imm.state_dim

    def start(self, x0: FloatArray, P0: FloatArray) -> State:
        models = self.initial.size
        models_x, models_P = np.zeros((models, self.dim)), np.zeros((models, self.dim, self.dim))
        for j in range(models):  # every model at the two-point estimate, omega 0 with its prior variance
            models_x[j, :DIM_X], models_P[j, :DIM_X, :DIM_X] = x0, P0
            if self.dim > DIM_X:
                models_P[j, DIM_X, DIM_X] = self.imm_models[j, 3]
        x, P, mu = np.empty(self.dim), np.empty((self.dim, self.dim)), self.initial.copy()
        mix_into(models_x, models_P, mu, x, P)
        return x, P, models_x, models_P, mu

    def predict(self, batch: State, dt: float, shift: FloatArray) -> State:
        models_x, models_P, mu = (np.ascontiguousarray(member) for member in batch[2:])
        out_x, out_P, out_models_x, out_models_P, out_mu = (np.empty_like(member) for member in batch)
        predict_imm_leaves(models_x, models_P, mu, self.transition, self.imm_models, dt,
                           np.ascontiguousarray(shift, dtype=float), out_x, out_P, out_models_x, out_models_P,
                           out_mu)  # fmt: skip
        return out_x, out_P, out_models_x, out_models_P, out_mu

    def update(self, batch: State, z: FloatArray) -> tuple[State, np.ndarray]:
        x, P, models_x, models_P, mu = (np.ascontiguousarray(member) for member in batch)
        out_x, out_P, out_models_x, out_models_P, out_mu = (np.empty_like(member) for member in batch)
        failed = np.zeros(x.shape[0], dtype=np.bool_)
        update_imm_leaves(x, P, models_x, models_P, mu, np.ascontiguousarray(z, dtype=float), self.R, self.imm_models,
                          out_x, out_P, out_models_x, out_models_P, out_mu, failed)  # fmt: skip
        return (out_x, out_P, out_models_x, out_models_P, out_mu), failed
