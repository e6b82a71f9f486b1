"""Small fixed-size matrix operations for the compiled kernels: products into preallocated
outputs, the cofactor 3x3 inverse, a Cholesky Mahalanobis form, angle wrapping. Written as
loops so numba emits them without temporaries.

Compiled as the package docstring says (``error_model="numpy"``, ``cache=True``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from radar_ekf.filters.models import DIM_Z
from radar_ekf.geometry import FloatArray


@njit(cache=True, inline="always", error_model="numpy")
def wrap_pi(a: float) -> float:
    # Same expression as geometry.wrap_pi: (-pi, pi].
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


@njit(cache=True, inline="always", error_model="numpy")
def copy_block(a: FloatArray, out: FloatArray) -> None:
    """out = a[:n, :m] for out of shape (n, m), element by element: a slice assignment would
    compile numba's shape-mismatch error message (its string formatting), seconds per kernel."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = a[i, j]


@njit(cache=True, inline="always", error_model="numpy")
def copy_vector(a: FloatArray, out: FloatArray) -> None:
    """out = a[:n] for out of length n, element by element (as copy_block)."""
    for i in range(out.shape[0]):
        out[i] = a[i]


@njit(cache=True, inline="always", error_model="numpy")
def fill_zero(out: FloatArray) -> None:
    """out[:, :] = 0 element by element (as copy_block, without numba's slice machinery)."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def matmul(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """out = a @ b for small matrices, in place (numba's @ allocates and calls BLAS: slow at 6x6)."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            acc = 0.0
            for m in range(a.shape[1]):
                acc += a[i, m] * b[m, j]
            out[i, j] = acc


@njit(cache=True, inline="always", error_model="numpy")
def inverse3(s: FloatArray, out: FloatArray) -> float:
    """Inverse of a 3x3 matrix by cofactors, in place; returns the determinant (the inverse is
    only valid when it is finite and > 0, as it is for an innovation covariance)."""
    c00 = s[1, 1] * s[2, 2] - s[1, 2] * s[2, 1]
    c01 = s[1, 2] * s[2, 0] - s[1, 0] * s[2, 2]
    c02 = s[1, 0] * s[2, 1] - s[1, 1] * s[2, 0]
    det = s[0, 0] * c00 + s[0, 1] * c01 + s[0, 2] * c02
    if not (det > 0.0 and np.isfinite(det)):
        return float(det)  # singular or indefinite: the caller stops this run, out is not used
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (s[0, 2] * s[2, 1] - s[0, 1] * s[2, 2]) * inv
    out[1, 1] = (s[0, 0] * s[2, 2] - s[0, 2] * s[2, 0]) * inv
    out[2, 1] = (s[0, 1] * s[2, 0] - s[0, 0] * s[2, 1]) * inv
    out[0, 2] = (s[0, 1] * s[1, 2] - s[0, 2] * s[1, 1]) * inv
    out[1, 2] = (s[0, 2] * s[1, 0] - s[0, 0] * s[1, 2]) * inv
    out[2, 2] = (s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]) * inv
    return float(det)


@njit(cache=True, inline="always", error_model="numpy")
def mahalanobis(P: FloatArray, e: FloatArray, chol: FloatArray, w: FloatArray) -> float:
    """e^T P^-1 e by a Cholesky factorisation P = L L^T (NaN if P is not positive definite)."""
    n = e.size
    for i in range(n):
        for j in range(i + 1):
            acc = P[i, j]
            for m in range(j):
                acc -= chol[i, m] * chol[j, m]
            if i == j:
                if acc <= 0.0:
                    return np.nan
                chol[i, i] = np.sqrt(acc)
            else:
                chol[i, j] = acc / chol[j, j]
    total = 0.0
    for i in range(n):  # w = L^-1 e, and e^T P^-1 e = |w|^2
        acc = e[i]
        for m in range(i):
            acc -= chol[i, m] * w[m]
        w[i] = acc / chol[i, i]
        total += w[i] * w[i]
    return total


@njit(cache=True, inline="always", error_model="numpy")
def quadratic3(SI: FloatArray, y: FloatArray) -> float:
    """y^T SI y (the NIS) for a 3-vector, summed in the reference order."""
    nis = 0.0
    for i in range(DIM_Z):
        acc = 0.0
        for m in range(DIM_Z):
            acc += SI[i, m] * y[m]
        nis += y[i] * acc
    return nis


@njit(cache=True, inline="always", error_model="numpy")
def mix_into(xs: FloatArray, Ps: FloatArray, weights: FloatArray, x_out: FloatArray, P_out: FloatArray) -> None:
    """x = sum_i w_i x_i, P = sum_i w_i [P_i + (x_i - x)(x_i - x)^T], summed in model order
    from zero (reference.imm.mix), for the IMM."""
    n = xs.shape[1]
    for a in range(n):
        acc = 0.0
        for i in range(xs.shape[0]):
            acc = acc + weights[i] * xs[i, a]
        x_out[a] = acc
    for a in range(n):
        for b in range(n):
            acc = 0.0
            for i in range(xs.shape[0]):
                acc = acc + weights[i] * (Ps[i, a, b] + (xs[i, a] - x_out[a]) * (xs[i, b] - x_out[b]))
            P_out[a, b] = acc
