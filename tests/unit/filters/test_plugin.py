"""The plugin runner (filters/plugin.py): a plugin that implements the built-in EKF
reproduces it, and a plugin that raises or returns bad numbers stops that run only."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from radar_ekf.experiments.simulation import simulate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.filters.base import FAILED_PLUGIN
from radar_ekf.filters.plugin import run_plugin_filter
from radar_ekf.filters.reference.ekf import run_filterpy_ekf
from radar_ekf.scenario.loading import load_scenario
from tests.conftest import ROOT, SCENARIOS

sys.path.insert(0, str(ROOT / "tests" / "data" / "plugin"))  # the test plugins, as a module
import cv_plugin


@pytest.fixture(scope="module")
def runs():  # type: ignore[no-untyped-def]
    scenario = load_scenario(SCENARIOS / "s2.yaml", ["radar.p_detect=0.9"])
    batch = simulate_batch(scenario, range(4))
    setups = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=False)
    return batch, setups


def test_a_plugin_of_the_fixed_q_ekf_reproduces_it(runs) -> None:  # type: ignore[no-untyped-def]
    """The same equations by another route (numpy's inverse of S, not filterpy's): floating
    point only, 1e-9 relative (and 1e-9 absolute for vz, near 0) on the states over 800 steps,
    with missed detections."""
    batch, setups = runs
    for i, setup in enumerate(setups):
        ref = run_filterpy_ekf(batch.t, batch.z[i], batch.observer_used[i], setup)
        mine = run_plugin_filter(batch.t, batch.z[i], batch.observer_used[i], setup, cv_plugin.make_cv, "cv", {})
        assert mine.failed_at == -1 and np.array_equal(mine.estimated, ref.estimated)
        np.testing.assert_allclose(mine.x, ref.x, rtol=1e-9, atol=1e-9, equal_nan=True)  # vz near 0
        np.testing.assert_allclose(mine.P, ref.P, rtol=1e-7, atol=1e-9, equal_nan=True)
        np.testing.assert_allclose(mine.nis, ref.nis, rtol=1e-7, equal_nan=True)
        assert not mine.maneuver.any()


@pytest.mark.parametrize("factory", [cv_plugin.make_flaky, cv_plugin.make_nan], ids=["raises", "returns NaN"])
def test_a_plugin_that_fails_stops_that_run_only(runs, factory) -> None:  # type: ignore[no-untyped-def]
    batch, setups = runs
    south = next(i for i, s in enumerate(setups) if s.x0[2] < 0)  # the runs the test plugins fail
    ok = next(i for i, s in enumerate(setups) if s.x0[2] >= 0)
    bad = run_plugin_filter(batch.t, batch.z[south], batch.observer_used[south], setups[south], factory, "f", {})
    assert bad.failed_reason == FAILED_PLUGIN and bad.failed_at > setups[south].start_index
    assert bad.estimated[: bad.failed_at].sum() > 40 and not bad.estimated[bad.failed_at :].any()
    good = run_plugin_filter(batch.t, batch.z[ok], batch.observer_used[ok], setups[ok], factory, "f", {})
    assert good.failed_at == -1


def test_a_factory_that_raises_or_a_wrong_shape_fails_the_run(runs) -> None:  # type: ignore[no-untyped-def]
    batch, setups = runs

    def broken(setup):  # type: ignore[no-untyped-def]
        raise ValueError("unknown params")

    track = run_plugin_filter(batch.t, batch.z[0], batch.observer_used[0], setups[0], broken, "f", {"x": 1})
    assert track.failed_reason == FAILED_PLUGIN and not track.estimated.any()

    class ThreeStates(cv_plugin.ConstantVelocityEKF):
        def update(self, z, R):  # type: ignore[no-untyped-def]
            x, P, nis = super().update(z, R)
            return x[:3], P, nis

    track = run_plugin_filter(batch.t, batch.z[0], batch.observer_used[0], setups[0], ThreeStates, "f", {})
    assert track.failed_reason == FAILED_PLUGIN and not track.estimated.any()


class _ScanRecorder:
    """A plugin filter that keeps its start and records the scans it is given."""

    def __init__(self, setup) -> None:  # type: ignore[no-untyped-def]
        self.x, self.P, self.scans = setup.x0, setup.P0, []

    def predict(self, dt, observer_shift) -> None:  # type: ignore[no-untyped-def]
        pass

    def update_scan(self, detections, R):  # type: ignore[no-untyped-def]
        self.scans.append(detections)
        return self.x, self.P, float("nan")

    def estimate(self):  # type: ignore[no-untyped-def]
        return self.x, self.P


def test_a_plugin_with_update_scan_is_given_each_scan_whole() -> None:
    """In clutter, update_scan gets the target's detection among the false alarms, every scan,
    in order of range (never first by construction); a NaN NIS is allowed there."""
    scenario = load_scenario(SCENARIOS / "s2-clutter.yaml", ["duration_s=60", "target.maneuvers=[]"])
    batch = simulate_batch(scenario, [0])
    setup = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=False)[0]
    made = []

    def factory(plugin_setup):  # type: ignore[no-untyped-def]
        made.append(_ScanRecorder(plugin_setup))
        return made[-1]

    assert batch.clutter is not None and batch.clutter_count is not None
    track = run_plugin_filter(batch.t, batch.z[0], batch.observer_used[0], setup, factory, "scan", {},
                              batch.clutter[0], batch.clutter_count[0])  # fmt: skip
    assert track.failed_at == -1
    scans = made[0].scans
    assert len(scans) == batch.t.size - setup.start_index - 1
    for k, scan in zip(range(setup.start_index + 1, batch.t.size), scans, strict=True):
        assert scan.shape == (int(batch.clutter_count[0, k]) + 1, 3)  # p_detect 1: the target is in every scan
        assert np.all(np.diff(scan[:, 0]) >= 0)
        assert any(np.array_equal(row, batch.z[0, k]) for row in scan)
    steps = range(setup.start_index + 1, batch.t.size)
    assert not all(np.array_equal(scan[0], batch.z[0, k]) for k, scan in zip(steps, scans, strict=True))
