"""Track loss, a measured outcome (docs/clutter.md, "Track loss").

A run's track is lost from the first of ``scans`` consecutive scans at which the estimate's
predicted measurement lies more than ``sigmas`` measurement standard deviations from the
truth's: ``d_k = |diag(sigma)^-1 (h(x_k|k) - h(x_k))|`` (bearing difference wrapped), the
Mahalanobis distance with R, where h is the radar's range, bearing and elevation. At 10 sigmas
the target's own detection lies far outside any gate a tracker would draw around its estimate
(a 99 % gate is 3.4 sigmas of S, and S is about R once a track has settled), so a track past it
for 5 scans follows something else. A filter that fails is lost where it fails. Lost is
absorbing: a track that is lost is not counted as held again should its estimate come back
(a tracker would have dropped it). The same definition serves every filter, including the
ones given the target's own detection (for them it says that a tracker which had to associate
would have lost the target there).

Pure functions of arrays."""

from __future__ import annotations

import numpy as np

from radar_ekf.geometry import FloatArray, cartesian_to_polar, wrap_pi
from radar_ekf.scenario.clutter import TrackLoss

NEVER = -1


def measurement_distances(estimate: FloatArray, truth: FloatArray, sigmas: FloatArray) -> FloatArray:
    """``d`` (N, T): the estimate's predicted measurement from the truth's in units of R's
    standard deviations (``estimate`` and ``truth``: (N, T, 6) states, positions relative to the
    same observer position); NaN where there is no estimate."""
    difference = cartesian_to_polar(estimate[..., 3:6]) - cartesian_to_polar(truth[..., 3:6])
    difference[..., 1] = wrap_pi(difference[..., 1])
    scaled = difference / sigmas
    return np.asarray(np.sqrt(np.sum(scaled * scaled, axis=-1)))


def loss_steps(distance: FloatArray, failed_at: np.ndarray, sigmas: float, scans: int) -> np.ndarray:
    """Each run's loss sample (N,): the first of ``scans`` consecutive samples with ``distance``
    above ``sigmas``, or its failure sample if that comes first; :data:`NEVER` if neither.
    Samples without an estimate (before the filter starts) break no run of samples and add none."""
    runs, steps = distance.shape
    lost = np.full(runs, NEVER, dtype=np.int64)
    streak = np.zeros(runs, dtype=np.int64)
    with np.errstate(invalid="ignore"):
        far = distance > sigmas
    for k in range(steps):
        streak = np.where(far[:, k], streak + 1, np.where(np.isnan(distance[:, k]), streak, 0))
        newly = (streak >= scans) & (lost == NEVER)
        if newly.any():
            # the first sample of the streak: counted back over the samples that held an estimate
            held = np.flatnonzero(newly)
            for n in held:
                seen = np.flatnonzero(np.isfinite(distance[n, : k + 1]))
                lost[n] = seen[-scans]
    failed = (failed_at >= 0) & ((lost == NEVER) | (failed_at < lost))
    lost[failed] = failed_at[failed]
    return lost


def regained(distance: FloatArray, lost_at: np.ndarray, sigmas: float, failed_at: np.ndarray) -> np.ndarray:
    """The lost runs (N,) whose last estimate lies within ``sigmas`` again: a loss that a tracker
    which kept the track going would have come back from (a turn's lag, not a wrong target). A
    run whose filter failed did not keep going, and is never regained."""
    out = np.zeros(lost_at.size, dtype=bool)
    for n in np.flatnonzero((lost_at >= 0) & (failed_at < 0)):
        finite = distance[n][np.isfinite(distance[n])]
        out[n] = bool(finite.size and finite[-1] <= sigmas)
    return out


def track_losses(
    estimate: FloatArray, truth: FloatArray, failed_at: np.ndarray, loss: tuple[FloatArray, TrackLoss] | None,
    detected: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Each run's loss sample and whether it was regained, (N,) each, for ``loss`` = (R's
    standard deviations, the scenario's ``track_loss``); without one, no run is lost.

    ``detected`` (N, T), for a target without clutter: only the scans at which the target was
    detected count, the others neither add to a streak nor break it. A scan without clutter
    holds the target's detection or nothing, so a coverage hole or a missed scan is coasted,
    not lost: the tracker's first detection after it is the target's, and the track is lost
    only if its estimates stay far from the truth over ``scans`` detections (a divergence, or a
    lag no gate would take in)."""
    if loss is None:
        return np.full(failed_at.size, NEVER, dtype=np.int64), np.zeros(failed_at.size, dtype=bool)
    sigmas, rule = loss
    distance = measurement_distances(estimate, truth, sigmas)
    if detected is not None:
        distance = np.where(detected, distance, np.nan)
    lost_at = loss_steps(distance, failed_at, rule.sigmas, rule.scans)
    return lost_at, regained(distance, lost_at, rule.sigmas, failed_at)


def lost_share_by_step(lost_at: np.ndarray, steps: int) -> FloatArray:
    """The share of runs lost by each sample (T,)."""
    counts = np.bincount(lost_at[lost_at >= 0], minlength=steps)[:steps]
    return np.cumsum(counts) / max(lost_at.size, 1)
