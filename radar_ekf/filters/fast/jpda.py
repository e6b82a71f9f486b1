"""JPDA in the fast engine (reference/gnn_tracker.py's ``jpda_weights`` and ``_jpda_update``):
tracking/jpda.py's marginals compiled from the very functions the reference engine runs, a
cluster past the cap given those of its k best joint events by Murty's ranking over
filters/fast/assignment.py's solutions (which are scipy's pairs), and each track's PDA update
with its gated detections weighed by their marginals (the single-target PDAF's combined
innovation and covariance, association.py); with an
IMM per track the IMM-JPDA (reference/track_imm.py): the mixture costs and each model's own
weights of tracking/jpda.py.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import types
import typing

import numpy as np
from numba import njit

from radar_ekf.filters.base import FAILED_NIS, FAILED_SINGULAR_S, NIS_IMPLAUSIBLE
from radar_ekf.filters.fast.assignment import solve
from radar_ekf.filters.fast.association import pda_covariance, predicted_measurement, residual
from radar_ekf.filters.fast.linalg import copy_block, quadratic3
from radar_ekf.filters.fast.steps import innovation, update
from radar_ekf.filters.models import DIM_X, DIM_Z
from radar_ekf.geometry import FloatArray
from radar_ekf.tracking import jpda

LOG_2PI_3 = DIM_Z * np.log(2.0 * np.pi)


def _with_callees(func: typing.Callable[..., typing.Any], **callees: typing.Any) -> typing.Any:
    """``func`` compiled with the functions it calls by name replaced by their compiled
    versions (numba reads a callee from the function's globals; tracking/ keeps plain ones)."""
    scope = dict(func.__globals__)
    scope.update(callees)
    copy = types.FunctionType(func.__code__, scope, func.__name__, func.__defaults__, func.__closure__)
    return njit(error_model="numpy")(copy)


_walk = njit(error_model="numpy")(jpda._walk)
_constrained = njit(error_model="numpy")(jpda._constrained)
k_best_marginals = _with_callees(jpda.k_best_marginals, _assign=solve, _constrained=_constrained)
jpda_marginals = _with_callees(jpda.jpda_marginals, clusters_of=njit(error_model="numpy")(jpda.clusters_of),
                               _walk=_walk, k_best_marginals=k_best_marginals)  # fmt: skip
mixture_costs = njit(error_model="numpy")(jpda.mixture_costs)
mode_conditioned = njit(error_model="numpy")(jpda.mode_conditioned)
scan_score = njit(error_model="numpy")(jpda.scan_score)
in_no_gate = njit(error_model="numpy")(jpda.in_no_gate)


@njit(cache=True, error_model="numpy")
def jpda_weights(cost: FloatArray, detections: int, log_miss: float, max_events: int, k_best: int,
                 beta: FloatArray) -> int:  # fmt: skip
    """The marginals into ``beta`` (tracks, detections + 1), a cluster past ``max_events``
    given those of its ``k_best`` most probable joint events; returns the tracks so given."""
    tracks = cost.shape[0]
    over = np.empty(tracks, dtype=np.bool_)
    jpda_marginals(cost, detections, log_miss, max_events, k_best, beta, over)
    given = 0
    for i in range(tracks):
        given += over[i]
    return given


@njit(cache=True, error_model="numpy")
def jpda_update(x: FloatArray, P: FloatArray, cost_row: FloatArray, beta_row: FloatArray, z: FloatArray,
                detections: int, R: FloatArray, no_sigma: FloatArray, d2_row: FloatArray,
                pd_dim: int) -> tuple[int, float]:  # fmt: skip
    """One track's PDA update in place with its gated detections (``cost_row`` finite) weighed
    by ``beta_row`` (its last entry: none): 0 or a FAILED_* code (the reference engine's
    checks: S, the combined innovation's NIS, the update's; P's positive-definiteness on its
    leading ``pd_dim`` states, six for a CV model held in an IMM's seven), and the nearest one's
    NIS (NaN: none gated, nothing done)."""
    n_x = x.size
    nearest = np.inf
    first = -1
    for j in range(detections):
        if np.isfinite(cost_row[j]):
            nearest = min(nearest, d2_row[j])
            if first < 0:
                first = j
    if first < 0:
        return 0, np.nan
    H, PHT = np.zeros((DIM_Z, n_x)), np.empty((n_x, DIM_Z))
    S, SI, R_k = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    y, each, h = np.zeros(DIM_Z), np.empty(DIM_Z), np.empty(DIM_Z)
    spread = np.zeros((DIM_Z, DIM_Z))
    det = innovation(x, P, z[first], R, no_sigma, 0.0, H, PHT, S, SI, R_k, each, n_x)
    if not (det > 0.0 and np.isfinite(det)):
        return FAILED_SINGULAR_S, nearest
    predicted_measurement(x, h)
    for j in range(detections):  # y = sum_j beta_j y_j, spread = sum_j beta_j y_j y_j^T - y y^T, in scan order
        if np.isfinite(cost_row[j]):
            residual(z[j], h, each)
            for a in range(DIM_Z):
                y[a] += beta_row[j] * each[a]
                for b in range(DIM_Z):
                    spread[a, b] += beta_row[j] * (each[a] * each[b])
    for a in range(DIM_Z):
        for b in range(DIM_Z):
            spread[a, b] -= y[a] * y[b]
    if not quadratic3(SI, y) <= NIS_IMPLAUSIBLE:
        return FAILED_NIS, nearest  # update_with's check of the combined innovation
    P_prior, x_new = np.empty((n_x, n_x)), np.empty(n_x)
    copy_block(P, P_prior)
    K, KR, IKH, tmp = np.empty((n_x, DIM_Z)), np.empty((n_x, DIM_Z)), np.zeros((n_x, n_x)), np.empty((n_x, n_x))
    chol, scratch, zero, KS = np.zeros((n_x, n_x)), np.empty(n_x), np.zeros(pd_dim), np.empty((n_x, DIM_Z))
    failed = update(x, P, x_new, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, zero, n_x)
    if failed != 0:
        return failed, nearest
    pda_covariance(P, P_prior, K, spread, beta_row[detections], KS, n_x)
    for a in range(n_x):
        x[a] = x_new[a]
    return 0, nearest


@njit(cache=True, error_model="numpy")
def imm_jpda_costs(cost: FloatArray, mxs: FloatArray, mPs: FloatArray, mus: FloatArray, tracks: int,
                   z: FloatArray, detections: int, R: FloatArray, no_sigma: FloatArray, p_detect: float,
                   false_alarm_density: float, log_ratio: FloatArray) -> None:  # fmt: skip
    """The IMM-JPDA's costs in place and ``log_ratio`` (tracks, models, detections), from each
    gated pair's ``ln N(nu; 0, S)`` against every model's prior (reference/track_imm.log_normals)
    and the predicted mode probabilities ``mus`` (tracking/jpda.mixture_costs)."""
    models, n_x = mxs.shape[1], mxs.shape[2]
    log_normal = np.zeros((tracks, models, detections))
    H, PHT = np.zeros((DIM_Z, n_x)), np.empty((n_x, DIM_Z))
    S, SI, R_k, y = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(DIM_Z)
    for i in range(tracks):
        for j in range(detections):
            if np.isfinite(cost[i, j]):
                for r in range(models):
                    det = innovation(mxs[i, r], mPs[i, r], z[j], R, no_sigma, 0.0, H, PHT, S, SI, R_k, y, n_x)
                    log_normal[i, r, j] = -np.inf  # a singular S: the model explains nothing
                    if det > 0.0 and np.isfinite(det):
                        log_normal[i, r, j] = -0.5 * (quadratic3(SI, y) + np.log(det) + LOG_2PI_3)
    mixture_costs(cost, log_normal, mus[:tracks], detections, p_detect, false_alarm_density, log_ratio)


@njit(cache=True, error_model="numpy")
def imm_jpda_update(mxs: FloatArray, mPs: FloatArray, mu: FloatArray, cost_row: FloatArray, beta_row: FloatArray,
                    log_ratio: FloatArray, z: FloatArray, detections: int, R: FloatArray, no_sigma: FloatArray,
                    d2_row: FloatArray, turn_models: np.ndarray) -> int:  # fmt: skip
    """One IMM-JPDA track's models updated in place (:func:`jpda_update` each, with its own
    weights of tracking/jpda.mode_conditioned; a model of ``mu_r = 0`` keeps its prior) and
    ``mu`` from its predicted probabilities to their posterior: 0, or the first model's FAILED_*
    code (reference/track_imm.TrackImm.weighted_update)."""
    models = mu.size
    gated = False
    for j in range(detections):
        gated = gated or np.isfinite(cost_row[j])
    if not gated:
        return 0  # nothing to weigh: the predicted probabilities stand (the reference engine's early return)
    posterior, model_beta = np.empty(models), np.empty((models, detections + 1))
    mode_conditioned(cost_row, beta_row, log_ratio, mu, detections, posterior, model_beta)
    for r in range(models):
        if posterior[r] > 0.0:
            pd_dim = mxs.shape[1] if turn_models[r] else DIM_X
            failed, _ = jpda_update(mxs[r], mPs[r], cost_row, model_beta[r], z, detections, R, no_sigma, d2_row,
                                    pd_dim)  # fmt: skip
            if failed != 0:
                return failed
    for r in range(models):
        mu[r] = posterior[r]
    return 0
