"""The reference engine's data association: a scan's detections gated against filterpy's
prior, then nearest neighbour or the PDAF (filters.base.AssociationSettings gives the
equations; Bar-Shalom, Daum and Huang, IEEE Control Systems Magazine 29(6), 2009).

The gate and the weights are computed here from the prior (H, S and the innovations); the
update itself is filterpy's: for nearest neighbour its EKF update with the chosen detection,
for the PDAF its update with the combined innovation (``z = h(x-) + sum_i beta_i y_i``, whose
residual is that innovation to rounding), giving K and the Joseph-form P_c, then
``P = beta_0 P- + (1 - beta_0) P_c + K (sum_i beta_i y_i y_i^T - y y^T) K^T``.
"""

from __future__ import annotations

import math
import typing

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from radar_ekf.filters.base import FAILED_SINGULAR_S, NEAREST_NEIGHBOUR, AssociationSettings
from radar_ekf.filters.models import measurement_function, measurement_jacobian, measurement_residual
from radar_ekf.filters.reference.update import innovation_covariance_ok, update_with
from radar_ekf.geometry import FloatArray

NORMAL_CONSTANT_3 = (2.0 * math.pi) ** 1.5  # N(y; 0, S) = exp(-d^2 / 2) / ((2 pi)^(3/2) |S|^(1/2))
UNIT_BALL_3 = 4.0 / 3.0 * math.pi  # c_3, the unit ball's volume: the gate's is c_3 gamma^(3/2) |S|^(1/2)


def scan_at(z: FloatArray, clutter: FloatArray | None, clutter_count: np.ndarray | None, k: int) -> FloatArray:
    """The detections of scan k, (m, 3): the target's ``z[k]`` first when it was detected, then
    the false alarms (the order both engines read them in; no tracker is told which is which)."""
    others = np.zeros((0, 3)) if clutter is None or clutter_count is None else clutter[k, : int(clutter_count[k])]
    return np.vstack((z[k : k + 1], others)) if np.isfinite(z[k]).all() else others


def pda_weights(d2: FloatArray, det_S: float, association: AssociationSettings,
                density: float | None = None) -> tuple[float, FloatArray, float]:  # fmt: skip
    """beta_0, beta_i of the validated detections' ``d2`` (m,), m >= 1, and the scan's likelihood
    up to a factor common to every model, ``b = (1 - P_D P_G) lambda + P_D sum_i N_i``
    (base.AssociationSettings). ``density``: lambda, when the caller has it (an IMM's, from its
    combined prior); else the entry's, or m / V of this gate when the entry estimates it."""
    p_d = association.p_detect
    if density is None:
        density = association.clutter_density
        if density <= 0.0:  # nonparametric: the gate's own count over its volume
            density = estimated_density(d2.size, association, det_S)
    normal = np.array([math.exp(-0.5 * value) for value in d2]) / (NORMAL_CONSTANT_3 * math.sqrt(det_S))
    miss = (1.0 - p_d * association.gate_probability) * density
    total = miss
    for value in normal:  # summed in detection order, as the fast engine does
        total += p_d * value
    return miss / total, p_d * normal / total, total


def estimated_density(count: int, association: AssociationSettings, det_S: float) -> float:
    """m / V: the validated count over the gate's volume c_3 gamma^(3/2) |S|^(1/2)."""
    return float(count / (UNIT_BALL_3 * association.gate_threshold**1.5 * math.sqrt(det_S)))


class Innovations(typing.NamedTuple):
    """Detections against a prior: h(x-), the innovations y_i (m, 3), d_i^2 (m,) and S."""

    predicted: FloatArray
    y: FloatArray
    d2: FloatArray
    S: FloatArray

    def of(self, chosen: np.ndarray) -> Innovations:
        """Those of the detections ``chosen`` (indices), in their order."""
        return Innovations(self.predicted, self.y[chosen], self.d2[chosen], self.S)


def innovations_of(x_column: FloatArray, P: FloatArray, detections: FloatArray, R: FloatArray) -> Innovations:
    """The detections (m, 3) against the prior (``x_column`` (n, 1), ``P``): S = H P H^T + R."""
    H = measurement_jacobian(x_column[:, 0])
    S = H @ P @ H.T + R
    SI = np.linalg.inv(S)
    predicted = measurement_function(x_column[:, 0])
    y = np.array([measurement_residual(z_i, predicted) for z_i in detections]).reshape(-1, 3)
    return Innovations(predicted, y, np.einsum("mi,ij,mj->m", y, SI, y), S)


def gated(
    x_column: FloatArray, P: FloatArray, scan: FloatArray, R: FloatArray, gate: float
) -> tuple[np.ndarray, Innovations]:
    """The indices of the detections of ``scan`` inside the gate ``d^2 <= gate``, and every
    detection's innovation (scan order)."""
    innovations = innovations_of(x_column, P, scan, R)
    return np.flatnonzero(innovations.d2 <= gate), innovations


def pda_update(
    ekf: ExtendedKalmanFilter, validated: Innovations, R: FloatArray, association: AssociationSettings,
    density: float | None = None,
) -> tuple[int, float]:  # fmt: skip
    """The PDAF's update of ``ekf`` with the ``validated`` detections' innovations against its
    prior (m >= 1): 0 or a FAILED_* code, and the scan's likelihood ``b`` (pda_weights)."""
    beta_0, beta, total = pda_weights(validated.d2, float(np.linalg.det(validated.S)), association, density)
    failed = weighted_update(ekf, validated, beta_0, beta, R)
    return failed, (math.nan if failed else total)


def weighted_update(ekf: ExtendedKalmanFilter, validated: Innovations, beta_0: float, beta: FloatArray,
                    R: FloatArray) -> int:  # fmt: skip
    """The PDA update of ``ekf`` with the ``validated`` detections weighed by ``beta`` (m,) and
    none by ``beta_0``: the combined innovation ``y = sum_i beta_i y_i``, the Kalman update with
    it, ``P = beta_0 P- + (1 - beta_0) P_c + K (sum_i beta_i y_i y_i^T - y y^T) K^T``
    (Bar-Shalom and Tse 1975; JPDA's too, its betas the joint events' marginals); 0 or a FAILED_* code."""
    y = np.zeros(3)
    spread = np.zeros((3, 3))
    for b, y_i in zip(beta, validated.y, strict=True):
        y = y + b * y_i
        spread = spread + b * np.outer(y_i, y_i)
    spread = spread - np.outer(y, y)
    P_prior = ekf.P.copy()
    failed, _ = update_with(ekf, validated.predicted + y, R)
    if failed:
        return failed
    P = beta_0 * P_prior + (1.0 - beta_0) * ekf.P + ekf.K @ spread @ ekf.K.T
    ekf.P = 0.5 * (P + P.T)
    return 0


def associated_update(
    ekf: ExtendedKalmanFilter, scan: FloatArray, R: FloatArray, association: AssociationSettings
) -> tuple[int, float]:
    """Gate ``scan`` (m, 3) against the prior in ``ekf`` and update it (nearest neighbour or PDA);
    returns 0 or a FAILED_* code, and the nearest validated detection's d^2 (NaN: none in the
    gate, the prior kept)."""
    if scan.shape[0] == 0:
        return 0, math.nan
    if not innovation_covariance_ok(ekf, R):
        return FAILED_SINGULAR_S, math.nan
    inside, innovations = gated(ekf.x, ekf.P, scan, R, association.gate_threshold)
    if inside.size == 0:
        return 0, math.nan
    nearest = int(inside[np.argmin(innovations.d2[inside])])  # the first of equals
    if association.method == NEAREST_NEIGHBOUR:
        failed, _ = update_with(ekf, scan[nearest], R)
    else:
        failed, _ = pda_update(ekf, innovations.of(inside), R, association)
    return failed, (math.nan if failed else float(innovations.d2[nearest]))
