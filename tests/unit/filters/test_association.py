"""The fast engine's association (nearest neighbour, PDA, on the CV and the CT model, and in
the CV-CT IMM: the IMM-PDAF and its nearest-neighbour twin; the nonparametric PDAF and
IMM-PDAF, lambda = m / V) computes
the reference's: on 20 seeds of scenario 2 in clutter through its turn, every held sample's
state within engine_agreement's tolerances, and identical decisions (detector flags, Q scales,
which samples got an update) at every sample."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.evaluation.track_loss import loss_steps, measurement_distances
from radar_ekf.experiments.filter_choice import resolved_filters
from radar_ekf.experiments.filter_runs import run_filter
from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.filters.base import PROBABILISTIC, AssociationSettings, BatchTrack
from radar_ekf.filters.reference.association import pda_weights
from radar_ekf.scenario.filter_entries import EkfFilter, ImmFilter
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.scenario.schema import radar_sigmas
from tests.conftest import SCENARIOS
from tests.unit.filters.engine_agreement import assert_engines_agree

SEEDS = range(20)


def held_part(track: BatchTrack, lost_at: np.ndarray) -> BatchTrack:
    """The track with every sample from its run's loss on set to NaN (decisions untouched)."""
    x, nis, nees = track.x.copy(), track.nis.copy(), track.nees.copy()
    P = track.P.copy()
    for n, k in enumerate(lost_at):
        if k >= 0:
            x[n, k:], nis[n, k:], nees[n, k:] = np.nan, np.nan, np.nan
            if n < P.shape[0]:
                P[n, k:] = np.nan
    return BatchTrack(x, P, nis, track.window_sum, track.maneuver, track.q_scale, nees, track.failed_at,
                      track.threshold, track.failed_reason)  # fmt: skip


@pytest.fixture(scope="module")
def clutter_runs():  # type: ignore[no-untyped-def]
    scenario = load_scenario(SCENARIOS / "s2-clutter.yaml", overrides=["duration_s=360"])  # the turn ends at 341.7 s
    assert scenario.filters is not None
    imm_pda = next(e for e in scenario.filters if e.name == "imm-pda")
    assert isinstance(imm_pda, ImmFilter) and imm_pda.association is not None
    wide = next(e for e in scenario.filters if e.name == "pda-wide")
    assert isinstance(wide, EkfFilter) and wide.association is not None

    def variant(entry, name, **association):  # type: ignore[no-untyped-def]
        assert entry.association is not None
        return entry.model_copy(update={"name": name, "association": entry.association.model_copy(update=association)})

    extra = [
        variant(imm_pda, "imm-nn", method="nn"),
        variant(wide, "pda-est", clutter_density="estimated"),
        variant(imm_pda, "imm-pda-est", clutter_density="estimated"),
    ]  # the nonparametric PDAF, m / V
    scenario = scenario.model_copy(update={"filters": [*scenario.filters, *extra]})
    return scenario, simulate_batch(scenario, SEEDS)


@pytest.mark.parametrize(
    "name", ["nn-chi2", "nn-wide", "pda-chi2", "pda-wide", "pda-ct", "imm-pda", "imm-nn", "pda-est", "imm-pda-est"]
)
def test_fast_association_equals_the_reference_in_clutter(clutter_runs, name: str) -> None:  # type: ignore[no-untyped-def]
    """A lost track (track_loss.py) is compared up to its loss: past it a CT track wanders among
    the false alarms, where differences of the last bit grow (the PDA weights are exponentials
    of d^2 in a gate grown to hundreds of sigmas): measured up to 4 m apart (1e-3 relative) by
    400 s, with the same decisions. Velocities are held to 1e-7 m/s rather than
    engine_agreement's 1e-8: a held CT track in clutter was measured 1.2e-8 m/s apart (run 10,
    sample 309, its estimate already 4 sigmas off); positions keep the 1e-6 m contract."""
    scenario, batch = clutter_runs
    resolved = next(r for r in resolved_filters(scenario) if r.name == name)
    _, fast, _ = run_filter(scenario, batch, resolved, "fast")
    _, ref, _ = run_filter(scenario, batch, resolved, "filterpy")
    assert batch.clutter_count is not None and batch.clutter_count.mean() > 20, "the scans hold false alarms"
    np.testing.assert_array_equal(fast.maneuver, ref.maneuver)
    np.testing.assert_array_equal(fast.q_scale, ref.q_scale)
    np.testing.assert_array_equal(np.isnan(fast.nis), np.isnan(ref.nis))  # the same scans updated
    np.testing.assert_array_equal(fast.failed_at, ref.failed_at)
    distance = measurement_distances(ref.x, batch.filter_truth, np.array(radar_sigmas(scenario.radar)))
    lost = loss_steps(distance, ref.failed_at, scenario.track_loss.sigmas, scenario.track_loss.scans)
    assert_engines_agree(held_part(fast, lost), held_part(ref, lost), velocity_atol=1e-7)


def test_pda_weights_sum_to_one_and_follow_the_formula() -> None:
    """beta_0 + sum beta_i = 1; beta_i over beta_j = N_i / N_j; beta_0 / beta_i and the scan's
    likelihood b as written (relative 1e-12: a few roundings of a few operations)."""
    association = AssociationSettings(PROBABILISTIC, 0.99, 0.9, 40.0)
    d2 = np.array([0.5, 3.0, 9.0])
    det_S = 2.5e-7
    beta_0, beta, total = pda_weights(d2, det_S, association)
    assert beta_0 + beta.sum() == pytest.approx(1.0, abs=1e-15)
    assert beta[0] / beta[1] == pytest.approx(np.exp(-0.5 * (0.5 - 3.0)), rel=1e-12)
    normal = np.exp(-0.5 * d2[0]) / ((2 * np.pi) ** 1.5 * np.sqrt(det_S))
    assert beta_0 / beta[0] == pytest.approx((1 - 0.9 * 0.99) * 40.0 / (0.9 * normal), rel=1e-12)
    normals = np.exp(-0.5 * d2) / ((2 * np.pi) ** 1.5 * np.sqrt(det_S))
    assert total == pytest.approx((1 - 0.9 * 0.99) * 40.0 + 0.9 * normals.sum(), rel=1e-12)
