"""A mover's motion in straight legs and exact constant-rate turns (the simulated target's and
the observer's): :func:`plan_segments` splits it, :func:`trajectory` evaluates it. Pure
functions of the scenario's numbers; simulate.py turns them into truth."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radar_ekf import portable
from radar_ekf.geometry import FloatArray, velocity_from_course
from radar_ekf.scenario.schema import Maneuver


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
