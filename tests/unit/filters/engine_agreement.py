"""What "the fast engine computes the reference algorithm" means for two batch tracks of the
same runs: the same samples estimated, positions within 1e-6 m and velocities within 1e-8 m/s
(the engines differ only in the order of floating-point operations), identical detector flags
and Q scales, NIS and NEES to 1e-7 and 1e-6 relative, run 0's covariances to 1e-6."""

from __future__ import annotations

import numpy as np

from radar_ekf.filters.base import BatchTrack


def assert_engines_agree(fast: BatchTrack, ref: BatchTrack, velocity_atol: float = 1e-8) -> None:
    assert np.array_equal(np.isnan(ref.x), np.isnan(fast.x))
    np.testing.assert_allclose(fast.x[..., 3:], ref.x[..., 3:], rtol=0, atol=1e-6, equal_nan=True)
    np.testing.assert_allclose(fast.x[..., :3], ref.x[..., :3], rtol=0, atol=velocity_atol, equal_nan=True)
    np.testing.assert_array_equal(fast.maneuver, ref.maneuver)
    np.testing.assert_array_equal(fast.q_scale, ref.q_scale)
    np.testing.assert_allclose(fast.nis, ref.nis, rtol=1e-7, equal_nan=True)
    np.testing.assert_allclose(fast.nees, ref.nees, rtol=1e-6, equal_nan=True)
    np.testing.assert_allclose(fast.P[0], ref.P[0], rtol=1e-6, atol=1e-9, equal_nan=True)
