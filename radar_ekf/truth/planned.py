"""A mover's motion in straight legs and exact constant-rate turns (the simulated target's and
the observer's): :func:`plan_segments` splits it, :func:`trajectory` evaluates it; a target
section planned from the observer's start (:func:`target_segments`), its manoeuvres' intervals
(:func:`planned_maneuvers`), and the white-noise-acceleration walk of a target that wanders off
its plan (:func:`process_noise_offsets`). Each takes a section of the scenario (the target's,
the observer's) and the scan times, never the whole scenario; experiments/simulation.py turns
them into a batch's truth."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radar_ekf import portable
from radar_ekf.geometry import FloatArray, polar_to_cartesian, velocity_from_course
from radar_ekf.scenario.recording import RecordedTarget
from radar_ekf.scenario.schema import Maneuver, Observer, Target


@dataclass(frozen=True)
class Segment:
    """Motion from ``t_start`` to ``t_end`` at constant horizontal speed, climb rate and turn
    rate ``omega`` (rad/s, positive = clockwise, 0 = straight leg)."""

    t_start: float
    t_end: float
    position: FloatArray  # (3,) at t_start
    course_rad: float  # at t_start
    speed: float
    climb: float
    omega: float

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Exact position and velocity at times ``t`` (s, absolute) within the segment.

        Straight: ``p = p0 + v tau``. Turn at rate omega: the course is ``c0 + omega tau`` and
        the arc integrates exactly, ``x = x0 + v/omega (cos c0 - cos c)``,
        ``y = y0 + v/omega (sin c - sin c0)``, ``z = z0 + climb tau`` (no Euler step).
        """
        tau = np.asarray(t, dtype=float) - self.t_start
        course = self.course_rad + self.omega * tau
        if self.omega == 0.0:
            dx = self.speed * math.sin(self.course_rad) * tau
            dy = self.speed * math.cos(self.course_rad) * tau
        else:
            radius = self.speed / self.omega
            dx = radius * (math.cos(self.course_rad) - portable.cos(course))
            dy = radius * (portable.sin(course) - math.sin(self.course_rad))
        position = self.position + np.stack((dx, dy, self.climb * tau), axis=-1)
        velocity = velocity_from_course(self.speed, course, self.climb)
        return position, velocity


def plan_segments(
    start: FloatArray, course_deg: float, speed: float, climb: float, maneuvers: list[Maneuver]
) -> list[Segment]:
    """Split a mover's motion into straight legs and constant-rate turns."""
    segments: list[Segment] = []
    t = 0.0
    position = np.asarray(start, dtype=float)
    course = np.radians(course_deg)
    for man in maneuvers:
        leg = Segment(t, man.start_s, position, float(course), speed, climb, 0.0)
        segments.append(leg)
        position, _ = leg.evaluate(np.array([man.start_s]))
        position = position[0]
        speed = man.speed_mps if man.speed_mps is not None else speed
        climb = man.climb_rate_mps if man.climb_rate_mps is not None else climb
        sweep = np.radians(man.sweep_deg(float(np.degrees(course))))
        if sweep != 0.0:
            omega = np.sign(sweep) * np.radians(man.turn_rate_dps)
            t_end = man.start_s + sweep / omega
            turn = Segment(man.start_s, t_end, position, float(course), speed, climb, float(omega))
            segments.append(turn)
            position = turn.evaluate(np.array([t_end]))[0][0]
            t = t_end
        else:
            t = man.start_s
        # final_course_deg itself where given (not course + sweep, a rounding away from it)
        course = course + sweep if man.final_course_deg is None else np.radians(man.final_course_deg)
    segments.append(Segment(t, np.inf, position, float(course), speed, climb, 0.0))
    return segments


def trajectory(segments: list[Segment], t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Position and velocity ``(T, 3)`` of a mover at times ``t``."""
    position = np.empty((t.size, 3))
    velocity = np.empty((t.size, 3))
    for seg in segments:
        inside = (t >= seg.t_start) & (t < seg.t_end)
        if inside.any():
            position[inside], velocity[inside] = seg.evaluate(t[inside])
    return position, velocity


def observer_start(observer: Observer) -> FloatArray:
    return np.array([observer.start.x_m, observer.start.y_m, observer.start.z_m])


def observer_path(observer: Observer, t: FloatArray) -> FloatArray:
    """The observer's true position ``(T, 3)`` at ``t``: its legs and turns from its start."""
    segments = plan_segments(
        observer_start(observer), observer.course_deg, observer.speed_mps, observer.climb_rate_mps, observer.maneuvers
    )
    position, _ = trajectory(segments, t)
    return position


def target_segments(target: Target | RecordedTarget, observer_origin: FloatArray) -> list[Segment]:
    """The target starts at ``initial range, bearing, elevation`` from the observer's start."""
    if isinstance(target, RecordedTarget):
        raise TypeError("a recorded target has no legs and turns: its truth comes from truth/recorded.py")
    offset = polar_to_cartesian(
        target.initial_range_m, np.radians(target.initial_bearing_deg), np.radians(target.initial_elevation_deg)
    )
    return plan_segments(
        observer_origin + offset, target.course_deg, target.speed_mps, target.climb_rate_mps, target.maneuvers
    )


def planned_maneuvers(target: Target, observer_origin: FloatArray) -> list[tuple[float, float]]:
    """``(start_s, end_s)`` of each of the target's manoeuvres (end = when its turn is complete)."""
    turns = {seg.t_start: seg.t_end for seg in target_segments(target, observer_origin) if seg.omega != 0.0}
    return [(m.start_s, turns.get(m.start_s, m.start_s)) for m in target.maneuvers]


def process_noise_offsets(rng: np.random.Generator, t: FloatArray, sigma: float) -> tuple[FloatArray, FloatArray]:
    """Position and velocity offsets of a discrete white-noise-acceleration walk.

    ``dv(k+1) = dv(k) + a(k) dt``, ``dr(k+1) = dr(k) + dv(k) dt + a(k) dt^2 / 2`` with
    ``a(k) ~ N(0, sigma^2 I)`` and ``dt = t(k+1) - t(k)``: the truth model the filter's
    ``Gamma w`` assumes (eq. 2, 9).
    """
    count = t.size
    if sigma == 0.0 or count < 2:
        return np.zeros((count, 3)), np.zeros((count, 3))
    dt = np.diff(t)[:, None]
    accel = rng.normal(0.0, sigma, size=(count - 1, 3))
    dv = np.vstack((np.zeros((1, 3)), np.cumsum(accel * dt, axis=0)))
    dr_steps = dv[:-1] * dt + 0.5 * accel * dt**2
    dr = np.vstack((np.zeros((1, 3)), np.cumsum(dr_steps, axis=0)))
    return dr, dv
