"""Chi-square sliding-window manoeuvre detector and the adaptive-Q policy (MODEL.md,
"Maneuver detection and adaptive Q"; paper eqs. 28-32). Knows nothing of filterpy.

Per update the normalised innovation squared ``eps(k) = nu^T S^-1 nu`` is pushed into a
window of the last ``L`` values; ``D(k) = sum_{j=k-L+1..k} eps(j)`` is, for a consistent
filter on a non-manoeuvring target, chi-square with ``3 L`` degrees of freedom (Bar-Shalom
et al. 2001, sec. 11.2.2). While ``D(k) >= c`` with ``c = chi2.ppf(1 - alpha, 3 L)`` the
target is declared manoeuvring and the next prediction uses ``q_factor * Q``.

No decision is made until the window holds ``L`` values: a partial sum would need its own
threshold and the first few NIS values after initialisation are the least trustworthy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf.models import DIM_Z
from radar_ekf.stats import chi2_quantile


def window_threshold(window: int, alpha: float, dim_z: int = DIM_Z) -> float:
    """``c = chi2.ppf(1 - alpha, dim_z * L)``: 30.58 for L = 5, alpha = 0.01 (MODEL.md)."""
    return chi2_quantile(1.0 - alpha, dim_z * window)


@dataclass(frozen=True)
class DetectorSettings:
    """Resolved detector parameters: ``adapt`` False keeps Q fixed (the flags are still
    computed, so a fixed-Q run shows what the detector would have said)."""

    window: int
    alpha: float
    threshold: float
    q_factor: float
    adapt: bool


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
