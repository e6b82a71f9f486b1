"""The fast engine's filter steps of the MHT's leaves (filters/mht_tracker.LeafSteps): every leaf
of a scan in one compiled call, with the EKF steps the other kernels share (steps.py: the CV or
CT prediction with Q fixed, the innovation with its wrapped bearing, the Joseph-form update and
its checks), so the hypotheses' states are the reference engine's to rounding. The hypotheses
themselves (tracking/mht.py) are the same Python in both engines.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radar_ekf.filters.base import NIS_IMPLAUSIBLE, TurnModel
from radar_ekf.filters.fast.linalg import quadratic3
from radar_ekf.filters.fast.steps import (
    ct_predict,
    ct_process_noise_into,
    innovation,
    predict,
    process_noise_into,
    update,
)
from radar_ekf.filters.models import DIM_Z
from radar_ekf.geometry import FloatArray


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
            ct_predict(xs[i], out_P[i], Q, 1.0, dt, shift, out_x[i], F, tmp)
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


class FastLeaves:
    """filters/mht_tracker.LeafSteps over the compiled kernels above."""

    def __init__(self, sigma_w: float, R: FloatArray, turn: TurnModel | None) -> None:
        self.sigma_w, self.R, self.turn = sigma_w, np.ascontiguousarray(R, dtype=float), turn

    def predict(self, xs: FloatArray, Ps: FloatArray, dt: float, shift: FloatArray) -> tuple[FloatArray, FloatArray]:
        out_x, out_P = np.empty_like(xs), np.empty_like(Ps)
        noise = self.turn.turn_rate_noise if self.turn is not None else 0.0
        predict_leaves(np.ascontiguousarray(xs), np.ascontiguousarray(Ps), dt, np.ascontiguousarray(shift, dtype=float),
                       self.sigma_w, self.turn is not None, noise, out_x, out_P)  # fmt: skip
        return out_x, out_P

    def gate(self, xs: FloatArray, Ps: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        d2, log_det_s = np.empty((xs.shape[0], z.shape[0])), np.empty(xs.shape[0])
        gate_leaves(xs, Ps, np.ascontiguousarray(z, dtype=float), self.R, d2, log_det_s)
        return d2, log_det_s

    def update(self, xs: FloatArray, Ps: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray, np.ndarray]:
        out_x, out_P = np.empty_like(xs), np.empty_like(Ps)
        failed = np.zeros(xs.shape[0], dtype=np.bool_)
        update_leaves(np.ascontiguousarray(xs), np.ascontiguousarray(Ps), np.ascontiguousarray(z, dtype=float),
                      self.R, out_x, out_P, failed)  # fmt: skip
        return out_x, out_P, failed
