"""What every filter engine takes and returns; no engine is imported here."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf.detector import DetectorSettings
from radar_ekf.geometry import FloatArray
from radar_ekf.models import DIM_X


@dataclass(frozen=True)
class FilterSetup:
    """Everything numeric a filter run needs, as written to run.json's ``"filter"``.

    The filter holds ``x0``/``P0`` at sample ``start_index`` (time ``t0``) and processes the
    samples after it. ``R`` is in radians for the angles.
    """

    start_index: int
    t0: float
    x0: FloatArray
    P0: FloatArray
    R: FloatArray
    sigma_w: float
    detector: DetectorSettings


@dataclass
class FilterTrack:
    """Per-sample filter output, NaN (``maneuver`` False) where the filter has not run yet.

    ``q_scale[k]`` is the factor that multiplied base Q in the prediction *to* sample k;
    ``maneuver[k]`` is the detector's decision after the update at k.
    """

    x: FloatArray  # (T, 6) posterior state
    P: FloatArray  # (T, 6, 6) posterior covariance
    nis: FloatArray  # (T,)
    window_sum: FloatArray  # (T,)
    maneuver: np.ndarray  # (T,) bool
    q_scale: FloatArray  # (T,)
    threshold: float

    @property
    def estimated(self) -> np.ndarray:
        """Rows holding a posterior estimate."""
        return np.isfinite(self.x[:, 0])


def empty_track(count: int, threshold: float) -> FilterTrack:
    return FilterTrack(
        x=np.full((count, DIM_X), np.nan),
        P=np.full((count, DIM_X, DIM_X), np.nan),
        nis=np.full(count, np.nan),
        window_sum=np.full(count, np.nan),
        maneuver=np.zeros(count, dtype=bool),
        q_scale=np.full(count, np.nan),
        threshold=threshold,
    )
