"""The reference engine's tracker of a picture (filters/reference/gnn_tracker.py) on the bundled
crossing.yaml: every aircraft held by a confirmed track within five scans of entering coverage
and for nine tenths of its time, no false confirmed track, and the tracks of aircraft that leave
deleted after K misses. These are fixed seeds (runs 0 to 3), a regression of the tracker's
behaviour, not a statistical claim: benchmarks/ will measure the rates over many runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from radar_ekf.evaluation.picture import false_track_ids, held_by, truth_records
from radar_ekf.experiments.picture_compare import tracker_settings
from radar_ekf.experiments.picture_simulation import checked_truth, simulate_picture
from radar_ekf.filters.gnn_settings import GnnTracker
from radar_ekf.filters.models import measurement_noise
from radar_ekf.filters.reference.gnn_tracker import track_picture
from radar_ekf.scenario.picture import load_picture
from radar_ekf.scenario.picture_trackers import TrackerEntry
from radar_ekf.stats import chi2_quantile
from radar_ekf.tracking.logic import CONFIRMED, HistoryLogic
from tests.conftest import SCENARIOS

CUTOFF = 2000.0  # m: a track farther than this from a truth holds none
IMM_CV_CT = {"models": [{"name": "cv", "sigma_w_mps2": 1.0}, {"name": "ct", "sigma_w_mps2": 1.0, "motion": "ct"}],
             "transition": [[0.95, 0.05], [0.05, 0.95]], "initial_probabilities": [0.8, 0.2]}  # fmt: skip
IMM_THREE = {  # CV, CT with omega estimated, and a high-noise CV
    "models": [{"name": "cv", "sigma_w_mps2": 1.0}, {"name": "ct", "sigma_w_mps2": 1.0, "motion": "ct"},
               {"name": "loud", "sigma_w_mps2": 20.0}],
    "transition": [[0.9, 0.05, 0.05], [0.05, 0.9, 0.05], [0.1, 0.1, 0.8]],
    "initial_probabilities": [0.6, 0.2, 0.2],
}  # fmt: skip


@pytest.fixture(scope="module")
def crossing():  # type: ignore[no-untyped-def]
    picture, truth, batch, settings = crossing_runs(range(4), TrackerEntry(name="gnn"))  # 3 of 4, 3 misses
    runs = [track_picture(truth.t, batch.scans[r], batch.counts[r], batch.observer_used[r], settings) for r in range(4)]
    return picture, truth, batch, runs


def scored(truth, batch, tracks, r):  # type: ignore[no-untyped-def]
    positions = tracks.confirmed_positions(batch.observer_used[r])
    ids = np.where(tracks.status == CONFIRMED, tracks.track_id, -1)
    truths = np.where(truth.seen[..., None], truth.target_position, np.nan)
    return held_by(truths, positions, ids, CUTOFF), ids


def test_every_aircraft_is_held_soon_and_nearly_always(crossing) -> None:  # type: ignore[no-untyped-def]
    picture, truth, batch, runs = crossing
    for r, tracks in enumerate(runs):
        held, _ = scored(truth, batch, tracks, r)
        for name, record in zip(picture.target_names(), truth_records(truth.t, held, truth.seen), strict=True):
            assert record.time_to_first_track_s <= 5 * picture.radar.dt_s, (r, name)
            assert record.completeness >= 0.9, (r, name, record)


def test_no_false_confirmed_track(crossing) -> None:  # type: ignore[no-untyped-def]
    _, truth, batch, runs = crossing
    for r, tracks in enumerate(runs):
        held, ids = scored(truth, batch, tracks, r)
        assert false_track_ids(held, ids).size == 0, r


def test_the_tracks_of_aircraft_that_leave_are_deleted(crossing) -> None:  # type: ignore[no-untyped-def]
    """passer leaves at 450 s: from three scans later (K = 3 misses) no track is near its end."""
    picture, truth, batch, runs = crossing
    n = picture.target_names().index("passer")
    last = truth.target_position[truth.alive[:, n], n][-1]
    later = truth.t > 450.0 + 3 * picture.radar.dt_s + 1e-9
    for r, tracks in enumerate(runs):
        positions = tracks.state[..., 3:] + batch.observer_used[r][:, None, :]
        near = np.linalg.norm(positions[later] - last, axis=-1) < 5 * CUTOFF
        assert not near.any(), r


def test_one_straight_target_is_one_track() -> None:
    """No clutter, every scan detected: one track, confirmed at its third scan (3 of 4, the two
    that started it counting), never swapped."""
    picture = load_picture(SCENARIOS / "crossing.yaml")
    only = picture.model_copy(update={
        "targets": picture.targets[:1],
        "radar": picture.radar.model_copy(update={"clutter": None, "p_detect": 1.0}),
    })  # fmt: skip
    truth = checked_truth(only, "one")
    batch = simulate_picture(only, truth, [0])
    settings = GnnTracker(2.0, measurement_noise(50.0, math.radians(0.1), math.radians(0.3)),
                          chi2_quantile(0.999, 3), 0.99, 1e-9, HistoryLogic(3, 4, 3), 400.0)  # fmt: skip
    tracks = track_picture(truth.t, batch.scans[0], batch.counts[0], batch.observer_used[0], settings)
    assert np.unique(tracks.track_id[tracks.track_id >= 0]).tolist() == [0]
    assert tracks.status[:, 0].tolist()[:3] == [-1, 0, 1] and (tracks.status[2:, 0] == CONFIRMED).all()


def crossing_runs(runs, entry: TrackerEntry):  # type: ignore[no-untyped-def]
    """crossing.yaml, its truth, the scans of ``runs`` and the settings ``entry`` is given."""
    picture = load_picture(SCENARIOS / "crossing.yaml")
    truth = checked_truth(picture, "crossing.yaml")
    return picture, truth, simulate_picture(picture, truth, runs), tracker_settings(picture.radar, entry)


def both_engines(truth, batch, settings, r):  # type: ignore[no-untyped-def]
    """Run r through both engines, which must give the same tracks, statuses and cap counts."""
    from radar_ekf.filters.fast.gnn_tracker import track_picture_fast

    args = (truth.t, batch.scans[r], batch.counts[r], batch.observer_used[r], settings)
    reference, fast = track_picture(*args), track_picture_fast(*args)
    np.testing.assert_array_equal(fast[0], reference.track_id)
    np.testing.assert_array_equal(fast[1], reference.status)
    np.testing.assert_allclose(fast[3], reference.sigma, rtol=1e-9, atol=0)  # floating point, as the states
    assert fast[4] == reference.capped
    return reference, fast


@pytest.mark.slow
@pytest.mark.parametrize(
    "entry",
    [
        TrackerEntry(name="gnn"),
        TrackerEntry(name="score-chi2", logic="score", q_policy="chi2_window"),
        TrackerEntry(name="ct", motion="ct"),
        TrackerEntry(name="imm", imm=IMM_CV_CT),
        TrackerEntry(name="jpda", association="jpda"),
        TrackerEntry(name="imm-jpda", association="jpda", imm=IMM_CV_CT),
    ],
    ids=["m-of-n", "score-and-q-policy", "ct", "imm-cv-ct", "jpda", "imm-jpda"],
)
def test_the_fast_engine_makes_the_same_decisions(entry: TrackerEntry) -> None:
    """20 seeds of crossing.yaml through both engines, with M of N and a fixed Q, with the
    track score and each track's chi-square Q policy, with a CT EKF per track and with a CV-CT
    IMM per track, with JPDA and with the IMM-JPDA: the same tracks (ids), statuses and slots at
    every scan, and states within 1e-6 m and 1e-7 m/s (floating point: filterpy's LAPACK
    products against the kernel's loops; measured 4e-11, 7e-11, 1.1e-10, 1.5e-10, 4.7e-11 and
    1.8e-10 m)."""
    _, truth, batch, settings = crossing_runs(range(20), entry)
    for r in range(20):
        reference, (_, _, state, _, _, _) = both_engines(truth, batch, settings, r)
        np.testing.assert_allclose(state[..., 3:], reference.state[..., 3:], rtol=0, atol=1e-6)
        np.testing.assert_allclose(state[..., :3], reference.state[..., :3], rtol=0, atol=1e-7)


@pytest.mark.parametrize(
    ("logic", "max_tracks"), [(HistoryLogic(3, 3, 2), 200), (HistoryLogic(3, 4, 3), 3)], ids=["3-of-3", "capped"]
)
def test_the_engines_agree_on_an_exacting_logic_and_on_a_cap(logic: HistoryLogic, max_tracks: int) -> None:
    """Fast tier: two seeds, M = N (one miss deletes a tentative track) and a cap of 3 live
    tracks (most pairs start none), the same tracks, statuses and cap counts in both engines."""
    entry = TrackerEntry(name="gnn", confirm={"hits": logic.confirm_hits, "scans": logic.confirm_scans},
                         delete_misses=logic.delete_misses, max_tracks=max_tracks)  # fmt: skip
    _, truth, batch, settings = crossing_runs([5, 6], entry)
    for r in range(2):
        reference, (_, _, state, _, capped, _) = both_engines(truth, batch, settings, r)
        assert (capped > 0) == (max_tracks == 3)
        np.testing.assert_allclose(state, reference.state, rtol=0, atol=1e-6)  # floating point, as above


def test_scans_without_a_detection_start_nothing_in_either_engine() -> None:
    from radar_ekf.filters.fast.gnn_tracker import track_picture_fast

    t = np.arange(10) * 4.0
    settings = GnnTracker(2.0, np.diag([2500.0, 3e-6, 3e-5]), 16.27, 0.9, 1e-6, HistoryLogic(), 400.0)
    args = (t, np.full((10, 0, 3), np.nan), np.zeros(10, dtype=np.int64), np.zeros((10, 3)), settings)
    assert track_picture(*args).track_id.shape == (10, 0)
    assert track_picture_fast(*args)[0].shape == (10, 0)


@pytest.mark.parametrize(
    "entry",
    [
        TrackerEntry(name="score", logic="score"),
        TrackerEntry(name="small-sigma", delete_sigma_m=400.0),  # deletes tracks as they coast through misses
        TrackerEntry(name="chi2", q_policy="chi2_window"),  # each track's Q raised by its own detector
        TrackerEntry(name="fading", q_policy="fading_memory", logic="score"),
        TrackerEntry(name="ct", motion="ct"),  # each track a coordinated-turn EKF, omega in its state
        TrackerEntry(name="imm3", imm=IMM_THREE, logic="score"),  # each track an IMM of three models
        TrackerEntry(name="jpda-ct", association="jpda", motion="ct", logic="score", q_policy="chi2_window"),
        TrackerEntry(name="jpda-one", association="jpda", max_joint_events=1),  # every cluster past the cap
        TrackerEntry(name="imm3-jpda", association="jpda", imm=IMM_THREE, logic="score"),  # the IMM-JPDA
        TrackerEntry(name="imm-jpda-one", association="jpda", imm=IMM_CV_CT, max_joint_events=1),
    ],
    ids=["score", "delete-sigma", "chi2-window", "fading-score", "ct", "imm3-score", "jpda-ct-score", "jpda-capped",
         "imm3-jpda-score", "imm-jpda-capped"],
)
def test_the_engines_agree_on_the_score_logic_and_the_sigma_deletion(entry: TrackerEntry) -> None:
    """Fast tier: two seeds with the track score's sequential test, with the M-of-N logic and
    a position sigma of 400 m past which a track is deleted, with each track's Q raised by
    its own chi-square window or fading-memory detector, with an IMM of three models per
    track, with JPDA (a CT EKF per track, the score and a chi-square Q policy), with JPDA
    whose every cluster passes its cap of one joint event (each given the marginals of its 100
    most probable, ranked by Murty's algorithm over scipy's assignment and the fast engine's),
    and with the IMM-JPDA (three models and the score; two models, capped): the same tracks,
    statuses and states in both engines (floating point, as above), and the same count of
    track-scans past the cap."""
    _, truth, batch, settings = crossing_runs([7, 8], entry)
    for r in range(2):
        reference, (_, _, state, _, _, approximated) = both_engines(truth, batch, settings, r)
        assert approximated == reference.approximated and (approximated > 0) == (entry.max_joint_events == 1)
        np.testing.assert_allclose(state, reference.state, rtol=0, atol=1e-6)


def test_the_sigma_bound_deletes_tracks_the_logic_would_keep() -> None:
    """The same run with and without a 400 m bound on sqrt(trace P_pos): the bound deletes
    tracks M of N kept, so more are started (at 60 km a held track's sigma is 150 to 500 m,
    its bearing and elevation noise across the beam; measured on this run), and every
    confirmed track is within the bound at every scan (a new track is checked from its next
    scan on)."""
    _, truth, batch, plain = crossing_runs([0], TrackerEntry(name="gnn"))
    bounded = tracker_settings(load_picture(SCENARIOS / "crossing.yaml").radar,
                               TrackerEntry(name="gnn", delete_sigma_m=400.0))  # fmt: skip
    args = (truth.t, batch.scans[0], batch.counts[0], batch.observer_used[0])
    kept, cut = track_picture(*args, plain), track_picture(*args, bounded)
    ended = lambda tracks: {int(i) for i in np.unique(tracks.track_id[-1]) if i >= 0}  # noqa: E731
    assert np.unique(cut.track_id[cut.track_id >= 0]).size > np.unique(kept.track_id[kept.track_id >= 0]).size
    sigma = np.sqrt((cut.sigma[..., 3:] ** 2).sum(axis=-1))
    assert (sigma[cut.status == CONFIRMED] <= 400.0).all()
    assert ended(kept)  # both runs end with live tracks: the bound did not empty the picture
    assert ended(cut)


def test_the_score_logic_holds_every_aircraft_without_false_tracks() -> None:
    """The track score in place of M of N, on runs 0 to 3: every aircraft held for nine tenths
    of its time, no false confirmed track (a regression, as the M-of-N tracker's above). How
    soon each logic confirms is a rate, measured in benchmarks/picture_tracking.py: the score
    needs a third detection soon after the two that start a track (a miss in between costs it
    ln(1 - P_D)), so on run 3 east-1's first detections (hit, miss, hit, hit, hit, miss, miss)
    confirm it at 28 s."""
    picture, truth, batch, settings = crossing_runs(range(4), TrackerEntry(name="score", logic="score"))
    for r in range(4):
        tracks = track_picture(truth.t, batch.scans[r], batch.counts[r], batch.observer_used[r], settings)
        held, ids = scored(truth, batch, tracks, r)
        assert false_track_ids(held, ids).size == 0, r
        for name, record in zip(picture.target_names(), truth_records(truth.t, held, truth.seen), strict=True):
            assert record.completeness >= 0.9, (r, name, record)


def test_a_tracks_q_policy_acts_only_through_its_factor() -> None:
    """Each track's chi-square window raises its Q by q_factor while it declares a manoeuvre:
    with q_factor 10 run 0's tracks differ from the fixed-Q ones (the detector fired), with
    q_factor 1 they are the fixed-Q tracks exactly, in both engines."""
    from radar_ekf.filters.fast.gnn_tracker import track_picture_fast

    picture, truth, batch, fixed = crossing_runs([0], TrackerEntry(name="fixed"))
    args = (truth.t, batch.scans[0], batch.counts[0], batch.observer_used[0])
    raised = tracker_settings(picture.radar, TrackerEntry(name="chi2", q_policy="chi2_window"))
    neutral = tracker_settings(picture.radar, TrackerEntry(name="one", q_policy="chi2_window", q_factor=1.0))
    for engine in (lambda *a: track_picture(*a).state, lambda *a: track_picture_fast(*a)[2]):
        base = engine(*args, fixed)
        np.testing.assert_array_equal(engine(*args, neutral), base)
        changed = engine(*args, raised)
        assert changed.shape != base.shape or not np.array_equal(changed, base, equal_nan=True)


def test_an_imm_of_one_model_is_its_ekf_exactly() -> None:
    """An IMM of one CV model per track mixes with weight 1.0 and spreads by exactly 0, so its
    tracks are the CV EKF tracker's bit for bit, in both engines; an IMM of two differs."""
    from radar_ekf.filters.fast.gnn_tracker import track_picture_fast

    one = {"models": [{"name": "cv", "sigma_w_mps2": 2.0}], "transition": [[1.0]], "initial_probabilities": [1.0]}
    picture, truth, batch, plain = crossing_runs([0], TrackerEntry(name="gnn"))  # sigma_w 2 m/s^2
    args = (truth.t, batch.scans[0], batch.counts[0], batch.observer_used[0])
    single = tracker_settings(picture.radar, TrackerEntry(name="imm1", imm=one))
    two = tracker_settings(picture.radar, TrackerEntry(name="imm", imm=IMM_CV_CT))
    for engine in (lambda *a: track_picture(*a).state, lambda *a: track_picture_fast(*a)[2]):
        base = engine(*args, plain)
        np.testing.assert_array_equal(engine(*args, single), base)
        mixed = engine(*args, two)
        assert mixed.shape != base.shape or not np.array_equal(mixed, base, equal_nan=True)


def test_an_imm_jpda_of_one_model_is_the_ekf_jpda() -> None:
    """The IMM-JPDA of one CV model per track: its mixture of one is the EKF's likelihood and
    its one model's weights are JPDA's, so its tracks are the EKF JPDA's (the same ids and
    statuses at every scan, states to 1e-6 m: floating point, the likelihood summed in another
    order), in both engines; the IMM-JPDA of two models differs."""
    from radar_ekf.filters.fast.gnn_tracker import track_picture_fast

    one = {"models": [{"name": "cv", "sigma_w_mps2": 2.0}], "transition": [[1.0]], "initial_probabilities": [1.0]}
    picture, truth, batch, plain = crossing_runs([0], TrackerEntry(name="jpda", association="jpda"))
    args = (truth.t, batch.scans[0], batch.counts[0], batch.observer_used[0])
    single = tracker_settings(picture.radar, TrackerEntry(name="imm1", association="jpda", imm=one))
    two = tracker_settings(picture.radar, TrackerEntry(name="imm", association="jpda", imm=IMM_CV_CT))
    reference = lambda *a: (lambda t: (t.track_id, t.status, t.state))(track_picture(*a))  # noqa: E731
    for engine in (reference, lambda *a: track_picture_fast(*a)[:3]):
        ids, status, state = engine(*args, plain)
        same_ids, same_status, same_state = engine(*args, single)
        np.testing.assert_array_equal(same_ids, ids)
        np.testing.assert_array_equal(same_status, status)
        np.testing.assert_allclose(same_state, state, rtol=0, atol=1e-6)
        mixed = engine(*args, two)[2]
        assert mixed.shape != state.shape or not np.allclose(mixed, state, equal_nan=True)
