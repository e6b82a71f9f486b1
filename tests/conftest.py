"""Shared fixtures: the bundled scenarios and small scenario builders."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, settings

from radar_ekf.scenario.loading import scenario_from_data
from radar_ekf.scenario.schema import Scenario

# Hypothesis profiles: "ci" (the default) runs a bounded number of examples per property;
# `pytest --hypothesis-profile=medium` runs 500, `--hypothesis-profile=long` 3000 per property.
settings.register_profile("ci", max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("medium", max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci")

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
DATA = Path(__file__).resolve().parent / "data"


def bundled(name: str) -> dict[str, Any]:
    """The raw mapping of a bundled scenario file, e.g. ``bundled("s2")``."""
    with open(SCENARIOS / f"{name}.yaml", encoding="utf-8") as handle:
        data: dict[str, Any] = yaml.safe_load(handle)
    return data


def scenario_with(base: str, **changes: Any) -> Scenario:
    """A bundled scenario with dotted-path changes: ``scenario_with("s2", **{"radar.dt_s": 2})``."""
    data = copy.deepcopy(bundled(base))
    for dotted, value in changes.items():
        node = data
        *parents, last = dotted.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    return scenario_from_data(data, f"{base}.yaml (test)")


def straight_scenario(
    *,
    range_m: float = 20_000.0,
    bearing_deg: float = 30.0,
    course_deg: float = 250.0,
    speed_mps: float = 250.0,
    process_noise_mps2: float = 0.0,
    sigma_w_mps2: float = 0.5,
    duration_s: float = 300.0,
    alpha: float = 0.01,
    observer_speed_mps: float = 20.0,
    seed: int = 7,
) -> Scenario:
    """A manoeuvre-free scenario, the setting in which the filter should be consistent."""
    data = {
        "name": "straight",
        "duration_s": duration_s,
        "seed": seed,
        "target": {
            "initial_range_m": range_m,
            "initial_bearing_deg": bearing_deg,
            "initial_elevation_deg": 2.0,
            "course_deg": course_deg,
            "speed_mps": speed_mps,
            "process_noise_mps2": process_noise_mps2,
        },
        "observer": {"course_deg": 90.0, "speed_mps": observer_speed_mps},
        "radar": {"dt_s": 1.0, "sigma_range_m": 10.0, "sigma_bearing_deg": 0.33, "sigma_elevation_deg": 0.33},
        "filter": {"sigma_w_mps2": sigma_w_mps2},
        "detector": {"alpha": alpha},
    }
    return scenario_from_data(data, "straight (test)")


@pytest.fixture
def s2() -> Scenario:
    return scenario_from_data(bundled("s2"), "scenarios/s2.yaml")


@pytest.fixture
def s1() -> Scenario:
    return scenario_from_data(bundled("s1"), "scenarios/s1.yaml")
