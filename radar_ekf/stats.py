"""Chi-square quantiles, without importing the (slow to import) ``scipy.stats``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import gammaincinv


def chi2_quantile(probability: float, dof: float) -> float:
    """``chi2.ppf(probability, dof)`` as ``2 * P^-1(dof/2, probability)``, the inverse of the
    regularised lower incomplete gamma function (Abramowitz and Stegun 26.4.19)."""
    return float(2.0 * gammaincinv(0.5 * dof, probability))


def chi2_quantile_array(probability: float, dof: ArrayLike) -> NDArray[np.float64]:
    """:func:`chi2_quantile` elementwise over an array of degrees of freedom."""
    return np.asarray(2.0 * gammaincinv(0.5 * np.asarray(dof, dtype=float), probability), dtype=float)


def finite_mean(values: ArrayLike) -> float:
    """Mean of the finite values; NaN (silently) when there are none."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


def finite_max(values: ArrayLike) -> float:
    """Largest finite value; NaN (silently) when there are none."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else float("nan")
