"""Each target's own bound in a picture: the posterior Cramér-Rao bound (evaluation/bounds.py) on
any tracker's error along that target's truth, as if it were alone in its clutter: the
``clutter`` bound of a single target's comparison.

For target n and a tracker with gate probability ``P_G``:

- the recursion of evaluation/bounds.py over the scans, with the truth's own process noise: none
  on a straight leg (a picture's targets fly their legs exactly) and, at the steps of a turn,
  the turn's departure from constant velocity as a Gaussian (bounds.maneuver_noise: Hernandez,
  Ristic and Farina 2005); R the radar's;
- started where a tracker can first start the target's track, at its second scan in coverage,
  from the two-point covariance of its first two (filters/initialise.two_point at the noise-free
  measurements: a covariance of the geometry alone);
- each scan's information scaled by the information reduction factor q of the picture's
  clutter (evaluation/clutter_bound.py: Niu, Willett and Bar-Shalom 2001), whose density is the
  tracker's false-alarm density, with its P_D and P_G; no information outside coverage.

What it leaves out: the other targets. A crossing's association errors are not in it, so a
tracker's error over a target's bound says how far it is from efficient where it holds the
target, not what association costs (the true-association yardstick says that). On a straight
leg the bound keeps falling as scans accumulate (no process noise), where a tracker with a
process noise of its own levels off: its ratio grows with the leg's length."""

from __future__ import annotations

import math

import numpy as np

from radar_ekf.evaluation.bounds import information_recursion_runs, maneuver_departures
from radar_ekf.evaluation.clutter_bound import information_reduction_factor
from radar_ekf.experiments.picture_simulation import PictureTruth
from radar_ekf.filters.gnn_settings import GnnTracker
from radar_ekf.filters.initialise import two_point
from radar_ekf.filters.models import measurement_function
from radar_ekf.geometry import FloatArray


def target_bounds(truth: PictureTruth, settings: GnnTracker, gate_probability: float) -> tuple[FloatArray, FloatArray]:
    """The position and velocity bounds (T, n) of each target under ``settings`` (module
    docstring); NaN before a target's second scan in coverage, and outside its life."""
    t = truth.t
    steps, count = truth.alive.shape
    relative = truth.target_position - truth.observer_position[:, None, :]  # (T, n, 3)
    state = np.concatenate((truth.target_velocity, relative), axis=-1).transpose(1, 0, 2)  # (n, T, 6)
    z = np.full((count, steps, 3), np.nan)
    for n in range(count):
        seen = truth.seen[:, n]
        z[n, seen] = [measurement_function(x) for x in state[n, seen]]
    start = two_point(t, z, truth.observer_position, settings.R)
    sigmas = np.sqrt(np.diag(settings.R))
    whitened = settings.false_alarm_density * float(np.prod(sigmas))
    q = information_reduction_factor(whitened, settings.p_detect, gate_probability)[0]
    whole = [(float(t[0]), float(t[-1]))]  # departures at every step: zero, to rounding, on a straight leg
    departures = np.stack([maneuver_departures(t, truth.target_position[:, n], truth.target_velocity[:, n], whole)
                           for n in range(count)])  # fmt: skip
    # outside a life the recursion reads no state and no departure it keeps: zeros and ones stand in for NaN
    departures = np.where(np.isfinite(departures), departures, 0.0)
    safe = np.where(np.isfinite(state), state, 1.0)
    position, velocity = information_recursion_runs(
        t, safe, start.index, np.where(np.isfinite(start.P0), start.P0, 0.0), np.zeros((steps, 6, 6)), departures,
        np.broadcast_to(settings.R, (steps, 3, 3)), q, truth.seen.T,
    )  # fmt: skip
    position[~truth.alive.T], velocity[~truth.alive.T] = math.nan, math.nan
    return position.T, velocity.T
