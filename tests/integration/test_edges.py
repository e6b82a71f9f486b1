"""Edges of the geometry and of the parameters: the filter must stay consistent there, with
no false alarms. Each case is a manoeuvre-free track whose truth carries the filter's own
process noise, so a correct filter is consistent; 30 Monte Carlo runs each (fast engine)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from radar_ekf.evaluation.metrics import mean_chi2_band
from radar_ekf.experiments.monte_carlo import run_monte_carlo, setups_and_track
from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.experiments.single import FIXED
from radar_ekf.scenario.loading import scenario_from_data

RUNS = 30
ALPHA = 1e-7  # with 30 runs x a few hundred decisions, a consistent filter flags with odds < 1e-3


def edge(
    name: str,
    *,
    range_m: float,
    bearing: float = 30.0,
    elevation: float = 2.0,
    course: float = 250.0,
    speed: float = 250.0,
    dt: float = 1.0,
    duration: float = 300.0,
    sigma_range: float = 10.0,
    sigma_angle: float = 0.33,
    sigma_w: float = 0.5,
    observer_speed: float = 0.0,
) -> dict[str, Any]:
    return {
        "name": name, "duration_s": duration, "seed": 17,
        "target": {"initial_range_m": range_m, "initial_bearing_deg": bearing, "initial_elevation_deg": elevation,
                   "course_deg": course, "speed_mps": speed, "process_noise_mps2": sigma_w},
        "observer": {"speed_mps": observer_speed, "course_deg": 90.0},
        "radar": {"dt_s": dt, "sigma_range_m": sigma_range, "sigma_bearing_deg": sigma_angle,
                  "sigma_elevation_deg": sigma_angle},
        "filter": {"sigma_w_mps2": sigma_w},
        "detector": {"enabled": False, "alpha": ALPHA},
    }  # fmt: skip


CASES = [
    # Due south, flying away: the measured bearing wraps between +180 and -180 at most samples.
    edge("south-wrapping", range_m=5000, bearing=180.0, course=180.0, speed=50.0, duration=100.0, sigma_w=0.02),
    # Nearly overhead: 80 deg elevation, slow, so it stays high.
    edge("overhead-80deg", range_m=5000, elevation=80.0, speed=20.0, course=90.0, sigma_w=0.2),
    # 100 m away, slow.
    edge("short-100m", range_m=100.0, speed=2.0, course=0.0, bearing=0.0, duration=60.0, sigma_w=0.05),
    # 200 km away.
    edge("long-200km", range_m=200_000.0, speed=250.0, course=0.0, bearing=90.0),
    # Tiny sigmas: 1 cm and 0.0001 deg.
    edge("tiny-sigmas", range_m=5000, sigma_range=0.01, sigma_angle=1e-4, sigma_w=0.01),
    # Huge sigmas: 1 km and 3 deg, at 50 km.
    edge("huge-sigmas", range_m=50_000, sigma_range=1000.0, sigma_angle=3.0, sigma_w=0.5, duration=600.0),
    # dt = 0.01 s (2000 samples) and dt = 10 s.
    edge("dt-0.01s", range_m=5000, dt=0.01, duration=20.0, sigma_w=2.0),
    edge("dt-10s", range_m=30_000, dt=10.0, duration=3000.0, speed=150.0),
]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_edge_case_stays_consistent_without_false_alarms(case: dict[str, Any]) -> None:
    """Pooled NIS over all runs and steps after the first 10 estimates inside its two-sided
    99.9 % band (independent samples: 3 N degrees of freedom); ANEES at the last step inside
    its 99.9 % band for 30 runs; no detector flag at alpha = 1e-7; no run diverged."""
    scenario = scenario_from_data(case, f"{case['name']} (test)")
    batch = run_monte_carlo(scenario, RUNS, "fast").filters[FIXED]
    assert not batch.diverged.any()
    simulated = simulate_batch(scenario, range(RUNS))
    _, track = setups_and_track(scenario, simulated, FIXED, "fast")
    started = np.isfinite(track.nis)
    later = started & (np.cumsum(started, axis=1) > 10)
    nis = track.nis[later]
    low, high = mean_chi2_band(3, nis.size, 0.999)
    assert low <= nis.mean() <= high, f"mean NIS {nis.mean():.3f} outside [{low:.3f}, {high:.3f}]"
    low, high = mean_chi2_band(6, RUNS, 0.999)
    final = float(batch.steps["anees"][-1])
    assert low <= final <= high, f"final ANEES {final:.3f} outside [{low:.3f}, {high:.3f}]"
    assert not track.maneuver.any(), "a false alarm at alpha = 1e-7"
    if case["name"] == "south-wrapping":
        z = simulated.z[0, :, 1]
        assert np.sum(np.abs(np.diff(np.sign(z))) > 0) > 20, "the bearing really wraps, many times"


@pytest.mark.parametrize(
    ("elevation", "needle"), [(0.0, "does not pass through the observer"), (60.0, "does not pass directly over")]
)
def test_geometry_the_model_cannot_serve_is_refused(elevation: float, needle: str, tmp_path: Any) -> None:
    """A target flying through the observer (range 0), or right over it (horizontal range 0 at
    the sample t = 5 s; 60 deg elevation puts it 500 m out horizontally at 100 m/s): the bearing
    is undefined there and H divides by zero. One line, exit 2, nothing run."""
    import yaml
    from click.testing import CliRunner

    from radar_ekf.cli import main

    case = edge("through", range_m=1000.0, bearing=0.0, elevation=elevation, course=180.0, speed=100.0)
    path = tmp_path / "through.yaml"
    path.write_text(yaml.safe_dump(case), encoding="utf-8")
    for command in (["validate", str(path)], ["run", str(path), "--out", str(tmp_path / "out")]):
        result = CliRunner().invoke(main, command)
        assert result.exit_code == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: {path}: target: expected a track that {needle}")
    assert not (tmp_path / "out").exists()
