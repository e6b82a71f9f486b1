"""A second reference engine: filterpy's ``UnscentedKalmanFilter`` driven with our model.

It mirrors :func:`radar_ekf.filters.reference.ekf.run_filterpy_ekf` step for step (the same
Q policy, detector, missed-detection handling, failure checks and outputs); only the update
differs. filterpy's UKF keeps flat ``(n,)`` vectors, like :mod:`radar_ekf.filters.models`, so no
column conversion is needed here (unlike its EKF).

Scaled unscented transform (Julier 2002, "The scaled unscented transformation", ACC; in the
form of Wan and van der Merwe 2000, "The unscented Kalman filter for nonlinear estimation",
eq. 15; filterpy's ``MerweScaledSigmaPoints``). For ``x ~ (m, P)`` of dimension n, with
``lambda = alpha^2 (n + kappa) - n`` and ``U`` the upper Cholesky factor of ``(n + lambda) P``
(``U^T U = (n + lambda) P``, row ``U_i``)::

    chi_0 = m,   chi_i = m + U_i,   chi_{n+i} = m - U_i              (i = 1..n)
    Wm_0 = lambda / (n + lambda),   Wc_0 = Wm_0 + (1 - alpha^2 + beta)
    Wm_i = Wc_i = 1 / (2 (n + lambda))                              (i = 1..2n)

and ``g(x)`` has mean ``sum Wm_i g(chi_i)`` and covariance ``sum Wc_i d_i d_i^T`` with
``d_i = g(chi_i) - mean``. The filter (Wan and van der Merwe 2000, Algorithm 3.1; filterpy's
``predict``/``update``):

- predict: ``chi_i' = f(chi_i)``, ``x^- = sum Wm_i chi_i'``,
  ``P^- = sum Wc_i (chi_i' - x^-)(chi_i' - x^-)^T + Q``; filterpy then redraws the sigma
  points from ``(x^-, P^-)``, and ``update`` uses those (so every update needs a fresh
  ``predict`` before it, which the loop below always makes).
- update: ``Z_i = h(chi_i)``, ``z^ = mean_z(Z, Wm)``, ``S = sum Wc_i r_i r_i^T + R`` with
  ``r_i = residual_z(Z_i, z^)``, ``P_xz = sum Wc_i (chi_i - x^-) r_i^T``, ``K = P_xz S^-1``,
  ``y = residual_z(z, z^)``, ``x = x^- + K y``, ``P = P^- - K S K^T`` (then symmetrised here).

Our motion model is linear (``f(x) = Phi x + B u``, MODEL.md), so the predicted mean and
covariance are exactly ``Phi x + B u`` and ``Phi P Phi^T + Q`` (up to rounding) whatever the
weights: the UKF and the EKF differ only in how the update treats the nonlinear ``h``.

The bearing needs two non-linear-algebra operations. ``residual_z`` is
:func:`radar_ekf.filters.models.measurement_residual` (bearing wrapped to (-pi, pi]). The mean of the
measurement sigma points must be circular: ``atan2(sum W sin B_i, sum W cos B_i)``. With a
target near due south the sigma points' bearings straddle +-180 deg, e.g. +179.9 and
-179.9 deg, and their plain weighted mean lands far from 180 deg (about 0 deg for positive
weights; with the central weight -3 of the defaults, at ``pi (2 k - 21) / 3`` for k of the 12
outer points on the +180 side: -60 deg for k = 10, by coincidence 180 deg for k = 0, 3, 6, 9,
12). The residuals about a wrong mean are large (up to pi), so S's bearing variance is
inflated by orders of magnitude, the bearing measurement is all but ignored and the gain is
skewed: on the crossing of tests/unit/filters/test_ukf.py the estimate leaves
the EKF's by 0.5 to 30 standard deviations. The circular mean gives 180 deg. (Negative weights, as
``Wm_0`` here, are fine in it: the weights sum to 1, and for sigma points a small angle apart
the resultant has length about 1; it agrees with the arithmetic mean, where that is valid, to
third order in the spread.)

Failures are recorded with the EKF engine's codes. The innovation covariance is checked where
filterpy inverts it (``ukf.inv``): non-finite or ``det S <= 0`` is ``FAILED_SINGULAR_S``, as the
EKF's check before its update. The UKF can also fail inside ``predict``, which factors P to make
sigma points (the EKF's linear prediction cannot): a ``LinAlgError`` from scipy's Cholesky is
``FAILED_NOT_PD``, a ``ValueError`` (scipy refusing a non-finite P) ``FAILED_NON_FINITE``.

This module, like :mod:`radar_ekf.filters.reference.ekf`, is a filter adapter and so may
import filterpy.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy.linalg import LinAlgWarning

from radar_ekf import portable
from radar_ekf.filters.base import (
    FAILED_NIS,
    FAILED_NON_FINITE,
    FAILED_NOT_PD,
    FAILED_SINGULAR_S,
    NIS_IMPLAUSIBLE,
    FilterSetup,
    FilterTrack,
    empty_track,
)
from radar_ekf.filters.detector import make_detector
from radar_ekf.filters.models import (
    DIM_X,
    DIM_Z,
    constrain_estimate,
    control_matrix,
    measurement_function,
    measurement_residual,
    process_noise,
    restart_estimate,
    transition_matrix,
)
from radar_ekf.filters.reference.ekf import restarts, update_noise
from radar_ekf.filters.reference.update import positive_definite
from radar_ekf.geometry import FloatArray


@dataclass(frozen=True)
class SigmaPointParameters:
    """Van der Merwe's scaled sigma-point parameters (Wan and van der Merwe 2000; filterpy's
    ``MerweScaledSigmaPoints(n, alpha, beta, kappa)``).

    With ``lambda = alpha^2 (n + kappa) - n`` the points lie ``sqrt(n + lambda)`` standard
    deviations from the mean along each Cholesky direction, and the central weights are
    ``Wm_0 = lambda / (n + lambda)``, ``Wc_0 = Wm_0 + 1 - alpha^2 + beta``. For n = 6:

    - ``alpha = 0.5, kappa = 0`` (the defaults): ``lambda = -4.5``, spread
      ``sqrt(1.5) = 1.22`` sigma, ``Wm_0 = -3``, ``Wc_0 = -0.25``, the other 12 weights 1/3.
      The central weight is negative but of moderate size: the weighted sums amplify rounding
      by at most ``sum |Wm| = 7``. The spread is local (the point of the scaled transform,
      Julier 2002): h is sampled within about one standard deviation of the mean, where the
      Gaussian has most of its mass, not out where the bearing curves faster than it does.
    - Wan and van der Merwe's ``alpha = 1e-3``: ``n + lambda = 6e-6``, ``Wm_0 = -1.0e6``, the
      outer weights ``8.3e4``: sums of terms a million times larger than their result (about 6
      of the 16 digits lost), for a spread of 0.0024 sigma that samples h no more widely than a
      central-difference Jacobian, i.e. an EKF.
    - ``alpha = 1, kappa = 0``: ``Wm_0 = 0`` (the centre carries no weight), spread
      ``sqrt(6) = 2.45`` sigma, where the Gaussian has little mass.
    - ``kappa = 3 - n = -3`` (Julier's rule; with ``alpha = 1`` it matches the Gaussian's
      fourth moments along each axis): spread ``sqrt(3)``, ``Wm_0 = -1``; with ``alpha = 0.5``
      it gives ``Wm_0 = -7``. kappa = 0 keeps ``n + kappa = n`` and the weights simple.

    ``beta = 2`` is optimal for a Gaussian prior (it adds the fourth-moment term to ``Wc_0``).
    ``Wc_0 = -0.25 < 0`` means an unscented covariance is not a sum of positive terms; here the
    prediction is linear (exact, whatever the weights) and in S the central term's deviation
    ``h(chi_0) - z^`` is of second order, so R dominates and S stays positive definite.
    """

    alpha: float = 0.5
    beta: float = 2.0
    kappa: float = 0.0

    @property
    def lambda_(self) -> float:
        """``lambda = alpha^2 (n + kappa) - n`` for the state dimension n = 6."""
        return self.alpha**2 * (DIM_X + self.kappa) - DIM_X

    @property
    def central_weight(self) -> float:
        """``Wm_0 = lambda / (n + lambda)`` (-3 for the defaults)."""
        return self.lambda_ / (DIM_X + self.lambda_)

    def merwe(self) -> MerweScaledSigmaPoints:
        """filterpy's sigma-point generator for the n = 6 state (its ``Wm``, ``Wc`` the weights)."""
        return MerweScaledSigmaPoints(DIM_X, alpha=self.alpha, beta=self.beta, kappa=self.kappa)


class _SingularInnovationError(Exception):
    """S is non-finite or has ``det S <= 0`` (raised from the hook filterpy inverts S with)."""


def _checked_inverse(S: FloatArray) -> FloatArray:
    """filterpy's ``ukf.inv``: the EKF engine's test on S (finite, ``det S > 0``), then the
    inverse filterpy would take."""
    det = float(np.linalg.det(S)) if np.isfinite(S).all() else float("nan")
    if not (np.isfinite(det) and det > 0.0):
        raise _SingularInnovationError
    return np.asarray(np.linalg.inv(S), dtype=np.float64)


class _Motion:
    """``fx(x, dt, u) = Phi(dt) x + B u`` (MODEL.md, "State and motion"); ``u = o(k) - o(k-1)``
    is the observer's displacement, which moves the relative position the other way
    (``B = [[0], [-I]]``). Phi is cached per dt: fx runs once per sigma point."""

    def __init__(self) -> None:
        self._B = control_matrix()
        self._dt = float("nan")
        self._phi = np.eye(DIM_X)

    def __call__(self, x: FloatArray, dt: float, u: FloatArray) -> FloatArray:
        if dt != self._dt:
            self._dt = dt
            self._phi = transition_matrix(dt)
        moved: FloatArray = self._phi @ x + self._B @ u
        return moved


def measurement_mean(sigmas: FloatArray, weights: FloatArray) -> FloatArray:
    """``z_mean_fn``: the weighted mean of measurement sigma points ``(2n+1, 3)``, the bearing
    (column 1) as the circular mean ``atan2(sum W sin B, sum W cos B)`` (module docstring)."""
    mean: FloatArray = weights @ sigmas
    bearing = sigmas[:, 1]
    mean[1] = portable.arctan2(weights @ portable.sin(bearing), weights @ portable.cos(bearing))
    return mean


def make_ukf(setup: FilterSetup, points: SigmaPointParameters) -> UnscentedKalmanFilter:
    """filterpy's UKF at ``(setup.x0, setup.P0)`` with our f, h, residual and mean (dt=1 is a
    placeholder: each ``predict`` is given the real step)."""
    ukf = UnscentedKalmanFilter(
        dim_x=DIM_X,
        dim_z=DIM_Z,
        dt=1.0,
        hx=measurement_function,
        fx=_Motion(),
        points=points.merwe(),
        z_mean_fn=measurement_mean,
        residual_z=measurement_residual,
    )
    ukf.x = np.array(setup.x0, dtype=float).reshape(DIM_X)
    ukf.P = np.array(setup.P0, dtype=float)
    ukf.R = np.array(setup.R, dtype=float)
    ukf.inv = _checked_inverse
    return ukf


def run_filterpy_ukf(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    setup: FilterSetup,
    sigma_rows: FloatArray | None = None,
    points: SigmaPointParameters = SigmaPointParameters(),
) -> FilterTrack:
    """Filter the measurements ``z`` (T, 3) taken from ``observer`` (T, 3) at times ``t`` with
    an unscented Kalman filter; otherwise exactly :func:`run_filterpy_ekf`.

    A row of ``z`` with a NaN is a missed detection: the filter predicts only, and the row
    enters neither the NIS statistics nor the detector's window; the manoeuvre decision and Q
    scale carry over. ``sigma_rows`` (T, 3), optional, overrides R row by row. Rows up to
    ``setup.start_index`` (the initialisation) are left NaN in the track. A detection
    ``setup.restart_after`` after the last update restarts the track (models.restart_estimate).
    """
    track = empty_track(t.size, setup.detector.threshold)
    ukf = make_ukf(setup, points)
    last_update = float(t[setup.start_index])
    detector = make_detector(setup.detector)
    q_scale = 1.0
    manoeuvring = False
    cached_dt = np.nan
    q_base = np.zeros((DIM_X, DIM_X))
    # As in the EKF engine: overflow and ill-conditioned S are handled by the checks below;
    # the contexts are entered once, not per step.
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", LinAlgWarning)
        for k in range(setup.start_index + 1, t.size):
            dt = float(t[k] - t[k - 1])
            if dt != cached_dt:  # constant sampling: build Q once
                cached_dt = dt
                q_base = process_noise(dt, setup.sigma_w)
            ukf.Q = q_scale * q_base
            try:
                # predict's own dt goes to fx(x, dt, u); u through its fx kwargs
                ukf.predict(dt=dt, u=observer[k] - observer[k - 1])
            except np.linalg.LinAlgError:  # Cholesky of P for the sigma points
                track.failed_at, track.failed_reason = k, FAILED_NOT_PD
                break
            except ValueError:  # scipy's Cholesky refuses a non-finite P
                track.failed_at, track.failed_reason = k, FAILED_NON_FINITE
                break
            track.q_scale[k] = q_scale
            row = None if sigma_rows is None else sigma_rows[k]
            if restarts(setup, bool(np.isfinite(z[k]).all()), float(t[k]) - last_update):  # after a gap
                sigmas = np.full(DIM_Z, np.nan) if row is None else np.asarray(row, dtype=float)
                restart_estimate(ukf.x, ukf.P, z[k], setup.R, sigmas, setup.observer_sigma, setup.max_speed,
                                 setup.max_climb_rate, 0.0)  # fmt: skip
                last_update = float(t[k])
            elif np.isfinite(z[k]).all():
                R = update_noise(setup, row, ukf.x)
                try:
                    ukf.update(np.array(z[k], dtype=float), R=R)
                except _SingularInnovationError:
                    track.failed_at, track.failed_reason = k, FAILED_SINGULAR_S  # later rows stay NaN
                    break
                if not np.isfinite(ukf.x).all():
                    track.failed_at, track.failed_reason = k, FAILED_NON_FINITE
                    break
                ukf.P = 0.5 * (ukf.P + ukf.P.T)  # keep P exactly symmetric
                if not positive_definite(ukf.P):
                    track.failed_at, track.failed_reason = k, FAILED_NOT_PD
                    break
                nis = float(ukf.y @ ukf.SI @ ukf.y)
                if not nis <= NIS_IMPLAUSIBLE:
                    track.failed_at, track.failed_reason = k, FAILED_NIS
                    break
                last_update = float(t[k])
                constrain_estimate(ukf.x, ukf.P, setup.max_speed, math.inf, setup.max_climb_rate)  # held to the bounds
                window_sum, manoeuvring = detector.push(nis)
                track.nis[k] = nis
                track.window_sum[k] = window_sum
                q_scale = detector.q_scale_after(manoeuvring)
            if not np.isfinite(ukf.x).all():
                track.failed_at, track.failed_reason = k, FAILED_NON_FINITE
                break
            track.x[k] = ukf.x
            track.P[k] = ukf.P
            track.maneuver[k] = manoeuvring
    return track
