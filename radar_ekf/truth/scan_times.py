"""The radar's scan times: every ``dt`` from 0 to the duration, optionally moved by a time
jitter drawn from the scenario's root seed alone (every run shares one schedule)."""

from __future__ import annotations

import numpy as np

from radar_ekf.geometry import FloatArray

JITTER_STREAM = 0x6A17  # distinguishes the sampling schedule's stream from every run's streams


def sample_times(duration_s: float, dt_s: float) -> FloatArray:
    """Measurement times ``0, dt, 2 dt, ...`` up to and including ``duration_s``."""
    # The tolerance keeps 800 s / 1 s at 801 samples despite floating-point division.
    count = int(np.floor(duration_s / dt_s + 1e-9)) + 1
    return np.arange(count, dtype=float) * dt_s


def scan_grid(duration_s: float, dt_s: float, jitter_s: float, root_seed: int) -> FloatArray:
    """The sample times (:func:`sample_times`) with a time jitter, if any: each (but the first)
    moved by a uniform draw in ``[-j, j]``, ``j = jitter_s`` (the radar's ``time_jitter_s``,
    below ``dt / 2`` so the order holds), from ``SeedSequence([root_seed, JITTER_STREAM])``."""
    t = sample_times(duration_s, dt_s)
    if jitter_s == 0.0:
        return t
    rng = np.random.default_rng(np.random.SeedSequence([root_seed, JITTER_STREAM]))
    shifted = t + rng.uniform(-jitter_s, jitter_s, size=t.size)
    shifted[0] = t[0]
    return np.asarray(np.clip(shifted, 0.0, duration_s), dtype=float)
