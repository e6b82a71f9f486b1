"""bounds.csv: the PCRLBs of a run or a comparison (bounds.py), one block of rows per bound:
``t, bound (cv | truth), pos_rmse_bound_m, vel_rmse_bound_mps``."""

from __future__ import annotations

import numpy as np
import pandas as pd

from radar_ekf.evaluation.bounds import Bound
from radar_ekf.geometry import FloatArray

BOUND_COLUMNS = ["t", "bound", "pos_rmse_bound_m", "vel_rmse_bound_mps"]


def bounds_table(bounds: list[Bound]) -> pd.DataFrame:
    frames = [
        pd.DataFrame(
            {
                "t": b.t,
                "bound": b.name,
                "pos_rmse_bound_m": b.position_rmse_m,
                "vel_rmse_bound_mps": b.velocity_rmse_mps,
            }
        )
        for b in bounds
    ]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=BOUND_COLUMNS)


def bound_columns(bounds: list[Bound], t: FloatArray) -> dict[str, FloatArray]:
    """Per-step columns ``position_bound_<name>_m`` and ``velocity_bound_<name>_mps`` at ``t``
    (NaN before the filter's first estimate), for tables indexed by step."""
    columns: dict[str, FloatArray] = {}
    for b in bounds:
        position, velocity = b.on(np.asarray(t))
        columns[f"position_bound_{b.name}_m"] = position
        columns[f"velocity_bound_{b.name}_mps"] = velocity
    return columns
