"""The batch kernels' common inputs, built once per batch from the Python-side setups:
contiguous float64 arrays of the initial states, covariances, noise levels and detector
settings that the compiled EKF and IMM kernels read."""

from __future__ import annotations

from typing import Any

import numpy as np

from radar_ekf.filters.base import (
    FilterSetup,
)
from radar_ekf.geometry import FloatArray
from radar_ekf.models import DIM_Z


def kernel_inputs(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    truth: FloatArray,
    setups: list[FilterSetup],
    sigma_rows: FloatArray | None,
) -> tuple[Any, ...]:
    """The arguments both batch kernels start with, contiguous float64: t, z, observer (N or 1
    runs), truth, start samples, x0, P0, R, per-row sigmas (N or 1 runs; NaN = R's), observer sigma."""
    first = setups[0]
    observer_runs = observer if observer.ndim == 3 else observer[None]
    rows = (
        np.full((1, 1, DIM_Z), np.nan)
        if sigma_rows is None
        else (sigma_rows if sigma_rows.ndim == 3 else sigma_rows[None])
    )
    return (
        np.ascontiguousarray(t, dtype=np.float64),
        np.ascontiguousarray(z, dtype=np.float64),
        np.ascontiguousarray(observer_runs, dtype=np.float64),
        np.ascontiguousarray(truth, dtype=np.float64),
        np.array([s.start_index for s in setups], dtype=np.int64),
        np.ascontiguousarray(np.stack([s.x0 for s in setups]), dtype=np.float64),
        np.ascontiguousarray(np.stack([s.P0 for s in setups]), dtype=np.float64),
        np.ascontiguousarray(first.R, dtype=np.float64),
        np.ascontiguousarray(rows, dtype=np.float64),
        float(first.observer_sigma),
    )
