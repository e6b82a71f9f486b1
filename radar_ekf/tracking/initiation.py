"""Where tracks start: two detections of successive scans that no track took, close enough for
an aircraft to have flown from one to the other (two-point initiation; Blackman and Popoli
1999, sec. 3.2, "two-point velocity initiation" with a maximum-speed gate).

Detection ``a`` of the previous scan and ``b`` of this one (positions in the local frame, the
observer's own position added) may start a track when

    |p_b - p_a| <= v_max dt + slack,   slack = k_sigma sqrt(trace(C_a) + trace(C_b))

with ``C`` each detection's position covariance ``J R J^T`` (polar to Cartesian), so that a
target at the speed bound is not lost to its measurement noise. Each detection of this scan,
in the scan's order of range, takes the nearest previous detection that passes and that no
earlier one took; a detection that starts a track is not used again. The new track's
first two scans are hits (tracking/logic.start_two_point: tentative for M >= 3), its state and
covariance the two-point estimate of filters/initialise.py.

:func:`initiation_pairs` is loops and scalars only: the fast engine compiles this very function.
:func:`feasible_pairs`, the MHT's (whose hypotheses are Python in both engines), is NumPy."""

from __future__ import annotations

import math

import numpy as np

from radar_ekf.geometry import FloatArray

K_SIGMA = 3.0  # the speed gate's slack, in standard deviations of the position difference


def initiation_pairs(previous: FloatArray, previous_spread: FloatArray, current: FloatArray,
                     current_spread: FloatArray, dt: float, max_speed: float, pairs: np.ndarray) -> int:  # fmt: skip
    """Pairs ``(index in previous, index in current)`` written to ``pairs`` (at least
    ``len(current)`` rows, 2 columns), their number returned. ``previous`` and ``current`` are
    the free detections' positions (n, 3); ``*_spread`` each one's ``trace(C)`` (n,)."""
    used = np.zeros(previous.shape[0], dtype=np.bool_)
    found = 0
    for b in range(current.shape[0]):
        best, best_at = math.inf, -1
        for a in range(previous.shape[0]):
            if used[a]:
                continue
            dx = current[b, 0] - previous[a, 0]
            dy = current[b, 1] - previous[a, 1]
            dz = current[b, 2] - previous[a, 2]
            distance = math.sqrt(dx * dx + dy * dy + dz * dz)
            bound = max_speed * dt + K_SIGMA * math.sqrt(previous_spread[a] + current_spread[b])
            if distance <= bound and distance < best:
                best, best_at = distance, a
        if best_at >= 0:
            used[best_at] = True
            pairs[found, 0] = best_at
            pairs[found, 1] = b
            found += 1
    return found


def feasible_pairs(previous: FloatArray, previous_spread: FloatArray, current: FloatArray,
                   current_spread: FloatArray, dt: float, max_speed: float) -> list[tuple[int, int]]:  # fmt: skip
    """Every pair ``(a, b)`` under the speed bound of :func:`initiation_pairs`, in order of ``a``
    then ``b``, none taken over another: the MHT's starts (tracking/mht.py), where each first
    detection is a family and each second one a branch of it."""
    distance = np.sqrt(((current[None, :, :] - previous[:, None, :]) ** 2).sum(axis=-1))
    bound = max_speed * dt + K_SIGMA * np.sqrt(previous_spread[:, None] + current_spread[None, :])
    return [(int(a), int(b)) for a, b in np.argwhere(distance <= bound)]
