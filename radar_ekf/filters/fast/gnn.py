"""Global nearest neighbour in the fast engine: tracking/gnn.py's costs compiled from the very
function the reference engine runs, and their assignment by filters/fast/assignment.py, which
gives scipy's pairs, so both engines take the same detection for every track."""

from __future__ import annotations

import numpy as np
from numba import njit

from radar_ekf.filters.fast.assignment import solve
from radar_ekf.geometry import FloatArray
from radar_ekf.tracking import gnn

MISSED = gnn.MISSED
gnn_costs = njit(error_model="numpy")(gnn.gnn_costs)


@njit(error_model="numpy")
def assigned_detections(cost: FloatArray, detections: int, taken: np.ndarray) -> int:
    """The detection each track takes into ``taken`` (tracks,), :data:`MISSED` for its miss
    column (tracking/gnn.py). Returns 0, or the assignment's failure code (never, with every
    track's own miss column finite)."""
    tracks = cost.shape[0]
    rows = np.empty(tracks, dtype=np.int64)
    columns = np.empty(tracks, dtype=np.int64)
    for i in range(tracks):
        taken[i] = MISSED
    found = solve(cost, rows, columns)
    if found < 0:
        return found
    for k in range(found):
        if columns[k] < detections:
            taken[rows[k]] = columns[k]
    return 0
