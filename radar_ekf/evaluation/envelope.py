"""Divergence: an estimate outside the physical envelope (docs/compare.md, "Track loss and
divergence").

A run whose estimate is faster than ``track_loss.max_speed_mps`` or farther from the radar
than ``track_loss.max_range_m`` has diverged at that scan: it is failed there
(filters.base.FAILED_ENVELOPE), as if its filter had stopped, so its later rows are NaN and
no error after it enters an RMSE, an NEES or a convergence time; track_loss.py counts it lost
from that scan. The test reads the estimate the engines return, so it is the same for every
engine and every filter, and a plugin's too.

Pure functions of arrays, and one that marks a batch track in place."""

from __future__ import annotations

import numpy as np

from radar_ekf.evaluation.phases import SETTLE_STEPS
from radar_ekf.filters.base import FAILED_ENVELOPE, BatchTrack
from radar_ekf.geometry import FloatArray

NEVER = -1


def envelope_exits(x: FloatArray, max_speed: float, max_range: float) -> np.ndarray:
    """Each run's first sample (N,) at which the estimate ``x`` (N, T, 6: velocity, then the
    position relative to the radar) has ``|v| > max_speed`` or ``|R| > max_range``; NEVER if none.
    NaN rows (no estimate yet, or after a failure) are never outside, nor are a run's first
    SETTLE_STEPS estimates: a two-point start from noisy or close-spaced detections can be
    faster than any aircraft while its covariance says so (the reports' RMSE starts there too)."""
    with np.errstate(invalid="ignore"):
        outside = (np.einsum("ntk,ntk->nt", x[..., :3], x[..., :3]) > max_speed * max_speed) | (
            np.einsum("ntk,ntk->nt", x[..., 3:6], x[..., 3:6]) > max_range * max_range
        )
    outside &= np.cumsum(np.isfinite(x[..., 0]), axis=1) > SETTLE_STEPS
    first = np.argmax(outside, axis=1)
    return np.where(outside.any(axis=1), first, NEVER).astype(np.int64)


def fail_outside_envelope(track: BatchTrack, max_speed: float, max_range: float) -> int:
    """Fail every run of ``track`` where its estimate first leaves the envelope (unless its filter
    failed before): ``failed_at`` and FAILED_ENVELOPE set, its rows from there NaN (the manoeuvre
    flags False), as an engine leaves a failed run's. Returns how many runs were failed."""
    exits = envelope_exits(track.x, max_speed, max_range)
    failed = 0
    for n in np.flatnonzero(exits >= 0):
        k = int(exits[n])
        if 0 <= track.failed_at[n] <= k:
            continue
        track.failed_at[n] = k
        track.reasons[n] = FAILED_ENVELOPE
        for rows in (track.x, track.nis, track.window_sum, track.q_scale, track.nees):
            rows[n, k:] = np.nan
        track.maneuver[n, k:] = False
        if n < track.P.shape[0]:
            track.P[n, k:] = np.nan
        if track.mode_probability is not None:
            track.mode_probability[n, k:] = np.nan
        failed += 1
    return failed
