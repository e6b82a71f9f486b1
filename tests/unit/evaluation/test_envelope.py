"""Divergence (evaluation/envelope.py) and loss counted on detected scans only (track_loss.py)."""

from __future__ import annotations

import numpy as np

from radar_ekf.evaluation.envelope import NEVER, envelope_exits, fail_outside_envelope
from radar_ekf.evaluation.track_loss import track_losses
from radar_ekf.filters.base import FAILED_ENVELOPE, FAILED_NOT_PD, BatchTrack
from radar_ekf.scenario.clutter import TrackLoss


def straight_track(runs: int = 3, steps: int = 30) -> BatchTrack:
    track = BatchTrack.empty(runs, steps, 30.0, runs)
    track.x[:] = [200.0, 0.0, 0.0, 5e4, 0.0, 1e3]
    track.x[:, 0] = np.nan  # before the filter starts
    for name in ("nis", "window_sum", "q_scale", "nees"):
        getattr(track, name)[:, 1:] = 1.0
    track.P[:, 1:] = np.eye(6)
    track.maneuver[:, 1:] = True
    return track


def test_a_run_is_failed_where_it_first_leaves_the_envelope_and_nothing_after_is_kept() -> None:
    track = straight_track()
    track.x[0, 24, 0] = 2000.0  # run 0: too fast at sample 24
    track.x[1, 26, 3] = 2e6  # run 1: too far at sample 26
    track.x[1, 28, 0] = 5000.0  # and too fast later: the first exit counts
    track.x[2, 5, 0] = 9000.0  # run 2: too fast among its first 20 estimates only: settling
    assert list(envelope_exits(track.x, 1000.0, 1e6)) == [24, 26, NEVER]
    track.x[2, 5, 0] = 200.0
    assert fail_outside_envelope(track, 1000.0, 1e6) == 2
    assert list(track.failed_at) == [24, 26, -1]
    assert list(track.reasons) == [FAILED_ENVELOPE, FAILED_ENVELOPE, 0]
    for n, k in ((0, 24), (1, 26)):
        assert np.isnan(track.x[n, k:]).all() and np.isfinite(track.x[n, 1:k]).all()
        assert np.isnan(track.nees[n, k:]).all() and np.isnan(track.P[n, k:]).all()
        assert not track.maneuver[n, k:].any() and track.maneuver[n, 1:k].all()
    assert np.isfinite(track.x[2, 1:]).all()


def test_an_earlier_failure_of_the_filter_is_kept() -> None:
    track = straight_track()
    track.failed_at[0], track.reasons[0] = 2, FAILED_NOT_PD
    track.x[0, 2:] = np.nan
    track.x[2, 25, 1] = 3000.0
    assert fail_outside_envelope(track, 1000.0, 1e6) == 1
    assert list(track.failed_at) == [2, -1, 25] and track.reasons[0] == FAILED_NOT_PD


def test_without_clutter_a_coasted_hole_is_not_a_loss() -> None:
    """Ten samples, the estimate 20 sigmas off at samples 3-7 where the target went undetected:
    counting every scan loses the run at 3; counting detected scans only, it is held."""
    steps = 10
    truth = np.zeros((1, steps, 6))
    truth[..., 3:6] = [0.0, 5e4, 1e3]
    estimate = truth.copy()
    estimate[0, 3:8, 3] += 20 * 50.0 * 1.0  # 1 km across at 50 km: 20 mrad, 20 sigmas of 1 mrad
    sigmas = np.array([50.0, 1e-3, 1e-3])
    rule = TrackLoss(sigmas=10, scans=5)
    failed = np.array([-1])
    lost, _ = track_losses(estimate, truth, failed, (sigmas, rule))
    assert lost[0] == 3
    detected = np.ones((1, steps), dtype=bool)
    detected[0, 3:8] = False
    held, _ = track_losses(estimate, truth, failed, (sigmas, rule), detected)
    assert held[0] == -1
