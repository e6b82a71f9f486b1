"""The metrics of an air picture (evaluation/picture.py) on pictures built by hand, where each
figure can be counted on the fingers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from radar_ekf.evaluation.picture import (
    NO_TRACK,
    false_track_ids,
    false_tracks_per_hour,
    held_by,
    truth_records,
)

CUTOFF = 100.0


def picture() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """8 scans 10 s apart. Truth 0 at x = 0 all along; truth 1 at x = 10 km, seen from scan 2.
    Track 7 holds truth 0 at scans 1-3, track 9 takes it over at scans 5-7 (a break and a swap);
    track 8 holds truth 1 from scan 4; track 11 is confirmed far from both at scans 2-3 (false)."""
    t = np.arange(8) * 10.0
    truths = np.full((8, 2, 3), np.nan)
    truths[:, 0] = [0.0, 0.0, 1000.0]
    truths[2:, 1] = [10_000.0, 0.0, 1000.0]
    covered = np.isfinite(truths[..., 0])
    tracks = np.full((8, 3, 3), np.nan)
    ids = np.full((8, 3), NO_TRACK)
    tracks[1:4, 0], ids[1:4, 0] = [5.0, 0.0, 1000.0], 7
    tracks[5:, 0], ids[5:, 0] = [-8.0, 3.0, 1000.0], 9
    tracks[4:, 1], ids[4:, 1] = [10_020.0, 0.0, 1000.0], 8
    tracks[2:4, 2], ids[2:4, 2] = [50_000.0, 0.0, 1000.0], 11
    return t, truths, covered, tracks, ids


def test_who_holds_whom() -> None:
    _, truths, _, tracks, ids = picture()
    held = held_by(truths, tracks, ids, CUTOFF)
    assert held[:, 0].tolist() == [-1, 7, 7, 7, -1, 9, 9, 9]
    assert held[:, 1].tolist() == [-1, -1, -1, -1, 8, 8, 8, 8]


def test_each_truths_record() -> None:
    t, truths, covered, tracks, ids = picture()
    first, second = truth_records(t, held_by(truths, tracks, ids, CUTOFF), covered)
    assert first.time_to_first_track_s == 10.0 and first.covered_scans == 8
    assert first.completeness == pytest.approx(6 / 8, rel=1e-15)
    assert (first.breaks, first.swaps) == (1, 1)
    assert second.time_to_first_track_s == 20.0  # seen from scan 2 (20 s), held from scan 4 (40 s)
    assert second.completeness == pytest.approx(4 / 6, rel=1e-15)
    assert (second.breaks, second.swaps) == (0, 0)


def test_a_truth_never_held_and_a_swap_without_a_gap() -> None:
    t = np.arange(4) * 1.0
    held = np.array([[NO_TRACK, 3], [NO_TRACK, 3], [NO_TRACK, 4], [NO_TRACK, 3]])
    never, swapping = truth_records(t, held, np.ones((4, 2), dtype=bool))
    assert math.isnan(never.time_to_first_track_s) and never.completeness == 0.0 and never.breaks == 0
    assert (swapping.breaks, swapping.swaps) == (0, 2)  # 3 -> 4 -> 3, held throughout


def test_false_tracks() -> None:
    _, truths, _, tracks, ids = picture()
    held = held_by(truths, tracks, ids, CUTOFF)
    assert false_track_ids(held, ids).tolist() == [11]
    assert false_tracks_per_hour(1, 1800.0) == 2.0
    assert math.isnan(false_tracks_per_hour(1, 0.0))
