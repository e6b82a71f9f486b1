"""The reference IMM: an interacting multiple model filter written around filterpy
``ExtendedKalmanFilter`` instances, one per model.

filterpy's own ``IMMEstimator`` cannot drive these filters: it calls ``predict()`` without the
control input (our observer's displacement, ``u``) and ``update(z)`` without ``HJacobian``, ``Hx``
and the bearing-wrapping residual. The cycle below is the standard one (Bar-Shalom, Li and
Kirubarajan 2001, sec. 11.6.6; Blom and Bar-Shalom 1988), with ``p_ij`` = P(model j | model i):

1. Mixing. Predicted mode probabilities ``c_j = sum_i p_ij mu_i``, mixing weights
   ``mu_{i|j} = p_ij mu_i / c_j``, mixed initial conditions ``x0_j = sum_i mu_{i|j} x_i`` and
   ``P0_j = sum_i mu_{i|j} [P_i + (x_i - x0_j)(x_i - x0_j)^T]``.
2. Mode-matched filtering. Each EKF predicts from ``(x0_j, P0_j)`` with its own ``Q_j`` and
   the common ``B u``, then updates with the common measurement model; its likelihood is
   ``Lambda_j = N(y_j; 0, S_j)``, kept as a logarithm (the low-noise model's NIS reaches 1e5 in
   the turn of scenario 2: ``exp(-NIS / 2)`` underflows).
3. Mode probabilities ``mu_j = c_j Lambda_j / sum_l c_l Lambda_l`` (``c_j`` after a missed
   detection).
4. Combination (output only, it is not fed back): ``x = sum_j mu_j x_j``,
   ``P = sum_j mu_j [P_j + (x_j - x)(x_j - x)^T]``.

A CT model (``ImmSettings.turns``) is a :class:`~radar_ekf.filters.reference.ekf.TurningEKF` of
seven states; with any, the mixing and the combination run in those seven, a CV model's
estimate augmented with omega = 0 of variance 0 and its mixed initial condition cut back to
six (Bar-Shalom et al. 2001, sec. 11.6-11.7).

With one model every weight is exactly 1.0 and every spread term exactly 0, so the IMM
reproduces the single EKF's estimates bit for bit, and its NIS to rounding (it is computed from
the combined prior, the same quantity by another route; tests/unit/filters/test_imm.py checks both).

The track's NIS is that of the combined prior ``x- = sum_j c_j x_j-`` (with its moment-matched
covariance): one consistency figure per step, comparable with the single filters'. The
``maneuver`` flag is "the highest-noise model's probability exceeds the flag probability".
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.linalg import LinAlgWarning

from radar_ekf import portable
from radar_ekf.filters.base import (
    FAILED_NIS,
    FAILED_NON_FINITE,
    FAILED_NOT_PD,
    FAILED_SINGULAR_S,
    NEAREST_NEIGHBOUR,
    NIS_IMPLAUSIBLE,
    AssociationSettings,
    FilterSetup,
    FilterTrack,
    ImmSettings,
    TurnModel,
    augment_state,
    empty_track,
)
from radar_ekf.filters.models import (
    DIM_X,
    DIM_Z,
    measurement_function,
    measurement_jacobian,
    measurement_residual,
)
from radar_ekf.filters.reference.association import (
    estimated_density,
    gated,
    innovations_of,
    pda_update,
    scan_at,
)
from radar_ekf.filters.reference.ekf import (
    base_process_noise,
    constrain,
    make_ekf,
    restart,
    restarts,
    set_transition,
    update_noise,
)
from radar_ekf.filters.reference.update import (
    hjacobian,
    hx,
    innovation_covariance_ok,
    positive_definite,
    residual_column,
)
from radar_ekf.geometry import FloatArray

LOG_2PI_DIM_Z = DIM_Z * math.log(2.0 * math.pi)


def mix(means: list[FloatArray], covariances: list[FloatArray], weights: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``x = sum_i w_i x_i``, ``P = sum_i w_i [P_i + (x_i - x)(x_i - x)^T]``, summed in model
    order from zero (so one model of weight 1.0 returns its own mean and covariance exactly)."""
    dim = means[0].size
    mean = np.zeros(dim)
    for w, x in zip(weights, means, strict=True):
        mean = mean + w * x
    cov = np.zeros((dim, dim))
    for w, x, P in zip(weights, means, covariances, strict=True):
        d = x - mean
        cov = cov + w * (P + np.outer(d, d))
    return mean, cov


def mode_posterior(predicted: FloatArray, log_likelihood: FloatArray) -> FloatArray:
    """``mu_j = c_j Lambda_j / sum_l c_l Lambda_l`` from log-likelihoods, shifted by the largest
    among the models that can be in force (``c_j > 0``): that model's factor is exactly 1, so
    the sum is at least its ``c_j`` > 0 however far below the others' likelihoods underflow.
    A model with ``c_j = 0`` (a zero in the transition matrix) keeps probability 0."""
    live = predicted > 0.0
    best = log_likelihood[live].max()
    if not np.isfinite(best):  # every model's likelihood 0 (a PDA scan far from all): nothing learnt
        return predicted.copy()
    scaled = np.where(live, predicted * portable.exp(np.where(live, log_likelihood - best, 0.0)), 0.0)
    posterior: FloatArray = scaled / scaled.sum()
    return posterior


def mixing_estimates(filters: list[ExtendedKalmanFilter], dim: int) -> tuple[list[FloatArray], list[FloatArray]]:
    """Each model's estimate in the ``dim`` mixing states (a 6-state one augmented with the omega
    it holds, 0 or its fixed rate, of variance 0 when ``dim`` is 7), as copies."""
    means, covariances = [], []
    for ekf in filters:
        x, P = ekf.x[:, 0].copy(), ekf.P.copy()
        if x.size < dim:  # omega held: 0 for CV, a fixed-rate turn's own rate
            x, P = augment_state(x, P, 0.0, float(getattr(ekf, "rate", 0.0)))
        means.append(x)
        covariances.append(P)
    return means, covariances


def mix_and_predict(filters: list[ExtendedKalmanFilter], mu: FloatArray, transition: FloatArray, dim: int, dt: float,
                    turns: list[TurnModel | None], q_base: list[FloatArray], u: FloatArray) -> FloatArray:  # fmt: skip
    """Steps 1 and 2 of the cycle: each model's mixed initial condition (in ``dim`` states; a
    model with ``c_j = 0`` keeps its own), then its prediction over ``dt`` with its ``Q_j`` and
    the common ``B u``; returns the predicted mode probabilities ``c_j``."""
    models = len(filters)
    predicted = np.zeros(models)
    for j in range(models):
        for i in range(models):
            predicted[j] += transition[i, j] * mu[i]
    means, covariances = mixing_estimates(filters, dim)
    for j, ekf in enumerate(filters):
        weights = np.array([transition[i, j] * mu[i] for i in range(models)])
        if predicted[j] > 0.0:
            weights = weights / predicted[j]
            x_mixed, P_mixed = mix(means, covariances, weights)
            own = ekf.dim_x  # a CV model takes the six states of the mixed estimate
            ekf.x = x_mixed[:own].reshape(own, 1)
            ekf.P = P_mixed[:own, :own]
        set_transition(ekf, dt, turns[j])
        ekf.Q = q_base[j]
        ekf.predict(u=u)
    return predicted


def model_update(ekf: ExtendedKalmanFilter, z_k: FloatArray, R: FloatArray) -> tuple[int, float]:
    """One model's update with ``z_k`` (3,): 0 or the FAILED_* code that ends the track (S
    singular, a non-finite state, P not positive definite), and its log-likelihood
    ``ln N(y_j; 0, S_j)``."""
    if not innovation_covariance_ok(ekf, R):
        return FAILED_SINGULAR_S, math.nan
    ekf.update(z_k.reshape(DIM_Z, 1), HJacobian=hjacobian, Hx=hx, R=R, residual=residual_column)
    if not np.isfinite(ekf.x).all():
        return FAILED_NON_FINITE, math.nan
    ekf.P = 0.5 * (ekf.P + ekf.P.T)
    if not positive_definite(ekf.P):
        return FAILED_NOT_PD, math.nan
    nis_j = float((ekf.y.T @ ekf.SI @ ekf.y)[0, 0])
    return 0, -0.5 * (nis_j + math.log(float(np.linalg.det(ekf.S))) + LOG_2PI_DIM_Z)


def prior_nis(
    setup: FilterSetup, z: FloatArray, sigma_row: FloatArray | None, mean: FloatArray, cov: FloatArray
) -> float:
    """NIS of ``z`` against the combined prior (``mean``, ``cov``): ``y^T S^-1 y`` with
    ``S = H P H^T + R``, all at the combined prior (NaN if S is singular)."""
    H = measurement_jacobian(mean)
    S = H @ (cov @ H.T) + update_noise(setup, sigma_row, mean)
    y = measurement_residual(z, measurement_function(mean))
    try:
        return float(y @ np.linalg.solve(S, y))
    except np.linalg.LinAlgError:
        return float("nan")


def combined_gate(
    setup: FilterSetup, sigma_row: FloatArray | None, mean: FloatArray, cov: FloatArray, scan: FloatArray
) -> tuple[int, FloatArray | None, float]:
    """The scan gated against the combined prior (``mean``, ``cov``): 0 or FAILED_SINGULAR_S, the
    validated detections (the nearest first for nearest neighbour, else in scan order; None if
    none) and the nearest one's d^2 (the track's NIS)."""
    assert setup.association is not None
    R = update_noise(setup, sigma_row, mean)
    H = measurement_jacobian(mean)
    S = H @ (cov @ H.T) + R
    if not (np.isfinite(S).all() and float(np.linalg.det(S)) > 0.0):
        return FAILED_SINGULAR_S, None, math.nan
    inside, innovations = gated(mean.reshape(-1, 1), cov, scan, R, setup.association.gate_threshold)
    if inside.size == 0:
        return 0, None, math.nan
    d2 = innovations.d2
    nearest = int(inside[np.argmin(d2[inside])])
    if setup.association.method == NEAREST_NEIGHBOUR:
        return 0, scan[nearest : nearest + 1], float(d2[nearest])
    return 0, scan[inside], float(d2[nearest])


def combined_density(
    association: AssociationSettings, count: int, mean: FloatArray, cov: FloatArray, setup: FilterSetup,
    sigma_row: FloatArray | None,
) -> float:  # fmt: skip
    """The IMM's lambda: the entry's, or m over the combined prior's gate volume (every model
    shares it, so the models' likelihoods differ by their own Gaussians only)."""
    if association.clutter_density > 0.0:
        return association.clutter_density
    H = measurement_jacobian(mean)
    S = H @ (cov @ H.T) + update_noise(setup, sigma_row, mean)
    return estimated_density(count, association, float(np.linalg.det(S)))


def run_filterpy_imm(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    setup: FilterSetup,
    imm: ImmSettings,
    sigma_rows: FloatArray | None = None,
    clutter: FloatArray | None = None,
    clutter_count: np.ndarray | None = None,
) -> FilterTrack:
    """Filter ``z`` (T, 3) taken from ``observer`` (T, 3) at times ``t`` with the IMM ``imm``;
    initial estimate, R and observer error model from ``setup`` (its ``sigma_w`` and detector
    are not used). Missed detections (NaN rows) predict only. Returns a track whose
    ``mode_probability`` is (T, M); ``q_scale`` is NaN (there is no single Q).

    With ``setup.association`` (the IMM-PDAF of Houles and Bar-Shalom, IEEE TAES 25(2), 1989):
    scan k (``z[k]`` and ``clutter[k, :clutter_count[k]]``) is gated once, against the combined
    prior; nearest neighbour updates every model with the nearest validated detection, the PDAF
    updates each model with the validated set (association.pda_update) and takes the scan's
    likelihood under it, ``b_j = (1 - P_D P_G) lambda + P_D sum_i N(y_ij; 0, S_j)``, as the mode
    likelihood. A scan with none validated predicts only; the NIS is the nearest one's d^2.
    Without an association, a detection ``setup.restart_after`` after the last update restarts
    every model at it (reference.ekf.restart); the mode probabilities are the predicted ones."""
    models = imm.models
    track = empty_track(t.size, imm.flag_probability)
    track.mode_probability = np.full((t.size, models), np.nan)
    transition = np.asarray(imm.transition, dtype=float)
    dim = imm.state_dim
    turns = [imm.turn(j) for j in range(models)]
    filters = [make_ekf(setup.x0, setup.P0, setup.R, turn) for turn in turns]
    mu = np.asarray(imm.initial_probability, dtype=float)
    high = imm.high_model
    cached_dt = np.nan
    q_base = [np.zeros((ekf.dim_x, ekf.dim_x)) for ekf in filters]
    last_update = float(t[setup.start_index])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", LinAlgWarning)
        for k in range(setup.start_index + 1, t.size):
            dt = float(t[k] - t[k - 1])
            if dt != cached_dt:
                cached_dt = dt
                q_base = [base_process_noise(dt, sigma, turn) for sigma, turn in zip(imm.sigma_w, turns, strict=True)]
            # 1. Mixing and 2. mode-matched prediction.
            predicted = mix_and_predict(filters, mu, transition, dim, dt, turns, q_base,
                                        (observer[k] - observer[k - 1]).reshape(3, 1))  # fmt: skip
            track.q_scale[k] = np.nan
            failed = 0
            row = None if sigma_rows is None else sigma_rows[k]
            z_k, validated = z[k], None
            if setup.association is not None:  # the scan gated against the combined prior (association.py)
                scan = scan_at(z, clutter, clutter_count, k)
                z_k = np.full(DIM_Z, np.nan)
                if scan.shape[0]:
                    prior_mean, prior_cov = mix(*mixing_estimates(filters, dim), predicted)
                    failed, validated, nis = combined_gate(setup, row, prior_mean, prior_cov, scan)
                    if failed:
                        track.failed_at, track.failed_reason = k, failed
                        break
                    if validated is not None and setup.association.method == NEAREST_NEIGHBOUR:
                        z_k, validated = validated[0], None  # the nearest: an IMM update with it
            if restarts(setup, bool(np.isfinite(z_k).all()), float(t[k]) - last_update):
                for ekf, turn in zip(filters, turns, strict=True):  # every model restarts at the detection
                    restart(ekf, z_k, setup, row, turn)
                last_update = float(t[k])
                mu = predicted
            elif validated is not None:
                assert setup.association is not None
                log_likelihood = np.zeros(models)
                density = combined_density(setup.association, validated.shape[0], prior_mean, prior_cov, setup, row)
                for j, ekf in enumerate(filters):
                    R = update_noise(setup, row, ekf.x[:, 0])
                    each = innovations_of(ekf.x, ekf.P, validated, R)  # against this model's own prior
                    failed, total = pda_update(ekf, each, R, setup.association, density)
                    if failed:
                        break
                    constrain(ekf, setup, turns[j])
                    log_likelihood[j] = math.log(total) if total > 0.0 else -math.inf
                if failed:
                    track.failed_at, track.failed_reason = k, failed
                    break
                track.nis[k] = nis
                last_update = float(t[k])
                mu = mode_posterior(predicted, log_likelihood)
            elif np.isfinite(z_k).all():
                prior_mean, prior_cov = mix(*mixing_estimates(filters, dim), predicted)
                log_likelihood = np.zeros(models)
                for j, ekf in enumerate(filters):
                    failed, log_likelihood[j] = model_update(ekf, z_k, update_noise(setup, row, ekf.x[:, 0]))
                    if failed:
                        break
                    constrain(ekf, setup, turns[j])  # each model's estimate held to the bounds
                if failed:
                    track.failed_at, track.failed_reason = k, failed
                    break
                nis = prior_nis(setup, z_k, row, prior_mean, prior_cov)
                if not nis <= NIS_IMPLAUSIBLE:
                    track.failed_at, track.failed_reason = k, FAILED_NIS
                    break
                track.nis[k] = nis
                last_update = float(t[k])
                # 3. Mode probabilities.
                mu = mode_posterior(predicted, log_likelihood)
            else:
                mu = predicted
            # 4. Combination.
            x, P = mix(*mixing_estimates(filters, dim), mu)
            if not np.isfinite(x).all():
                track.failed_at, track.failed_reason = k, FAILED_NON_FINITE
                break
            track.x[k] = x[:DIM_X]
            track.P[k] = P[:DIM_X, :DIM_X]
            track.mode_probability[k] = mu
            track.window_sum[k] = mu[high]
            track.maneuver[k] = bool(mu[high] > imm.flag_probability)
    return track
