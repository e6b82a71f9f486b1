"""The radar's scan times of a scenario: every ``dt`` from 0 to the duration, optionally moved
by a time jitter drawn from the scenario's seed alone (every run shares one schedule)."""

from __future__ import annotations

import numpy as np

from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.schema import Scenario


def sample_times(scenario: Scenario) -> FloatArray:
    """Measurement times ``0, dt, 2 dt, ...`` up to and including ``duration_s``."""
    dt = scenario.radar.dt_s
    # The tolerance keeps 800 s / 1 s at 801 samples despite floating-point division.
    count = int(np.floor(scenario.duration_s / dt + 1e-9)) + 1
    return np.arange(count, dtype=float) * dt


def scan_grid(scenario: Scenario) -> FloatArray:
    """The sample times (:func:`sample_times`) with the scenario's time jitter, if any: each
    (but the first) moved by a uniform draw in ``[-j, j]``, ``j = radar.time_jitter_s``, from
    the scenario's seed alone."""
    t = sample_times(scenario)
    jitter = scenario.radar.time_jitter_s
    if jitter == 0.0:
        return t
    rng = np.random.default_rng(np.random.SeedSequence([scenario.seed, JITTER_STREAM]))
    shifted = t + rng.uniform(-jitter, jitter, size=t.size)
    shifted[0] = t[0]
    return np.asarray(np.clip(shifted, 0.0, scenario.duration_s), dtype=float)


JITTER_STREAM = 0x6A17  # distinguishes the sampling schedule's stream from every run's streams
