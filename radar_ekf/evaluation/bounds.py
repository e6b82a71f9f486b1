"""Posterior Cramér-Rao lower bounds (PCRLB) on the position and velocity RMSE: how well any
tracker could do, step by step, on a given true trajectory if the target moved as the linear
Gaussian model the bound assumes (docs/model.md, "Bounds", says what that means for a turn).

The recursion is Tichavský, Muravchik and Nehorai (IEEE TSP 46(5), 1998) for additive Gaussian
noise and a linear motion model, here the CV model of MODEL.md (F = Phi(dt)) with the
observer's displacement a known input (it moves no bound):

    J(k) = (F J(k-1)^-1 F^T + Q(k))^-1 + p_d H(x_k)^T R(k)^-1 H(x_k),    J(k0) = P0^-1

H evaluated along the true relative trajectory, ``p_d`` the probability that a sample is
detected: the information reduction factor bound, valid and looser than one that enumerates
the detection sequences (Hernandez, Ristic, Farina and Timmoneri, IEEE TSP, 2004). The bound
is sqrt(trace) of the position and velocity blocks of J(k)^-1. ``Q(k)`` is the step's process
noise: the filter's own model (bound ``cv``) or the truth's (bound ``truth``,
:func:`maneuver_noise`). It is computed as J(k)^-1 directly, the covariance form of the same
recursion (:func:`_posterior`), for N runs at once (:func:`information_recursion_runs`).

Pure functions of arrays: the scenario side is experiments/bounds.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf import portable
from radar_ekf.filters.models import DIM_X
from radar_ekf.geometry import FloatArray


@dataclass(frozen=True)
class Bound:
    """One bound from the filter's first estimate on: ``t`` (K,) and the RMSE bounds (K,)."""

    name: str
    t: FloatArray
    position_rmse_m: FloatArray
    velocity_rmse_mps: FloatArray

    def on(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The position and velocity bounds at the samples ``t`` (NaN before the first)."""
        position = np.full(t.size, np.nan)
        velocity = np.full(t.size, np.nan)
        index = np.searchsorted(t, self.t)
        position[index] = self.position_rmse_m
        velocity[index] = self.velocity_rmse_mps
        return position, velocity


def information_recursion(
    t: FloatArray,
    truth_state: FloatArray,
    start: int,
    P0: FloatArray,
    step_noise: FloatArray,
    measurement_noise: FloatArray,
    p_detect: float,
) -> tuple[FloatArray, FloatArray]:
    """The PCRLB recursion above from sample ``start`` (J = P0^-1) to the last sample, for one run.

    ``truth_state`` (T, 6): the true [v, R] (R relative to the observer); ``step_noise`` (T, 6, 6):
    Q of the step into sample k; ``measurement_noise`` (T, 3, 3): R(k). Returns the position and
    velocity bounds (T - start,) at samples start, start + 1, ... (none if start is past the
    last sample: the filter never started; NaN from a step whose
    matrices are not positive definite: a non-PD P0 or innovation covariance S, where no bound exists)."""
    position, velocity = information_recursion_runs(
        t, truth_state[None], np.array([start]), P0[None], step_noise, None, measurement_noise, p_detect
    )
    return position[0, start:], velocity[0, start:]


def _traces(covariance: FloatArray) -> tuple[FloatArray, FloatArray]:
    """sqrt(trace) of the position and the velocity blocks of covariances (..., 6, 6)."""
    with np.errstate(invalid="ignore"):  # a P0 that is not positive definite may have a negative trace: NaN
        position = np.sqrt(np.trace(covariance[..., 3:6, 3:6], axis1=-2, axis2=-1))
        velocity = np.sqrt(np.trace(covariance[..., :3, :3], axis1=-2, axis2=-1))
    return position, velocity


def _predicted(covariance: FloatArray, dt: float) -> FloatArray:
    """F P F^T for F = Phi(dt) = [[I, 0], [dt I, I]] (models.transition_matrix), by blocks: the
    position rows and then columns gain dt times the velocity ones (the same sums as the
    matrix products, without the multiplications by 0 and 1)."""
    out = covariance.copy()
    out[:, 3:, :] += dt * out[:, :3, :]
    out[:, :, 3:] += dt * out[:, :, :3]
    return out


def _posterior(prior: FloatArray, H: FloatArray, R: FloatArray, p_detect: float) -> FloatArray:
    """J(k)^-1 = ((prior)^-1 + p_d H^T R^-1 H)^-1 for matrices stacked on axis 0, in its
    covariance form (the matrix inversion lemma): ``prior - W^T W`` with ``W = L^-1 H prior``,
    ``L L^T = S = H prior H^T + R / p_d`` (the Kalman update with noise R / p_d), symmetrised.
    One 3 x 3 Cholesky factor and substitution a step where the information form takes two
    6 x 6 inversions (3x the time in numpy); the two agree to 1e-9
    (tests/unit/evaluation/test_bounds.py). LinAlgError where S is not positive definite."""
    PHt = portable.matmul(prior, np.swapaxes(H, -1, -2))
    lower = portable.cholesky3(portable.matmul(H, PHt) + R / p_detect)
    HP = np.swapaxes(PHt, -1, -2)
    W = np.empty_like(HP)  # L W = H prior by forward substitution (3 rows; np.linalg.solve is 4x slower)
    W[:, 0] = HP[:, 0] / lower[:, 0, 0, None]
    W[:, 1] = (HP[:, 1] - lower[:, 1, 0, None] * W[:, 0]) / lower[:, 1, 1, None]
    W[:, 2] = (HP[:, 2] - lower[:, 2, 0, None] * W[:, 0] - lower[:, 2, 1, None] * W[:, 1]) / lower[:, 2, 2, None]
    posterior = prior - portable.matmul(np.swapaxes(W, -1, -2), W)
    return 0.5 * (posterior + np.swapaxes(posterior, -1, -2))


def information_recursion_runs(
    t: FloatArray,
    truth_state: FloatArray,
    start: np.ndarray,
    P0: FloatArray,
    step_noise: FloatArray,
    departures: FloatArray | None,
    measurement_noise: FloatArray,
    p_detect: float,
    covered: np.ndarray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The recursion for N runs at once, each from its own start: ``truth_state`` (N, T, 6),
    ``start`` (N,), ``P0`` (N, 6, 6), ``step_noise`` (T, 6, 6) shared by the runs, plus each
    run's ``departures`` (N, T, 6), whose outer products w w^T are added to it
    (:func:`maneuver_departures`), ``measurement_noise`` (T, 3, 3) or (N, T, 3, 3). Returns the
    position and velocity bounds (N, T): NaN before a run's start and from a step where its
    matrices are not positive definite. ``covered`` (N, T), when given, is where the radar
    sees the target (radar.coverage): elsewhere a step has no measurement, J(k) = J(k|k-1).
    The same arithmetic as one run at a time (batched LAPACK calls, one matrix each)."""
    runs, steps = truth_state.shape[:2]
    position = np.full((runs, steps), np.nan)
    velocity = np.full((runs, steps), np.nan)
    covariance = np.array(P0, dtype=float, copy=True)
    alive = np.ones(runs, dtype=bool)
    for n in range(runs):
        try:
            np.linalg.cholesky(P0[n])  # only to test it: J(k0) = P0^-1 exists
        except np.linalg.LinAlgError:  # a P0 that is not positive definite (the filter fails too)
            alive[n] = False
    per_run_R = measurement_noise.ndim == 4
    for k in range(int(start.min(initial=steps)), steps):
        starting = start == k
        if starting.any():
            position[starting, k], velocity[starting, k] = _traces(P0[starting])
        idx = np.flatnonzero((start < k) & alive)
        if idx.size == 0:
            continue
        prior = _predicted(covariance[idx], float(t[k] - t[k - 1])) + step_noise[k]
        if departures is not None:
            w = departures[idx, k]
            prior += w[:, :, None] * w[:, None, :]
        H = measurement_jacobians(truth_state[idx, k])
        R = measurement_noise[idx, k] if per_run_R else measurement_noise[k]
        try:
            updated = _posterior(prior, H, R, p_detect)
        except np.linalg.LinAlgError:  # find the runs that fail; no bound for them from here on
            updated = np.empty_like(prior)
            for j, n in enumerate(idx.tolist()):
                try:
                    updated[j] = _posterior(prior[j : j + 1], H[j : j + 1], R[j : j + 1] if per_run_R else R,
                                            p_detect)[0]  # fmt: skip
                except np.linalg.LinAlgError:
                    alive[n] = False
            keep = alive[idx]
            idx, updated, prior = idx[keep], updated[keep], prior[keep]
        if covered is not None:  # outside coverage no measurement: the prior is the bound
            updated = np.where(covered[idx, k][:, None, None], updated, prior)
        covariance[idx] = updated
        position[idx, k], velocity[idx, k] = _traces(updated)
    return position, velocity


def measurement_jacobians(x: FloatArray) -> FloatArray:
    """models.measurement_jacobian of states (N, 6) at once: (N, 3, 6), the same floats."""
    rx, ry, rz = x[:, 3], x[:, 4], x[:, 5]
    rxy2 = rx * rx + ry * ry
    rxy = np.sqrt(rxy2)
    r2 = rxy2 + rz * rz
    r = np.sqrt(r2)
    jac = np.zeros((x.shape[0], 3, DIM_X))
    jac[:, 0, 3], jac[:, 0, 4], jac[:, 0, 5] = rx / r, ry / r, rz / r
    jac[:, 1, 3], jac[:, 1, 4] = ry / rxy2, -rx / rxy2
    jac[:, 2, 3], jac[:, 2, 4], jac[:, 2, 5] = -rx * rz / (r2 * rxy), -ry * rz / (r2 * rxy), rxy / r2
    return jac


def maneuver_departures(
    t: FloatArray,
    target_position: FloatArray,
    target_velocity: FloatArray,
    maneuvers: list[tuple[float, float]],
) -> FloatArray:
    """Each step's departure from constant velocity (T, 6), zero but for the steps that overlap
    a manoeuvre: ``w(k) = [v(k) - v(k-1), p(k) - p(k-1) - dt v(k-1)]`` from the noise-free
    absolute target motion, what the CV model must take as process noise there."""
    previous, current = t[:-1], t[1:]
    overlaps = np.zeros(t.size - 1, dtype=bool)
    for start, end in maneuvers:  # a turn overlaps the step; a step change (start == end) falls in it
        overlaps |= ((previous < end) & (current > start)) | ((start == end) & (previous < start) & (start <= current))
    w = np.zeros((t.size, DIM_X))
    k = np.flatnonzero(overlaps) + 1
    dt = (t[k] - t[k - 1])[:, None]
    w[k, :3] = target_velocity[k] - target_velocity[k - 1]
    w[k, 3:] = target_position[k] - target_position[k - 1] - dt * target_velocity[k - 1]
    return w


def maneuver_noise(
    t: FloatArray,
    target_position: FloatArray,
    target_velocity: FloatArray,
    maneuvers: list[tuple[float, float]],
) -> FloatArray:
    """Q(k) of the truth's manoeuvres as best-fitting Gaussians (Hernandez, Ristic and Farina,
    Fusion 2005): (T, 6, 6), ``w(k) w(k)^T`` of :func:`maneuver_departures`.

    A tracker that knows when and how hard the target manoeuvres but not which way sees
    ``+w(k)`` or ``-w(k)`` with equal probability: mean 0 and covariance ``w(k) w(k)^T``, the
    Gaussian with the same first two moments. (The sign is drawn anew each step, so the bound
    does not credit a tracker for learning the sense of a turn.)"""
    w = maneuver_departures(t, target_position, target_velocity, maneuvers)
    return w[:, :, None] * w[:, None, :]
