"""Filters from other packages (plugins): what a plugin's factory receives, what its filter
object must do per step, and the loop that runs it on one run (docs/plugins.md).

A plugin is a factory ``make(setup: PluginSetup) -> filter``. The filter keeps its own state;
radar-ekf calls, for each sample after ``setup.t0``:

- ``predict(dt, observer_shift)``: ``dt`` seconds since the previous sample and the observer's
  displacement ``o(k) - o(k-1)`` (m, east-north-up; the state's position is relative to the
  observer, so it moves by ``-observer_shift``);
- then, when the sample is a detection, ``update(z, R) -> (x, P, nis)``: ``z = [range m,
  bearing rad, elevation rad]`` (bearing from north clockwise, elevation above the horizontal
  plane), ``R`` its 3 x 3 covariance; ``x`` the six MODEL.md states ``[vx, vy, vz, Rx, Ry, Rz]``,
  ``P`` their 6 x 6 covariance and ``nis`` the normalised innovation squared;
- or, after a missed detection, ``estimate() -> (x, P)``.

In a scenario with clutter (``radar.clutter``, docs/clutter.md), a filter object that has
``update_scan(detections, R) -> (x, P, nis)`` is given every scan whole instead: ``detections``
(m, 3), m >= 0, the target's detection among the false alarms in order of range (which one is
the target's is never said), and ``nis`` may be NaN (nothing in its gate). A filter object
without it is given the target's own detection through ``update``, as a built-in filter without
an association is.

A factory or a call that raises, or returns a wrong shape or a non-finite number, stops that
run only: it is recorded as failed (``FAILED_PLUGIN``) from that sample on, like a built-in
filter that diverges; the other runs and filters go on.
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.filters.base import FAILED_PLUGIN, FilterSetup, FilterTrack, empty_track
from radar_ekf.filters.detector import DetectorSettings
from radar_ekf.filters.models import DIM_X, DIM_Z, process_noise
from radar_ekf.geometry import FloatArray


@dataclass(frozen=True)
class PluginSetup:
    """What a plugin's factory receives: the run's start (the same two-point initialisation as
    every built-in filter), the noise models and the plugin's own ``params`` from the scenario."""

    name: str  # the filter's name in the scenario
    t0: float  # time of x0 (s)
    x0: FloatArray  # (6,) [vx, vy, vz, Rx, Ry, Rz]
    P0: FloatArray  # (6, 6)
    R: FloatArray  # (3, 3) measurement covariance (m^2, rad^2, rad^2)
    dt: float  # the radar's nominal sample time (s); each predict gets the actual one
    sigma_w: float  # the scenario's process noise level (m/s^2)
    detector: DetectorSettings  # the scenario's detector (window, alpha, threshold, q_factor)
    observer_sigma: float  # the filter's model of white error in the observer position (m)
    params: Mapping[str, typing.Any] = field(default_factory=dict)

    def process_noise(self, dt: float) -> FloatArray:
        """``Q = sigma_w^2 Gamma Gamma^T`` over ``dt`` (models.process_noise), for convenience."""
        return process_noise(dt, self.sigma_w)


class PluginFilterObject(typing.Protocol):
    """What a plugin's filter does each step (``update_scan``, optional, in clutter: the module docstring)."""

    def predict(self, dt: float, observer_shift: FloatArray) -> None: ...

    def update(self, z: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray, float]: ...

    def estimate(self) -> tuple[FloatArray, FloatArray]: ...


Factory = Callable[[PluginSetup], PluginFilterObject]


def checked_estimate(x: typing.Any, P: typing.Any) -> tuple[FloatArray, FloatArray] | None:
    """``x`` (6,) and ``P`` (6, 6) as float arrays, or None if either is the wrong shape or not finite."""
    try:
        x_arr = np.asarray(x, dtype=float).reshape(-1)
        P_arr = np.asarray(P, dtype=float)
    except (TypeError, ValueError):
        return None
    if x_arr.shape != (DIM_X,) or P_arr.shape != (DIM_X, DIM_X):
        return None
    if not (np.isfinite(x_arr).all() and np.isfinite(P_arr).all()):
        return None
    return x_arr, P_arr


def scan_by_range(z_k: FloatArray, clutter_k: FloatArray, count: int) -> FloatArray:
    """A scan's detections (m, 3) in order of range: the target's (when detected) among the false alarms."""
    scan = clutter_k[:count]
    if np.isfinite(z_k).all():
        scan = np.vstack((z_k[None], scan))
    return np.ascontiguousarray(scan[np.argsort(scan[:, 0], kind="stable")], dtype=float)


def run_plugin_filter(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    setup: FilterSetup,
    factory: Factory,
    name: str,
    params: Mapping[str, typing.Any],
    clutter: FloatArray | None = None,
    clutter_count: np.ndarray | None = None,
) -> FilterTrack:
    """Filter one run with the plugin ``factory`` (the module docstring's protocol); rows up to
    the start are NaN, as for every filter. The track's ``maneuver`` stays False and ``q_scale``
    NaN: a plugin makes no decision radar-ekf can read. ``clutter`` (T, M, 3) and
    ``clutter_count`` (T,): each scan's false alarms, for a filter object with ``update_scan``."""
    track = empty_track(t.size, np.nan)
    R = setup.R
    plugin_setup = PluginSetup(
        name, setup.t0, setup.x0.copy(), setup.P0.copy(), R.copy(), float(t[1] - t[0]) if t.size > 1 else 0.0,
        setup.sigma_w, setup.detector, setup.observer_sigma, dict(params),
    )  # fmt: skip
    try:
        tracker = factory(plugin_setup)
    except Exception:  # a plugin's own bug must not stop the other runs and filters
        track.failed_at, track.failed_reason = setup.start_index + 1, FAILED_PLUGIN
        return track
    scans = clutter is not None and clutter_count is not None and hasattr(tracker, "update_scan")
    for k in range(setup.start_index + 1, t.size):
        needs_nis = not scans and np.isfinite(z[k]).all()
        try:
            tracker.predict(float(t[k] - t[k - 1]), np.asarray(observer[k] - observer[k - 1], dtype=float))
            if scans:
                assert clutter is not None and clutter_count is not None
                detections = scan_by_range(z[k], clutter[k], int(clutter_count[k]))
                x, P, nis = typing.cast(typing.Any, tracker).update_scan(detections, R.copy())
                nis = float(nis)
            elif needs_nis:
                x, P, nis = tracker.update(np.asarray(z[k], dtype=float).reshape(DIM_Z), R.copy())
                nis = float(nis)
            else:
                x, P = tracker.estimate()
                nis = float("nan")
        except Exception:
            track.failed_at, track.failed_reason = k, FAILED_PLUGIN
            break
        estimate = checked_estimate(x, P)
        if estimate is None or (needs_nis and not np.isfinite(nis)):
            track.failed_at, track.failed_reason = k, FAILED_PLUGIN
            break
        track.x[k], track.P[k] = estimate
        track.nis[k] = nis
    return track
