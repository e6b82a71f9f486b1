"""Chi-square sliding-window manoeuvre detector and the adaptive-Q policy (MODEL.md,
"Maneuver detection and adaptive Q"; paper eqs. 28-32). Knows nothing of filterpy.

Per update the normalised innovation squared ``eps(k) = nu^T S^-1 nu`` is pushed into a
window of the last ``L`` values; ``D(k) = sum_{j=k-L+1..k} eps(j)`` is, for a consistent
filter on a non-manoeuvring target, chi-square with ``3 L`` degrees of freedom (Bar-Shalom
et al. 2001, sec. 11.2.2). While ``D(k) >= c`` with ``c = chi2.ppf(1 - alpha, 3 L)`` the
target is declared manoeuvring and the next prediction uses ``q_factor * Q``.

No decision is made until the window holds ``L`` values: a partial sum would need its own
threshold and the first few NIS values after initialisation are the least trustworthy.

The fading-memory alternative (Bar-Shalom, Li and Kirubarajan 2001, sec. 11.2.2) replaces the
window by an exponentially weighted sum ``D(k) = rho D(k-1) + eps(k)``, ``0 < rho < 1``. For
independent ``eps(j) ~ chi2(n_z)`` its steady-state mean is ``n_z / (1 - rho)`` and its variance
``2 n_z / (1 - rho^2)``; matching the first two moments of a scaled chi-square ``a chi2(nu)``
gives ``a = 1 / (1 + rho)`` and ``nu = n_z (1 + rho) / (1 - rho)``, the book's approximation:
``(1 + rho) D(k)`` is about ``chi2(n_z (1 + rho) / (1 - rho))``, so the threshold is
``c = chi2.ppf(1 - alpha, nu) / (1 + rho)``. Its effective window is ``1 / (1 - rho)`` (5 for
the book's rho = 0.8), and no decision is made before that many values have been summed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf.filters.models import DIM_Z
from radar_ekf.stats import chi2_quantile


def window_threshold(window: int, alpha: float, dim_z: int = DIM_Z) -> float:
    """``c = chi2.ppf(1 - alpha, dim_z * L)``: 30.58 for L = 5, alpha = 0.01 (MODEL.md)."""
    return chi2_quantile(1.0 - alpha, dim_z * window)


def fading_dof(rho: float, dim_z: int = DIM_Z) -> float:
    """``nu = n_z (1 + rho) / (1 - rho)``: 27 for rho = 0.8 (module docstring)."""
    return dim_z * (1.0 + rho) / (1.0 - rho)


def fading_threshold(rho: float, alpha: float, dim_z: int = DIM_Z) -> float:
    """``c = chi2.ppf(1 - alpha, nu) / (1 + rho)``: 26.09 for rho = 0.8, alpha = 0.01."""
    return chi2_quantile(1.0 - alpha, fading_dof(rho, dim_z)) / (1.0 + rho)


def fading_window(rho: float) -> int:
    """The effective window ``1 / (1 - rho)``, rounded (5 for rho = 0.8): values summed before
    the first decision."""
    return max(1, round(1.0 / (1.0 - rho)))


WINDOW = "window"  # DetectorSettings.kind: the paper's sliding window of L values
FADING = "fading"  # the fading-memory sum


@dataclass(frozen=True)
class DetectorSettings:
    """Resolved detector parameters: ``adapt`` False keeps Q fixed (the flags are still
    computed, so a fixed-Q run shows what the detector would have said).

    ``kind`` is :data:`WINDOW` (``window`` = L) or :data:`FADING` (``rho``; ``window`` = the
    number of values summed before the first decision, :func:`fading_window`)."""

    window: int
    alpha: float
    threshold: float
    q_factor: float
    adapt: bool
    kind: str = WINDOW
    rho: float = 0.0

    @classmethod
    def sliding(cls, window: int, alpha: float, q_factor: float, adapt: bool) -> DetectorSettings:
        return cls(window, alpha, window_threshold(window, alpha), q_factor, adapt)

    @classmethod
    def fading(cls, rho: float, alpha: float, q_factor: float, adapt: bool = True) -> DetectorSettings:
        return cls(fading_window(rho), alpha, fading_threshold(rho, alpha), q_factor, adapt, FADING, rho)


class SlidingChi2Detector:
    """Window sum of the last ``L`` NIS values against a chi-square threshold.

    The sum is recomputed in order over the window every step rather than kept as a running
    total, so it never drifts and any other engine can reproduce it bit for bit.
    """

    def __init__(self, settings: DetectorSettings) -> None:
        self.settings = settings
        self._values = np.zeros(settings.window)
        self._count = 0

    def push(self, nis: float) -> tuple[float, bool]:
        """Add one NIS value; return ``(D(k), manoeuvring)``. ``D`` is NaN until the window
        is full, and no manoeuvre is declared before then."""
        self._values[self._count % self.settings.window] = nis
        self._count += 1
        if self._count < self.settings.window:
            return float("nan"), False
        total = 0.0
        for j in range(self.settings.window):  # oldest to newest: a fixed summation order
            total += float(self._values[(self._count + j) % self.settings.window])
        return total, total >= self.settings.threshold

    def q_scale_after(self, manoeuvring: bool) -> float:
        """The factor on base Q for the next prediction (the paper's "fledge factor")."""
        return self.settings.q_factor if (manoeuvring and self.settings.adapt) else 1.0


class FadingMemoryChi2Detector:
    """``D(k) = rho D(k-1) + eps(k)`` against ``chi2.ppf(1 - alpha, nu) / (1 + rho)`` (module
    docstring); the same interface as :class:`SlidingChi2Detector`."""

    def __init__(self, settings: DetectorSettings) -> None:
        self.settings = settings
        self._total = 0.0
        self._count = 0

    def push(self, nis: float) -> tuple[float, bool]:
        """Add one NIS value; return ``(D(k), manoeuvring)``, ``D`` NaN (and no manoeuvre)
        until the effective window has been summed."""
        self._total = self.settings.rho * self._total + nis
        self._count += 1
        if self._count < self.settings.window:
            return float("nan"), False
        return self._total, self._total >= self.settings.threshold

    def q_scale_after(self, manoeuvring: bool) -> float:
        return self.settings.q_factor if (manoeuvring and self.settings.adapt) else 1.0


def make_detector(settings: DetectorSettings) -> SlidingChi2Detector | FadingMemoryChi2Detector:
    """The detector ``settings.kind`` names."""
    if settings.kind == FADING:
        return FadingMemoryChi2Detector(settings)
    return SlidingChi2Detector(settings)
