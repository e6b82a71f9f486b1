"""JPDA in the fast engine (reference/gnn_tracker.py's ``jpda_weights`` and ``_jpda_update``):
tracking/jpda.py's marginals compiled from the very function the reference engine runs, a
cluster past the cap given its most probable joint event by filters/fast/assignment.py (which
gives scipy's pairs), and each track's PDA update with its gated detections weighed by their
marginals (the single-target PDAF's combined innovation and covariance, association.py).

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import types
import typing

import numpy as np
from numba import njit

from radar_ekf.filters.base import FAILED_NIS, FAILED_SINGULAR_S, NIS_IMPLAUSIBLE
from radar_ekf.filters.fast.association import pda_covariance, predicted_measurement, residual
from radar_ekf.filters.fast.gnn import MISSED, assigned_detections
from radar_ekf.filters.fast.linalg import copy_block, quadratic3
from radar_ekf.filters.fast.steps import innovation, update
from radar_ekf.filters.models import DIM_Z
from radar_ekf.geometry import FloatArray
from radar_ekf.tracking import jpda


def _with_callees(func: typing.Callable[..., typing.Any], **callees: typing.Any) -> typing.Any:
    """``func`` compiled with the functions it calls by name replaced by their compiled
    versions (numba reads a callee from the function's globals; tracking/ keeps plain ones)."""
    scope = dict(func.__globals__)
    scope.update(callees)
    copy = types.FunctionType(func.__code__, scope, func.__name__, func.__defaults__, func.__closure__)
    return njit(error_model="numpy")(copy)


jpda_marginals = _with_callees(jpda.jpda_marginals, clusters_of=njit(error_model="numpy")(jpda.clusters_of),
                               _walk=njit(error_model="numpy")(jpda._walk))  # fmt: skip
most_probable_costs = njit(error_model="numpy")(jpda.most_probable_costs)
scan_score = njit(error_model="numpy")(jpda.scan_score)
in_no_gate = njit(error_model="numpy")(jpda.in_no_gate)


@njit(cache=True, error_model="numpy")
def jpda_weights(cost: FloatArray, detections: int, log_miss: float, max_events: int, beta: FloatArray) -> int:
    """The marginals into ``beta`` (tracks, detections + 1), a cluster past ``max_events``
    given its most probable joint event alone; returns the tracks so given."""
    tracks = cost.shape[0]
    over = np.empty(tracks, dtype=np.bool_)
    jpda_marginals(cost, detections, log_miss, max_events, beta, over)
    given = 0
    for i in range(tracks):
        given += over[i]
    if given > 0:
        best = np.empty(tracks, dtype=np.int64)
        if assigned_detections(most_probable_costs(cost, detections, log_miss), detections, best) != 0:
            raise ValueError("the JPDA cluster's assignment found no solution (a NaN cost)")
        for i in range(tracks):
            if over[i]:
                beta[i, best[i] if best[i] != MISSED else detections] = 1.0
    return given


@njit(cache=True, error_model="numpy")
def jpda_update(x: FloatArray, P: FloatArray, cost_row: FloatArray, beta_row: FloatArray, z: FloatArray,
                detections: int, R: FloatArray, no_sigma: FloatArray,
                d2_row: FloatArray) -> tuple[int, float]:  # fmt: skip
    """One track's PDA update in place with its gated detections (``cost_row`` finite) weighed
    by ``beta_row`` (its last entry: none): 0 or a FAILED_* code (the reference engine's
    checks: S, the combined innovation's NIS, the update's), and the nearest one's NIS (NaN: none
    gated, nothing done)."""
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
    chol, scratch, zero, KS = np.zeros((n_x, n_x)), np.empty(n_x), np.zeros(n_x), np.empty((n_x, DIM_Z))
    failed = update(x, P, x_new, H, PHT, SI, R_k, y, K, KR, IKH, tmp, chol, scratch, zero, n_x)
    if failed != 0:
        return failed, nearest
    pda_covariance(P, P_prior, K, spread, beta_row[detections], KS, n_x)
    for a in range(n_x):
        x[a] = x_new[a]
    return 0, nearest
