"""Each target's own bound in a picture (experiments/picture_bounds.py): where it exists, what a
turn and clutter do to it."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.experiments.picture_bounds import target_bounds
from radar_ekf.experiments.picture_compare import tracker_settings
from radar_ekf.experiments.picture_simulation import checked_truth
from radar_ekf.scenario.picture import load_picture
from tests.conftest import SCENARIOS


@pytest.fixture(scope="module")
def crossing():  # type: ignore[no-untyped-def]
    picture = load_picture(SCENARIOS / "crossing.yaml")
    truth = checked_truth(picture, "crossing")
    entry = picture.trackers[0]
    return picture, truth, target_bounds(truth, tracker_settings(picture.radar, entry), entry.gate_probability)


def test_a_bound_exists_from_the_second_scan_in_coverage_to_the_end_of_life(crossing) -> None:  # type: ignore[no-untyped-def]
    _, truth, (position, velocity) = crossing
    for n in range(truth.alive.shape[1]):
        seen = np.flatnonzero(truth.seen[:, n])
        expected = np.zeros(truth.t.size, dtype=bool)
        expected[seen[1] : np.flatnonzero(truth.alive[:, n])[-1] + 1] = True
        np.testing.assert_array_equal(np.isfinite(position[:, n]), expected)
        np.testing.assert_array_equal(np.isfinite(velocity[:, n]), expected)


def test_a_turn_raises_the_bound_and_a_straight_leg_lowers_it(crossing) -> None:  # type: ignore[no-untyped-def]
    """turner turns at 3 deg/s from 200 s: its velocity bound there is above the one just
    before; the straight east-1's falls over its life (no process noise on a leg)."""
    picture, truth, (_, velocity) = crossing
    turner, east = picture.target_names().index("turner"), picture.target_names().index("east-1")
    before = velocity[np.flatnonzero(truth.t < 200.0)[-1], turner]
    during = velocity[(truth.t > 210.0) & (truth.t < 230.0), turner]
    assert (during > 1.5 * before).all()
    leg = velocity[np.isfinite(velocity[:, east]), east]
    assert leg[-1] < 0.5 * leg[5]


def test_dense_clutter_raises_the_bound(crossing) -> None:  # type: ignore[no-untyped-def]
    """crossing.yaml's 20 false alarms a scan over 120 km are 1e-5 in a track's gate: q and the
    bound barely move (q 0.8937 against 0.8943 without). A density of 100 per m rad^2 puts 12.6
    in the gate: q falls to 0.176, and every bound after its start is higher (the IRF's Monte
    Carlo error, 2e-4 there, is far below the change)."""
    import dataclasses

    picture, truth, (position, _) = crossing
    entry = picture.trackers[0]
    settings = tracker_settings(picture.radar, entry)
    dense = dataclasses.replace(settings, false_alarm_density=100.0)
    crowded, _ = target_bounds(truth, dense, entry.gate_probability)
    after = np.isfinite(position) & np.isfinite(np.roll(position, 1, axis=0))
    assert (crowded[after] > 1.05 * position[after]).all()
