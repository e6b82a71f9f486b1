"""Manoeuvres found in a truth's own motion, for a target that declares none (a recorded
flight): a scan manoeuvres while its horizontal turn rate, along-track acceleration or
vertical acceleration is past the thresholds of ``target.recording.maneuvers``; then calm
spells shorter than ``min_duration_s`` between two manoeuvres are bridged and manoeuvres
shorter than it dropped. The result is the ``(start, end)`` intervals that the phases
(phases.py: before the first, during any, after) and the figures use.

From velocity v and acceleration a (horizontal parts v_h, a_h, speed |v_h|):
turn rate ``omega = (v_x a_y - v_y a_x) / |v_h|^2``, along-track ``a_t = v_h . a_h / |v_h|``,
vertical ``a_z``; below ``min_speed_mps`` the turn rate is not defined and counts as calm."""

from __future__ import annotations

import numpy as np

from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.recording import ManeuverDetection


def motion_rates(velocity: FloatArray, acceleration: FloatArray, min_speed: float) -> dict[str, FloatArray]:
    """Turn rate (rad/s), along-track and vertical acceleration (m/s^2) of each sample."""
    vx, vy = velocity[:, 0], velocity[:, 1]
    ax, ay = acceleration[:, 0], acceleration[:, 1]
    speed2 = vx * vx + vy * vy
    moving = speed2 > min_speed * min_speed
    safe = np.where(moving, speed2, 1.0)
    return {
        "turn_rate": np.where(moving, (vx * ay - vy * ax) / safe, 0.0),
        "longitudinal": np.where(moving, (vx * ax + vy * ay) / np.sqrt(safe), 0.0),
        "vertical": acceleration[:, 2],
    }


def manoeuvring(velocity: FloatArray, acceleration: FloatArray, settings: ManeuverDetection) -> np.ndarray:
    """Each sample's verdict, before the minimum duration is applied."""
    rates = motion_rates(velocity, acceleration, settings.min_speed_mps)
    return np.asarray(
        (np.abs(rates["turn_rate"]) > np.radians(settings.turn_rate_dps))
        | (np.abs(rates["longitudinal"]) > settings.longitudinal_mps2)
        | (np.abs(rates["vertical"]) > settings.vertical_mps2)
    )


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """[first, last] sample indices of each run of True."""
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), (np.flatnonzero(edges == -1) - 1).tolist(), strict=True))


def found_maneuvers(t: FloatArray, velocity: FloatArray, acceleration: FloatArray,
                    settings: ManeuverDetection) -> list[tuple[float, float]]:  # fmt: skip
    """The manoeuvres' ``(start, end)`` times (module docstring), in time order."""
    runs = _runs(manoeuvring(velocity, acceleration, settings))
    merged: list[list[int]] = []
    for first, last in runs:
        if merged and t[first] - t[merged[-1][1]] < settings.min_duration_s:
            merged[-1][1] = last  # a calm spell too short to count: one manoeuvre
        else:
            merged.append([first, last])
    return [(float(t[a]), float(t[b])) for a, b in merged if t[b] - t[a] >= settings.min_duration_s]
