"""The IMM cycle's steps in compiled form (reference/imm.py: mix_and_predict, model_update,
mode_posterior), shared by the single-target IMM kernel (imm.py) and the tracker of a picture
(gnn_tracker.py, an IMM per track). Each model's estimate is held in the mixing states
(``n_x``: six, or seven with a CT model); a CV model predicts its six and holds omega at 0
with variance 0, which its update keeps (H and so K have no omega part), so its numbers are
those of a 6-state CV model and its positive-definiteness test covers its six states.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``), inlined as
steps.py's are."""

from __future__ import annotations

import numpy as np
from numba import njit

from radar_ekf.filters.base import FAILED_SINGULAR_S
from radar_ekf.filters.fast.linalg import copy_block, copy_vector, mix_into, quadratic3
from radar_ekf.filters.fast.steps import ct_predict, innovation, predict, update
from radar_ekf.filters.models import DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray

LOG_2PI_DIM_Z = DIM_Z * np.log(2.0 * np.pi)


@njit(cache=True, inline="always", error_model="numpy")
def mix_and_predict_into(
    xs: FloatArray, Ps: FloatArray, mu: FloatArray, transition: FloatArray, Qs: FloatArray, turn_models: np.ndarray,
    dt: float, shift: FloatArray, predicted: FloatArray, weights: FloatArray, mixed_x: FloatArray,
    mixed_P: FloatArray, F: FloatArray, tmp: FloatArray, decays: FloatArray, pinned: FloatArray,
) -> None:  # fmt: skip
    """Steps 1 and 2: ``predicted`` the mode probabilities ``c_j = sum_i p_ij mu_i``, each
    model's mixed initial condition (a model with ``c_j = 0`` keeps its own), then its
    prediction over ``dt`` with ``Qs[j]`` and the observer's ``shift``, into ``xs``, ``Ps``
    (a CT model's turn rate relaxing by ``decays[j]``, models.turn_rate_decay; a CT model of a
    fixed rate, ``pinned[j]`` not NaN, turned at it: its omega set to it, with variance 0,
    before the prediction, as the reference's 6-state FixedTurnEKF takes the mixed six states)."""
    models, n_x = xs.shape[0], xs.shape[1]
    for j in range(models):
        acc = 0.0
        for i in range(models):
            acc += transition[i, j] * mu[i]
        predicted[j] = acc
    for j in range(models):
        if predicted[j] > 0.0:
            for i in range(models):
                weights[i] = transition[i, j] * mu[i] / predicted[j]
            mix_into(xs, Ps, weights, mixed_x[j], mixed_P[j])
        else:
            copy_vector(xs[j], mixed_x[j])
            copy_block(Ps[j], mixed_P[j])
    for j in range(models):
        copy_block(mixed_P[j], Ps[j])
        if turn_models[j] and not np.isnan(pinned[j]):
            mixed_x[j, DIM_X] = pinned[j]
            for m in range(n_x):
                Ps[j, DIM_X, m] = 0.0
                Ps[j, m, DIM_X] = 0.0
        if turn_models[j]:
            ct_predict(mixed_x[j], Ps[j], Qs[j], 1.0, dt, shift, xs[j], F, tmp, decays[j])
        else:
            predict(mixed_x[j], Ps[j], Qs[j], 1.0, dt, shift, xs[j], tmp)  # the six CV states
            for i in range(DIM_X, n_x):  # omega held at 0 (reference.imm: a 6-state EKF, augmented)
                xs[j, i] = 0.0
                for m in range(n_x):
                    Ps[j, i, m] = 0.0
                    Ps[j, m, i] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def mode_posterior_into(predicted: FloatArray, log_likelihood: FloatArray, mu: FloatArray) -> None:
    """Step 3: ``mu_j = c_j Lambda_j / sum_l c_l Lambda_l`` from log-likelihoods shifted by the
    largest among the models with ``c_j > 0`` (reference.imm.mode_posterior: the sum cannot
    underflow to 0); ``mu = c`` if every model's likelihood is 0."""
    models = predicted.size
    best = -np.inf
    for j in range(models):
        if predicted[j] > 0.0:
            best = max(best, log_likelihood[j])
    if np.isfinite(best):
        total = 0.0
        for j in range(models):
            mu[j] = predicted[j] * np.exp(log_likelihood[j] - best) if predicted[j] > 0.0 else 0.0
            total += mu[j]
        for j in range(models):
            mu[j] = mu[j] / total
    else:
        for j in range(models):
            mu[j] = predicted[j]


@njit(cache=True, error_model="numpy")
def models_update(
    xs: FloatArray, Ps: FloatArray, mu: FloatArray, z_k: FloatArray, R: FloatArray, sigma_row: FloatArray,
    turn_models: np.ndarray, log_likelihood: FloatArray, x_prior: FloatArray, x_post: FloatArray, H: FloatArray,
    PHT: FloatArray, S: FloatArray, SI: FloatArray, R_k: FloatArray, y: FloatArray, K: FloatArray, KR: FloatArray,
    IKH: FloatArray, tmp: FloatArray, chol: FloatArray, scratch: FloatArray, zero: FloatArray, zero_cv: FloatArray,
) -> int:  # fmt: skip
    """Every model updated with ``z_k`` (reference.imm.model_update: Joseph form, S and P
    checked) and ``mu`` from the predicted probabilities it holds to their posterior (step 3):
    0, or the first model's FAILED_* code (the estimates are then partly updated)."""
    models, n_x = xs.shape[0], xs.shape[1]
    for j in range(models):
        for i in range(n_x):
            x_prior[i] = xs[j, i]
        det = innovation(x_prior, Ps[j], z_k, R, sigma_row, 0.0, H, PHT, S, SI, R_k, y, n_x)
        if not (det > 0.0 and np.isfinite(det)):
            return FAILED_SINGULAR_S
        pd_test = zero if turn_models[j] else zero_cv
        status = update(x_prior, Ps[j], x_post, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, pd_test, n_x)
        if status != 0:
            return status
        copy_vector(x_post, xs[j])
        log_likelihood[j] = -0.5 * (quadratic3(SI, y) + np.log(det) + LOG_2PI_DIM_Z)
    predicted = mu.copy()
    mode_posterior_into(predicted, log_likelihood, mu)
    return 0
