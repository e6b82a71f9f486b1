"""One track's interacting multiple model filter in the reference engine's tracker of a picture
(reference/gnn_tracker.py): the cycle of reference/imm.py (Bar-Shalom, Li and Kirubarajan 2001,
sec. 11.6.6; a CT model's seven states for mixing, sec. 11.7), driven one scan at a time by
the tracker's association instead of by one target's own detection.

Per scan the tracker

1. predicts (:meth:`TrackImm.predict`): mixing and each model's prediction; the mode
   probabilities are then the predicted ``c_j = sum_i p_ij mu_i``;
2. gates and assigns against the combined prior (:meth:`TrackImm.estimate`:
   ``x = sum_j c_j x_j``, ``P = sum_j c_j [P_j + (x_j - x)(x_j - x)^T]``), as the single-target
   IMM gates a scan (reference/imm.combined_gate): one figure per track and detection, so the
   GNN costs and the track score read an IMM track as they read an EKF's;
3. updates every model with the detection the track took (:meth:`TrackImm.update`), the mode
   probabilities ``mu_j = c_j Lambda_j / sum_l c_l Lambda_l`` from the models' log-likelihoods;
   a missed scan leaves them at ``c_j``.

With JPDA (the IMM-JPDA, tracking/jpda.py's mixture_costs and mode_conditioned) the gate is
the combined prior's, each gated detection's likelihood the mixture of the models'
(:meth:`TrackImm.log_normals`), and every model gets a PDA update with its own weights
(:meth:`TrackImm.weighted_update`).

The track's state, sigmas and deletion by size are those of the combined estimate."""

from __future__ import annotations

import math

import numpy as np

from radar_ekf.filters.base import ImmSettings
from radar_ekf.filters.models import measurement_jacobian
from radar_ekf.filters.reference.association import innovations_of, weighted_update
from radar_ekf.filters.reference.ekf import base_process_noise, make_ekf
from radar_ekf.filters.reference.imm import mix, mix_and_predict, mixing_estimates, mode_posterior, model_update
from radar_ekf.geometry import FloatArray

LOG_2PI_3 = 3.0 * math.log(2.0 * math.pi)


def process_noises(imm: ImmSettings, dt: float) -> list[FloatArray]:
    """Each model's ``Q_j`` over ``dt`` (its own sigma_w, CV or CT)."""
    return [base_process_noise(dt, sigma, imm.turn(j)) for j, sigma in enumerate(imm.sigma_w)]


class TrackImm:
    """One track's models (filterpy EKFs: six states for a CV model, seven for a CT one) and
    their mode probabilities, started from one estimate ``x0``, ``P0`` (six states) with the
    settings' initial probabilities (a CT model's omega 0 with its prior variance)."""

    def __init__(self, imm: ImmSettings, x0: FloatArray, P0: FloatArray, R: FloatArray) -> None:
        self.turns = [imm.turn(j) for j in range(imm.models)]
        self.filters = [make_ekf(x0, P0, R, turn) for turn in self.turns]
        self.transition = np.asarray(imm.transition, dtype=float)
        self.mu = np.asarray(imm.initial_probability, dtype=float)
        self.dim = imm.state_dim

    def predict(self, dt: float, u: FloatArray, q_base: list[FloatArray]) -> None:
        """Mixing and each model's prediction; ``mu`` becomes the predicted ``c_j``."""
        self.mu = mix_and_predict(self.filters, self.mu, self.transition, self.dim, dt, self.turns, q_base, u)

    def estimate(self) -> tuple[FloatArray, FloatArray]:
        """The combined estimate in the mixing states (the prior after :meth:`predict`, the
        posterior after :meth:`update`)."""
        return mix(*mixing_estimates(self.filters, self.dim), self.mu)

    def update(self, z_k: FloatArray, R: FloatArray) -> int:
        """Every model updated with ``z_k`` (3,) and the mode probabilities with their
        likelihoods: 0, or the first model's FAILED_* code (the track ends)."""
        log_likelihood = np.zeros(len(self.filters))
        for j, ekf in enumerate(self.filters):
            failed, log_likelihood[j] = model_update(ekf, z_k, R)
            if failed:
                return failed
        self.mu = mode_posterior(self.mu, log_likelihood)
        return 0

    def log_normals(self, detections: FloatArray, R: FloatArray) -> FloatArray:
        """``ln N(nu_j^r; 0, S^r)`` (models, m) of the detections (m, 3) against each model's prior
        (-inf for a model whose S is singular)."""
        out = np.full((len(self.filters), detections.shape[0]), -np.inf)
        for r, ekf in enumerate(self.filters):
            H = measurement_jacobian(ekf.x[:, 0])
            det = float(np.linalg.det(H @ ekf.P @ H.T + R))
            if det > 0.0 and math.isfinite(det):  # a singular S: the model explains nothing (-inf), as in the fast
                each = innovations_of(ekf.x, ekf.P, detections, R)
                out[r] = -0.5 * (each.d2 + math.log(det) + LOG_2PI_3)
        return out

    def weighted_update(self, detections: FloatArray, model_beta: FloatArray, mu: FloatArray, R: FloatArray) -> int:
        """Every model's PDA update with the detections (m, 3) weighed by its row of
        ``model_beta`` (models, m + 1; the last: none), the mode probabilities then ``mu``; a
        model of ``mu_r = 0`` keeps its prior. 0, or the first model's FAILED_* code."""
        for r, ekf in enumerate(self.filters):
            if mu[r] > 0.0:
                failed = weighted_update(ekf, innovations_of(ekf.x, ekf.P, detections, R), float(model_beta[r, -1]),
                                         model_beta[r, :-1], R)  # fmt: skip
                if failed:
                    return failed
        self.mu = np.asarray(mu, dtype=float).copy()
        return 0
