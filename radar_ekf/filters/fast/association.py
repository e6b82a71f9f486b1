"""The fast engine's data association, compiled: a scan's detections gated against the prior,
then nearest neighbour or the PDAF, the equations of filters.base.AssociationSettings in the
order of filters/reference/association.py (detections in scan order: the target's first when
it was detected, then the false alarms; sums in that order).

A detection is first tested coordinate by coordinate against the box that holds the gate
(``|y_i| <= sqrt(gamma S_ii)``, which every point of ``y^T S^-1 y <= gamma`` satisfies), so the
full d^2 is computed for the few near the track only: the box test rejects none that the gate
would keep. A scan's false alarms come in order of range (sensor/clutter.py, sensor/measurement_files.py), so only
those inside the box's range window are visited, found by bisection: the cost of a scan grows
with the false alarms near the track, not with all of the scan's.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radar_ekf.filters.fast.linalg import quadratic3, wrap_pi
from radar_ekf.filters.models import DIM_Z
from radar_ekf.geometry import FloatArray

NORMAL_CONSTANT_3 = (2.0 * math.pi) ** 1.5
UNIT_BALL_3 = 4.0 / 3.0 * math.pi


@njit(cache=True, inline="always", error_model="numpy")
def scan_buffers(association: FloatArray, width: int, n_x: int):  # type: ignore[no-untyped-def]
    """What a kernel's association needs, once per run: the settings ``[method, gamma, P_G, P_D,
    lambda]`` unpacked (marshal.association_inputs) and the buffers for ``width`` detections a
    scan (innovations, d^2, places in the scan, their measurements, h, the gate's box, the PDA
    spread, K times it and the prior covariance)."""
    settings = (int(association[0]), association[1], association[2], association[3], association[4])
    buffers = (
        np.zeros((width, DIM_Z)), np.zeros(width), np.zeros(width, dtype=np.int64), np.zeros((width, DIM_Z)),
        np.zeros(DIM_Z), np.zeros(DIM_Z), np.zeros((DIM_Z, DIM_Z)), np.zeros((n_x, DIM_Z)), np.zeros((n_x, n_x)),
    )  # fmt: skip
    return settings, buffers


@njit(cache=True, inline="always", error_model="numpy")
def _take(z_i: FloatArray, h: FloatArray, half_width: FloatArray, SI: FloatArray, gate: float,
          ys: FloatArray, d2s: FloatArray, kept: int, index: np.ndarray, which: int) -> int:  # fmt: skip
    """Detection ``z_i`` into ``ys[kept]``/``d2s[kept]`` (and its place in the scan, ``which``,
    into ``index[kept]``) if it is inside the gate; the new count."""
    y0 = z_i[0] - h[0]
    if abs(y0) > half_width[0]:
        return kept
    y1 = wrap_pi(z_i[1] - h[1])
    if abs(y1) > half_width[1]:
        return kept
    y2 = z_i[2] - h[2]
    if abs(y2) > half_width[2]:
        return kept
    ys[kept, 0], ys[kept, 1], ys[kept, 2] = y0, y1, y2
    d2 = quadratic3(SI, ys[kept])
    if d2 <= gate:
        d2s[kept] = d2
        index[kept] = which
        return kept + 1
    return kept


@njit(cache=True, inline="always", error_model="numpy")
def gate_scan(
    x_prior: FloatArray, z_k: FloatArray, clutter_k: FloatArray, count: int, S: FloatArray, SI: FloatArray,
    gate: float, h: FloatArray, half_width: FloatArray, ys: FloatArray, d2s: FloatArray, index: np.ndarray,
) -> int:  # fmt: skip
    """The validated detections' innovations into ``ys``, their d^2 into ``d2s`` and their places
    in the scan into ``index`` (0: ``z_k``, i + 1: clutter row i), in scan order; returns how
    many. ``z_k`` NaN: the target was not detected."""
    predicted_measurement(x_prior, h)
    for i in range(DIM_Z):
        half_width[i] = np.sqrt(gate * S[i, i])
    kept = 0
    if np.isfinite(z_k[0]) and np.isfinite(z_k[1]) and np.isfinite(z_k[2]):
        kept = _take(z_k, h, half_width, SI, gate, ys, d2s, kept, index, 0)
    # the false alarms are in order of range: bisect to the first inside the range window, stop past it
    low, high = 0, count
    while low < high:
        middle = (low + high) // 2
        if clutter_k[middle, 0] < h[0] - half_width[0]:
            low = middle + 1
        else:
            high = middle
    for i in range(low, count):
        if clutter_k[i, 0] > h[0] + half_width[0]:
            break
        kept = _take(clutter_k[i], h, half_width, SI, gate, ys, d2s, kept, index, i + 1)
    return kept


@njit(cache=True, inline="always", error_model="numpy")
def predicted_measurement(x_prior: FloatArray, h: FloatArray) -> None:
    """h(x-) as steps.innovation computes it, so each residual ``z_i - h`` is the floats it gives."""
    rx, ry, rz = x_prior[3], x_prior[4], x_prior[5]
    hxy = np.hypot(rx, ry)
    h[0] = np.sqrt(hxy * hxy + rz * rz)
    h[1] = np.arctan2(rx, ry)
    h[2] = np.arctan2(rz, hxy)


@njit(cache=True, inline="always", error_model="numpy")
def residual(z_i: FloatArray, h: FloatArray, y: FloatArray) -> None:
    """y = z_i - h, the bearing wrapped (steps.innovation's residual)."""
    y[0] = z_i[0] - h[0]
    y[1] = wrap_pi(z_i[1] - h[1])
    y[2] = z_i[2] - h[2]


@njit(cache=True, inline="always", error_model="numpy")
def scan_row(z_k: FloatArray, clutter_k: FloatArray, which: int) -> FloatArray:
    """The detection at place ``which`` of the scan (gate_scan's ``index``)."""
    return z_k if which == 0 else clutter_k[which - 1]


@njit(cache=True, inline="always", error_model="numpy")
def nearest(d2s: FloatArray, kept: int) -> int:
    """The validated detection of least d^2 (the first of equals)."""
    best = 0
    for i in range(1, kept):
        if d2s[i] < d2s[best]:
            best = i
    return best


@njit(cache=True, inline="always", error_model="numpy")
def pda_innovation(
    ys: FloatArray, d2s: FloatArray, kept: int, det_S: float, gate: float, gate_probability: float, p_detect: float,
    density: float, y: FloatArray, spread: FloatArray,
) -> tuple[float, float]:  # fmt: skip
    """The combined innovation ``y = sum_i beta_i y_i`` and ``spread = sum_i beta_i y_i y_i^T - y y^T``
    of ``kept`` >= 1 validated detections; returns beta_0 and the scan's likelihood
    ``b = (1 - P_D P_G) lambda + P_D sum_i N_i`` (reference.association.pda_weights)."""
    if density <= 0.0:  # nonparametric: the gate's own count over its volume
        density = kept / (UNIT_BALL_3 * gate**1.5 * np.sqrt(det_S))
    scale = NORMAL_CONSTANT_3 * np.sqrt(det_S)
    miss = (1.0 - p_detect * gate_probability) * density
    total = miss
    for i in range(kept):
        d2s[i] = np.exp(-0.5 * d2s[i]) / scale  # d2s now holds N_i
        total += p_detect * d2s[i]
    for i in range(DIM_Z):
        y[i] = 0.0
        for j in range(DIM_Z):
            spread[i, j] = 0.0
    for m in range(kept):
        beta = p_detect * d2s[m] / total
        for i in range(DIM_Z):
            y[i] += beta * ys[m, i]
            for j in range(DIM_Z):
                spread[i, j] += beta * (ys[m, i] * ys[m, j])
    for i in range(DIM_Z):
        for j in range(DIM_Z):
            spread[i, j] -= y[i] * y[j]
    return miss / total, total


@njit(cache=True, inline="always", error_model="numpy")
def pda_covariance(
    P: FloatArray, P_prior: FloatArray, K: FloatArray, spread: FloatArray, beta_0: float, KS: FloatArray, n_x: int
) -> None:  # fmt: skip
    """P = beta_0 P- + (1 - beta_0) P_c + K spread K^T in place (P holds P_c), symmetrised."""
    for i in range(n_x):
        for j in range(DIM_Z):
            acc = 0.0
            for m in range(DIM_Z):
                acc += K[i, m] * spread[m, j]
            KS[i, j] = acc
    for i in range(n_x):
        for j in range(n_x):
            acc = 0.0
            for m in range(DIM_Z):
                acc += KS[i, m] * K[j, m]
            P[i, j] = beta_0 * P_prior[i, j] + (1.0 - beta_0) * P[i, j] + acc
    for i in range(n_x):
        for j in range(i + 1, n_x):
            mean = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = mean
            P[j, i] = mean
