"""Arithmetic whose floats do not depend on the CPU: the transcendental functions and the
small matrix products that the simulation, the initialisation, the bounds and the metrics use
(docs/numerical-contract.md).

Why this module exists. NumPy picks an implementation of each ufunc for the CPU it runs on.
Its float64 ``sin``, ``cos``, ``exp``, ``log`` give the C library's (libm's) result on an
x86-64-v3 (AVX2) machine, but on an AVX-512 machine (``X86_V4``) NumPy computes them, and
``arctan2``, ``arcsin``, ``power`` and the rest, with SIMD code of its own (Intel's SVML and
NumPy's AVX512F kernels) whose last bit differs from libm's in a share of the inputs
(``numpy.lib.introspect.opt_func_info`` lists the targets). A last-bit difference in a
simulated bearing then reaches every estimate, and a filter at a tipping point (an IMM that
switches model a step earlier) amplifies it by orders of magnitude. The same holds for the
BLAS behind ``@`` and ``np.linalg``: OpenBLAS picks its kernels, and their order of sums, by
CPU (Haswell, SkylakeX, Zen, ...).

So, here:

* ``sin``, ``cos``, ``arctan2``, ``exp`` call libm once per element (Python's ``math``), the
  function numba's compiled kernels call too, so the two engines compute the same floats.
  glibc selects one implementation for every CPU with FMA and AVX2 (all x86-64-v3 and later,
  AVX-512 ones included); an older CPU without FMA takes another, whose results differ in the
  last bit for some inputs (measured in docs/numerical-contract.md).
* ``matmul`` and ``cholesky3`` are written as elementwise products and sums in a fixed order:
  IEEE-754 makes each of those exact to the last bit on every machine.

libm costs about 250 ns an element through ``math`` against 30 ns for NumPy's SIMD: a few per
cent of a comparison's time (the call sites are per run-step, the filters' cost is per
run-step and filter).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

_SIN = np.frompyfunc(math.sin, 1, 1)
_COS = np.frompyfunc(math.cos, 1, 1)
_EXP = np.frompyfunc(math.exp, 1, 1)
_ATAN2 = np.frompyfunc(math.atan2, 2, 1)


def _floats(values: ArrayLike) -> FloatArray:
    return np.asarray(values, dtype=np.float64)


def _where_finite(function: np.ufunc, x: FloatArray, otherwise: FloatArray) -> FloatArray:
    """``function`` (libm through ``math``) where ``x`` is finite, ``otherwise`` elsewhere:
    ``math`` raises on what NumPy answers with NaN or inf. A single finite value goes to libm
    directly (the reference filters' h(x), once a step: a third of the call's cost)."""
    if x.ndim == 0 and math.isfinite(x):
        return _floats(function(float(x)))
    finite = np.isfinite(x)
    if finite.all():
        return _floats(function(x))
    out = np.array(otherwise, dtype=np.float64)
    out[finite] = _floats(function(x[finite]))
    return out


def sin(x: ArrayLike) -> FloatArray:
    """libm's ``sin``, elementwise (NaN for inf and NaN, as NumPy's)."""
    values = _floats(x)
    return _where_finite(_SIN, values, np.full(values.shape, np.nan))


def cos(x: ArrayLike) -> FloatArray:
    """libm's ``cos``, elementwise (NaN for inf and NaN, as NumPy's)."""
    values = _floats(x)
    return _where_finite(_COS, values, np.full(values.shape, np.nan))


EXP_OVERFLOW = 709.782712893384  # log of the largest float64: exp overflows past it


def exp(x: ArrayLike) -> FloatArray:
    """libm's ``exp``, elementwise (inf past ``EXP_OVERFLOW``, 0 at -inf, NaN for NaN, as NumPy's)."""
    values = _floats(x)
    beyond = np.where(values > 0.0, np.inf, np.where(values < 0.0, 0.0, np.nan))
    safe = np.where(values > EXP_OVERFLOW, np.inf, values)
    return _where_finite(_EXP, safe, beyond)


def arctan2(y: ArrayLike, x: ArrayLike) -> FloatArray:
    """libm's ``atan2(y, x)``, elementwise with broadcasting: the angle of (x, y) in [-pi, pi]
    (libm answers inf and NaN as NumPy does)."""
    if np.ndim(y) == 0 and np.ndim(x) == 0:  # one angle (the reference filters' h(x)): libm directly
        return _floats(math.atan2(float(y), float(x)))  # type: ignore[arg-type]
    return _floats(_ATAN2(_floats(y), _floats(x)))


def matmul(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """``a @ b`` over the last two axes (broadcast over the others), each entry
    ``sum_k a[i, k] b[k, j]`` summed k = 0, 1, ... in that order: no BLAS kernel, so the same
    floats on every machine. For the small (3 x 3 to 7 x 7) matrices of the model only."""
    left, right = _floats(a), _floats(b)
    products = left[..., :, :, None] * right[..., None, :, :]
    out = products[..., 0, :].copy()
    for k in range(1, products.shape[-2]):
        out += products[..., k, :]
    return out


def cholesky3(a: FloatArray) -> FloatArray:
    """Lower Cholesky factors ``L L^T = a`` of symmetric 3 x 3 matrices stacked on the leading
    axes (the Cholesky-Banachiewicz order, as LAPACK's unblocked potf2). Raises
    ``np.linalg.LinAlgError`` where a matrix is not positive definite, as ``np.linalg.cholesky``."""
    m = _floats(a)
    lower = np.zeros_like(m)
    with np.errstate(invalid="ignore", divide="ignore"):
        d0 = m[..., 0, 0]
        l00 = np.sqrt(d0)
        l10 = m[..., 1, 0] / l00
        l20 = m[..., 2, 0] / l00
        d1 = m[..., 1, 1] - l10 * l10
        l11 = np.sqrt(d1)
        l21 = (m[..., 2, 1] - l20 * l10) / l11
        d2 = m[..., 2, 2] - l20 * l20 - l21 * l21
        l22 = np.sqrt(d2)
    if not (np.all(d0 > 0.0) and np.all(d1 > 0.0) and np.all(d2 > 0.0)):  # NaN fails too
        raise np.linalg.LinAlgError("Matrix is not positive definite")
    lower[..., 0, 0], lower[..., 1, 0], lower[..., 2, 0] = l00, l10, l20
    lower[..., 1, 1], lower[..., 2, 1], lower[..., 2, 2] = l11, l21, l22
    return lower


def inverse_quadratic(covariance: FloatArray, error: FloatArray) -> FloatArray:
    """``e^T P^-1 e`` for rows ``error`` (N, n) and symmetric ``covariance`` (N, n, n), by
    Cholesky factors ``P = L L^T`` and forward substitution ``L y = e``: ``|y|^2``. NaN for a
    row whose P is not positive definite (no NEES exists there)."""
    P, e = _floats(covariance), _floats(error)
    n = e.shape[-1]
    lower = np.zeros_like(P)
    y = np.zeros_like(e)
    with np.errstate(invalid="ignore", divide="ignore"):
        for j in range(n):
            pivot = P[:, j, j].copy()
            for k in range(j):
                pivot -= lower[:, j, k] * lower[:, j, k]
            lower[:, j, j] = np.sqrt(np.where(pivot > 0.0, pivot, np.nan))
            for i in range(j + 1, n):
                s = P[:, i, j].copy()
                for k in range(j):
                    s -= lower[:, i, k] * lower[:, j, k]
                lower[:, i, j] = s / lower[:, j, j]
        for i in range(n):
            s = e[:, i].copy()
            for k in range(i):
                s -= lower[:, i, k] * y[:, k]
            y[:, i] = s / lower[:, i, i]
        total = y[:, 0] * y[:, 0]
        for i in range(1, n):
            total += y[:, i] * y[:, i]
    return total
