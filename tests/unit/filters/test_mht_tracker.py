"""The track-oriented MHT (filters/mht_tracker.py) on the bundled crossing.yaml, runs 0 and 1
(fixed seeds: a regression of the tracker's behaviour; the rates over many runs are
results/crossing's): every aircraft held within five scans of entering coverage and for nine
tenths of its time, no false confirmed track, no track outliving its aircraft, the CT model per
hypothesis, an IMM per hypothesis; and both engines' leaf steps giving the same tracks and
decisions, states within 1e-6 m (the contract; measured: at most 4.4e-11 m on runs 0 to 4 with
the EKF, 4.0e-11 and 4.4e-11 m with IMMs of two and three models: the kernels' rounding against
filterpy's)."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.evaluation.picture import false_track_ids, truth_records
from radar_ekf.experiments.picture_compare import leaf_steps
from radar_ekf.filters.mht_tracker import track_picture_mht
from radar_ekf.scenario.picture_trackers import TrackerEntry
from radar_ekf.tracking.logic import CONFIRMED
from tests.unit.filters.test_gnn_tracker import IMM_CV_CT, IMM_THREE, crossing_runs, scored

RUNS = range(2)


def tracked(truth, batch, settings, r, engine="filterpy"):  # type: ignore[no-untyped-def]
    """Run r's tracks as (ids, statuses, states, sigmas, capped, past cap)."""
    steps = leaf_steps(engine, settings)
    return track_picture_mht(truth.t, batch.scans[r], batch.counts[r], batch.observer_used[r], settings, steps)


class _Tracks:
    """The tuple as the shared test helpers read it (test_gnn_tracker.scored)."""

    def __init__(self, tracks) -> None:  # type: ignore[no-untyped-def]
        self.track_id, self.status, self.state, self.sigma = tracks[:4]

    def confirmed_positions(self, observer):  # type: ignore[no-untyped-def]
        out = self.state[..., 3:] + observer[:, None, :]
        out[self.status != CONFIRMED] = np.nan
        return out


@pytest.fixture(scope="module")
def crossing():  # type: ignore[no-untyped-def]
    picture, truth, batch, settings = crossing_runs(RUNS, TrackerEntry(name="mht", association="mht"))
    runs = [_Tracks(tracked(truth, batch, settings, r)) for r in RUNS]
    return picture, truth, batch, settings, runs


def test_every_aircraft_is_held_soon_and_nearly_always_and_no_track_is_false(crossing) -> None:  # type: ignore[no-untyped-def]
    picture, truth, batch, _, runs = crossing
    for r, tracks in enumerate(runs):
        held, ids = scored(truth, batch, tracks, r)
        for name, record in zip(picture.target_names(), truth_records(truth.t, held, truth.seen), strict=True):
            assert record.time_to_first_track_s <= 5 * picture.radar.dt_s, (r, name)
            assert record.completeness >= 0.9, (r, name, record)
        assert false_track_ids(held, ids).size == 0, r


def test_no_track_outlives_its_aircraft(crossing) -> None:  # type: ignore[no-untyped-def]
    """pair-b leaves at 540 s beside pair-a (1 km away), passer at 450 s: from five scans later
    every confirmed track holds an aircraft in coverage (GOSPA's pairing, cutoff 2 km), and there
    are no more of them than aircraft (without the hypothesis that a target left, pair-b's track
    lived on by sharing pair-a's detections)."""
    picture, truth, batch, _, runs = crossing
    later = truth.t > 540.0 + 5 * picture.radar.dt_s
    alive = truth.seen[later].sum(axis=1)
    for r, tracks in enumerate(runs):
        held, ids = scored(truth, batch, tracks, r)
        for k in np.flatnonzero(later):
            confirmed = ids[k][ids[k] >= 0]
            assert set(confirmed.tolist()) <= set(held[k].tolist()), (r, k, confirmed, held[k])
        assert ((tracks.status[later] == CONFIRMED).sum(axis=1) <= alive).all(), r


def test_ct_hypotheses_track(crossing) -> None:  # type: ignore[no-untyped-def]
    _, truth, batch, _, _ = crossing
    _, _, _, turning = crossing_runs(RUNS, TrackerEntry(name="mht-ct", association="mht", motion="ct"))
    held, ids = scored(truth, batch, _Tracks(tracked(truth, batch, turning, 0)), 0)
    records = truth_records(truth.t, held, truth.seen)
    assert all(record.completeness >= 0.9 for record in records), records
    assert false_track_ids(held, ids).size == 0


def test_imm_hypotheses_track_the_turn(crossing) -> None:  # type: ignore[no-untyped-def]
    """An IMM of a CV and a CT model per hypothesis (the GNN-IMM's pair): every aircraft held for
    nine tenths of its time, no false track, and the turner swapped less than by the CV
    hypotheses on runs 0 and 1 (a regression of these seeds)."""
    picture, truth, batch, _, runs = crossing
    _, _, _, settings = crossing_runs(RUNS, TrackerEntry(name="mht-imm", association="mht", imm=IMM_CV_CT))
    turner = picture.target_names().index("turner")
    for r in RUNS:
        held, ids = scored(truth, batch, _Tracks(tracked(truth, batch, settings, r)), r)
        records = truth_records(truth.t, held, truth.seen)
        assert all(record.completeness >= 0.9 for record in records), (r, records)
        assert false_track_ids(held, ids).size == 0, r
        cv_held, _ = scored(truth, batch, runs[r], r)
        assert records[turner].swaps <= truth_records(truth.t, cv_held, truth.seen)[turner].swaps, r


def test_an_imm_of_one_model_per_hypothesis_is_its_ekf() -> None:
    """An IMM of one CV model per hypothesis mixes with weight 1.0 and spreads by exactly 0: the
    same hypotheses as the EKF's, states to 1e-6 m (floating point: the combined prior's NIS
    computed again for the implausibility check is the same quantity), in both engines."""
    one = {"models": [{"name": "cv", "sigma_w_mps2": 2.0}], "transition": [[1.0]], "initial_probabilities": [1.0]}
    _, truth, batch, plain = crossing_runs([0], TrackerEntry(name="m", association="mht"))
    _, _, _, single = crossing_runs([0], TrackerEntry(name="m1", association="mht", imm=one))
    for engine in ("filterpy", "fast"):
        ekf, imm = tracked(truth, batch, plain, 0, engine), tracked(truth, batch, single, 0, engine)
        np.testing.assert_array_equal(imm[0], ekf[0])
        np.testing.assert_array_equal(imm[1], ekf[1])
        np.testing.assert_allclose(imm[2], ekf[2], rtol=0.0, atol=1e-6)


@pytest.mark.parametrize("motion", ["cv", "ct", "imm", "imm3"])
def test_both_engines_make_the_same_hypotheses(crossing, motion: str) -> None:  # type: ignore[no-untyped-def]
    """The same ids, statuses and counts on runs 0 and 1, every written state within 1e-6 m (m/s):
    an EKF per hypothesis, CV or CT, or an IMM of two or three models."""
    _, truth, batch, _, _ = crossing
    imm = {"imm": IMM_CV_CT, "imm3": IMM_THREE}.get(motion)
    entry = (TrackerEntry(name="m", association="mht", imm=imm) if imm is not None else
             TrackerEntry(name="m", association="mht", motion=motion))  # fmt: skip
    _, _, _, settings = crossing_runs(RUNS, entry)
    for r in RUNS:
        reference = tracked(truth, batch, settings, r)
        fast = tracked(truth, batch, settings, r, "fast")
        np.testing.assert_array_equal(fast[0], reference[0])
        np.testing.assert_array_equal(fast[1], reference[1])
        assert fast[4:] == reference[4:]
        np.testing.assert_allclose(fast[2], reference[2], rtol=0.0, atol=1e-6)
        np.testing.assert_allclose(fast[3], reference[3], rtol=0.0, atol=1e-6)
