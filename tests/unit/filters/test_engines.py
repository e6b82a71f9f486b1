"""The fast (numba) engine runs the reference (filterpy) algorithm: same states to floating
point, same detector decisions, same convergence times."""

from __future__ import annotations

import numpy as np
import pytest

from radar_ekf.experiments.filter_runs import scenario_filter
from radar_ekf.experiments.monte_carlo import setups_and_track, summarise_track
from radar_ekf.experiments.simulation import simulate, simulate_batch
from radar_ekf.experiments.single import ADAPTIVE, FIXED, run_single
from radar_ekf.scenario.schema import Scenario
from tests.conftest import scenario_with
from tests.unit.filters.engine_agreement import assert_engines_agree

SEEDS = 20


ASSUMED = {"filter.init": {"method": "assumed", "assumed_speed_mps": 350, "assumed_course_deg": 180,
                           "sigma_speed_mps": 100, "sigma_course_deg": 30}}  # fmt: skip
P0 = {"filter.p0_sigma": {"velocity_mps": [60, 60, 10], "position_m": [80, 80, 80]}}
GAPS = {"radar.p_detect": 0.85, "radar.time_jitter_s": 0.3, "observer.gps_sigma_m": 15.0,
        "filter.observer_sigma_m": 15.0}  # fmt: skip


# The fast tier keeps s2 and the missed-detection/jitter/GPS path; the other starts run in the
# full suite (each case is 20 reference-engine runs, ~1.3 s).
SLOW = pytest.mark.slow


@pytest.mark.parametrize(
    ("name", "changes"),
    [
        pytest.param("s1", {}, marks=SLOW),
        ("s2", {}),
        pytest.param("s2", ASSUMED, marks=SLOW),
        pytest.param("s2", P0, marks=SLOW),
        ("s2", GAPS),
    ],
    ids=["s1", "s2", "s2-assumed-start", "s2-p0-sigma", "s2-gaps-jitter-gps"],
)
@pytest.mark.parametrize("adapt", [True, False], ids=["adaptive_q", "fixed_q"])
def test_fast_engine_equals_filterpy(name: str, changes: dict, adapt: bool) -> None:
    """20 seeds: positions within 1e-6 m and velocities within 1e-8 m/s at every step (the
    engines differ only in floating-point order: hand-written loops and a cofactor inverse
    against numpy/LAPACK), flags, Q scales and convergence times identical; for the paper's
    scenarios, the assumed-velocity start, an explicit P0, and missed detections with jittered
    sample times and a GPS-noisy observer modelled in R."""
    scenario: Scenario = scenario_with(name, **changes)
    batch = simulate_batch(scenario, range(SEEDS))
    name = ADAPTIVE if adapt else FIXED
    tracks = {engine: setups_and_track(scenario, batch, name, engine)[1] for engine in ("filterpy", "fast")}
    resolved = scenario_filter(scenario, name)
    results = {engine: summarise_track(scenario, batch, resolved, track) for engine, track in tracks.items()}
    ref, fast = tracks["filterpy"], tracks["fast"]
    assert_engines_agree(fast, ref)
    assert ref.maneuver.any(), "the turn raises flags (acted on or not), so the decisions are exercised"
    for key, values in results["filterpy"].convergence.items():
        np.testing.assert_array_equal(results["fast"].convergence[key], values, err_msg=str(key))
    assert not results["fast"].diverged.any()


def test_batch_and_single_runs_agree(s2: Scenario) -> None:
    """Run i of a batch is run i on its own, whatever the batch holds (SeedSequence.spawn)."""
    batch = simulate_batch(s2, [3, 0, 7])
    np.testing.assert_array_equal(batch.run(1).z, simulate(s2, 0).z)
    np.testing.assert_array_equal(batch.run(2).z, simulate(s2, 7).z)
    single = run_single(s2, 0, engine="fast")
    reference = run_single(s2, 0)
    for name in (ADAPTIVE, FIXED):
        np.testing.assert_allclose(single.filters[name].track.x, reference.filters[name].track.x, atol=1e-6)
        times = [(r.phase, r.parameter, r.converged_at_s) for r in single.filters[name].convergence]
        assert times == [(r.phase, r.parameter, r.converged_at_s) for r in reference.filters[name].convergence]
