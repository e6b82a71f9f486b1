"""The coordinated-turn filters: the EKF on the CT model and the IMM of CV and CT models, on
both engines (they must agree as every filter's engines do), and what the CT plumbing must
reduce to when the turn rate is pinned at zero."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from radar_ekf.evaluation.metrics import nees
from radar_ekf.experiments.filter_choice import resolve_filter
from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.filters.base import BatchTrack, ImmSettings, TurnModel, augment_state
from radar_ekf.filters.fast.ekf import run_fast_ekf
from radar_ekf.filters.fast.imm import run_fast_imm
from radar_ekf.filters.models import DIM_X
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.filters.reference.imm import run_filterpy_imm
from radar_ekf.scenario.filter_entries import EkfFilter, ImmFilter, ImmModel
from radar_ekf.scenario.loading import load_scenario
from tests.conftest import SCENARIOS
from tests.unit.filters.engine_agreement import assert_engines_agree

# The CT model of scenarios/s2-compare.yaml's ekf-ct and imm-cv-ct.
CT = TurnModel(turn_rate_noise=math.radians(0.3), initial_turn_rate_sigma=math.radians(3.0))
CV_CT = ImmSettings(
    sigma_w=(0.1, 5.0),
    transition=((0.99, 0.01), (0.05, 0.95)),
    initial_probability=(0.9, 0.1),
    turns=(None, CT),
)
GAPS = ["observer.gps_sigma_m=5", "filter.observer_sigma_m=5", "radar.p_detect=0.9", "radar.time_jitter_s=0.1"]


def batch_and_setups(overrides: list[str], runs: range, sigma_w: float, turn: TurnModel | None):  # type: ignore[no-untyped-def]
    scenario = load_scenario(SCENARIOS / "s2.yaml", overrides)
    batch = simulate_batch(scenario, runs)
    setups = filter_setups(
        scenario, batch.t, batch.z, batch.observer_used, adapt=True, sigma_w=sigma_w, turn=turn
    )  # fmt: skip
    return batch, setups


def reference_batch(batch, tracks) -> BatchTrack:  # type: ignore[no-untyped-def]
    return BatchTrack.stack(tracks, [nees(tr.x - batch.filter_truth[i], tr.P) for i, tr in enumerate(tracks)])


def imm_engines_agree(batch, setups, imm: ImmSettings) -> BatchTrack:  # type: ignore[no-untyped-def]
    """The fast IMM against the reference on every run: no failure, the engine-agreement
    tolerances, mode probabilities to 1e-9; returns the fast track."""
    fast = run_fast_imm(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, imm, len(setups))
    tracks = [run_filterpy_imm(batch.t, batch.z[i], batch.observer_used[i], s, imm) for i, s in enumerate(setups)]
    ref = reference_batch(batch, tracks)
    assert (fast.failed_at == -1).all() and np.array_equal(fast.failed_at, ref.failed_at)
    assert_engines_agree(fast, ref)
    assert fast.mode_probability is not None and ref.mode_probability is not None
    np.testing.assert_allclose(fast.mode_probability, ref.mode_probability, rtol=0, atol=1e-9, equal_nan=True)
    return fast


@pytest.mark.parametrize(
    ("overrides", "runs", "adapt"),
    [
        ([], range(4), True),
        ([], range(4), False),
        pytest.param(GAPS, range(4, 12), True, marks=pytest.mark.slow),
    ],
)
def test_fast_ct_ekf_equals_filterpy(overrides: list[str], runs: range, adapt: bool) -> None:
    batch, setups = batch_and_setups(overrides, runs, 5.0, CT)
    if not adapt:
        setups = [dataclasses.replace(s, detector=dataclasses.replace(s.detector, adapt=False)) for s in setups]
    fast = run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth, setups, len(setups))
    ref = reference_batch(
        batch, [run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], s) for i, s in enumerate(setups)]
    )
    assert (fast.failed_at == -1).all() and np.array_equal(fast.failed_at, ref.failed_at)
    assert fast.maneuver.any()  # the turn is flagged: the Q policy acts in these runs
    assert_engines_agree(fast, ref)


@pytest.mark.parametrize(
    ("overrides", "runs"), [([], range(3)), pytest.param(GAPS, range(3, 9), marks=pytest.mark.slow)]
)
def test_fast_cv_ct_imm_equals_the_reference(overrides: list[str], runs: range) -> None:
    batch, setups = batch_and_setups(overrides, runs, 0.1, None)
    fast = imm_engines_agree(batch, setups, CV_CT)
    assert fast.mode_probability is not None
    # The CT model is the manoeuvre model: it takes over in the turn (300-341.7 s) and hands
    # back after it.
    t = batch.t
    turn = (t > 310) & (t < 340)
    quiet = (t > 150) & (t < 290)
    assert fast.mode_probability[:, turn, 1].mean() > 0.5 > fast.mode_probability[:, quiet, 1].mean()


def test_fast_imm_of_two_ct_models_and_a_noisier_cv_one_equals_the_reference() -> None:
    """Three models, two of them CT with different turn-rate noise, and the CV model the noisiest
    (the flag is still the highest-noise CT model's, :attr:`ImmSettings.high_model`)."""
    slow_turn = TurnModel(turn_rate_noise=math.radians(0.1), initial_turn_rate_sigma=math.radians(1.0))
    imm = ImmSettings(
        sigma_w=(8.0, 2.0, 5.0),
        transition=((0.9, 0.05, 0.05), (0.05, 0.9, 0.05), (0.05, 0.05, 0.9)),
        initial_probability=(0.6, 0.2, 0.2),
        turns=(None, slow_turn, CT),
    )
    assert imm.state_dim == 7 and imm.high_model == 2
    batch, setups = batch_and_setups(["radar.p_detect=0.9"], range(2), 0.1, None)
    imm_engines_agree(batch, setups, imm)


def test_ct_ekf_with_the_turn_rate_pinned_at_zero_is_the_cv_ekf() -> None:
    """omega starting at 0 with a standard deviation of 1e-13 rad/s and no turn-rate noise stays
    within rounding of 0: the CT prediction is then Phi x (A = dt, B = 0 from the series) and the
    7-state algebra adds zeros to the CV model's, on both engines. Floating point: 1e-9 relative
    covers the different summation orders of a 7x7 and a 6x6 product and omega's residue."""
    pinned = TurnModel(turn_rate_noise=0.0, initial_turn_rate_sigma=1e-13)
    batch, cv_setups = batch_and_setups([], range(2), 0.1, None)
    ct_setups = [dataclasses.replace(s, turn=pinned) for s in cv_setups]
    cv = run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth, cv_setups, 2)
    ct = run_fast_ekf(batch.t, batch.z, batch.observer_used, batch.filter_truth, ct_setups, 2)
    np.testing.assert_allclose(ct.x, cv.x, rtol=1e-9, equal_nan=True)
    np.testing.assert_allclose(ct.P, cv.P, rtol=1e-7, atol=1e-9, equal_nan=True)
    np.testing.assert_array_equal(ct.maneuver, cv.maneuver)
    for i in range(2):
        cv_ref = run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], cv_setups[i])
        ct_ref = run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], ct_setups[i])
        np.testing.assert_allclose(ct_ref.x, cv_ref.x, rtol=1e-9, equal_nan=True)
        np.testing.assert_array_equal(ct_ref.maneuver, cv_ref.maneuver)


def test_augmenting_a_cv_estimate_adds_omega_zero() -> None:
    x, P = np.arange(6.0), np.diag(np.arange(1.0, 7.0))
    x7, P7 = augment_state(x, P, 0.25)
    assert x7.shape == (7,) and P7.shape == (7, 7)
    assert np.array_equal(x7[:DIM_X], x) and x7[6] == 0.0
    assert np.array_equal(P7[:DIM_X, :DIM_X], P) and P7[6, 6] == 0.25 and not P7[6, :6].any()
    assert CV_CT.state_dim == 7 and CV_CT.high_model == 1
    assert ImmSettings((0.1, 10.0), ((0.9, 0.1), (0.1, 0.9)), (0.5, 0.5)).state_dim == 6


def test_ct_entries_resolve_with_their_defaults_in_radians() -> None:
    scenario = load_scenario(SCENARIOS / "s2-compare.yaml")
    ekf = resolve_filter(scenario, EkfFilter(name="x", kind="ekf", motion="ct"))
    assert ekf.turn == TurnModel(math.radians(0.3), math.radians(3.0), 60.0, math.radians(6.0))
    described = "CT sigma_w 0.1 m/s^2, sigma_omega 0.3 deg/s^2, omega0 sigma 3 deg/s, tau 60 s, |omega| <= 6 deg/s"
    assert described in ekf.describe()
    cv = resolve_filter(scenario, EkfFilter(name="y", kind="ekf"))
    assert cv.turn is None
    imm = resolve_filter(
        scenario,
        ImmFilter(
            name="z", kind="imm",
            models=[ImmModel(name="cv", sigma_w_mps2=0.1), ImmModel(name="ct", sigma_w_mps2=5, motion="ct")],
            transition=[[0.99, 0.01], [0.05, 0.95]], initial_probabilities=[0.9, 0.1],
        ),
    )  # fmt: skip
    assert imm.imm is not None
    assert imm.imm.turns == (None, TurnModel(math.radians(0.3), math.radians(3.0), 60.0, math.radians(6.0)))
    assert imm.imm.high_model == 1
