"""The information reduction factor (IRF) of measurements of uncertain origin: how much of a
detection's Fisher information survives clutter, missed detections and a gate.

Niu, Willett and Bar-Shalom, "Matrix CRLB scaling due to measurements of uncertain origin"
(IEEE TSP 49(7), 2001): with Poisson clutter of density lambda uniform around the target,
detection probability P_D and a gate of probability P_G, the information a scan carries about
the target is ``q H^T R^-1 H``, q in [0, 1] the same in every direction of the whitened
measurement space (the gate is a sphere there). So the PCRLB in clutter is the recursion of
bounds.py with ``p_d`` replaced by q (R by R / q).

Whitened by R (z -> R^-1/2 z, the density becomes ``lambda sqrt|R|`` per unit volume), with the
target's measurement at mu and the validated set {z_i} in the gate ``|z - mu|^2 <= gamma``:

    p({z_i} | mu)  ~  (1 - P_D P_G) lambda + P_D sum_i N(z_i; mu, I)
    score s = grad_mu log p = P_D sum_i N_i (z_i - mu) / [(1 - P_D P_G) lambda + P_D sum_i N_i]
    q = E[|s|^2] / n_z,  n_z = 3,

the expectation over the clutter count (Poisson, mean lambda V, V = c_3 gamma^(3/2)), the
clutter's places (uniform in the gate) and the target's detection (with P_D, N(mu, I), inside
the gate or not). A scan with nothing validated has score 0. q has no closed form: it is the
mean of |s|^2 / 3 over ``samples`` scans drawn from a Generator with a seed of its own
(:data:`IRF_SEED`), so the bound is a function of (lambda sqrt|R|, P_D, P_G) alone, with its
Monte Carlo standard error returned beside it (about 0.13 % of q at the default 400 000 scans).
Without clutter, q = P_D P(chi2_5 <= gamma) exactly (E[|z|^2; |z|^2 <= gamma] = 3 P(chi2_5 <= gamma)),
which tests/unit/sensor/test_clutter.py checks, with an estimator written apart from this one (a scan at
a time) and one that sums over the clutter count count by count. R here is the radar's alone:
with ``observer.gps_sigma_m`` > 0 the `truth` bound's R also holds the observer's error, which
this whitening leaves out.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from radar_ekf.stats import chi2_quantile

IRF_SEED = 20011  # the IRF's own stream: the bound depends on the setting, not on a scenario's seed
IRF_SAMPLES = 400_000
NORMAL_CONSTANT_3 = (2.0 * math.pi) ** 1.5


def scan_scores(
    rng: np.random.Generator, samples: int, whitened_density: float, p_detect: float, gate_probability: float,
    clutter_counts: np.ndarray | None = None, target_detected: np.ndarray | None = None,
) -> np.ndarray:  # fmt: skip
    """|s|^2 of ``samples`` scans (the module docstring), mu = 0. ``clutter_counts`` and
    ``target_detected`` (samples,), when given, fix each scan's count and whether the target was
    detected inside the gate (the stratified estimator); else they are drawn."""
    gamma = chi2_quantile(gate_probability, 3)
    radius = math.sqrt(gamma)
    volume = 4.0 / 3.0 * math.pi * gamma**1.5
    if clutter_counts is None:
        clutter_counts = rng.poisson(whitened_density * volume, size=samples)
    # clutter uniform in the ball: a direction times radius * U^(1/3)
    total = int(clutter_counts.sum())
    direction = rng.standard_normal((total, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    clutter = direction * (radius * rng.random(total) ** (1.0 / 3.0))[:, None]
    owner = np.repeat(np.arange(samples), clutter_counts)
    if target_detected is None:
        target = rng.standard_normal((samples, 3))
        target_detected = (rng.random(samples) < p_detect) & (np.sum(target * target, axis=1) <= gamma)
    else:  # inside the gate by construction: N(0, I) conditioned on |z|^2 <= gamma, by rejection
        target = np.zeros((samples, 3))
        todo = np.flatnonzero(target_detected)
        while todo.size:
            draw = rng.standard_normal((todo.size, 3))
            inside = np.sum(draw * draw, axis=1) <= gamma
            target[todo[inside]] = draw[inside]
            todo = todo[~inside]
    numerator = np.zeros((samples, 3))
    denominator = np.full(samples, (1.0 - p_detect * gate_probability) * whitened_density)
    weight = np.exp(-0.5 * np.sum(clutter * clutter, axis=1)) / NORMAL_CONSTANT_3
    for axis in range(3):
        numerator[:, axis] = np.bincount(owner, weights=weight * clutter[:, axis], minlength=samples)
    denominator += p_detect * np.bincount(owner, weights=weight, minlength=samples)
    target_weight = np.where(target_detected, np.exp(-0.5 * np.sum(target * target, axis=1)) / NORMAL_CONSTANT_3, 0.0)
    numerator += target_weight[:, None] * target
    denominator += p_detect * target_weight
    score = np.zeros((samples, 3))
    has = denominator > 0.0
    score[has] = p_detect * numerator[has] / denominator[has, None]
    return np.asarray(np.sum(score * score, axis=1))


@functools.lru_cache(maxsize=64)
def information_reduction_factor(
    whitened_density: float, p_detect: float, gate_probability: float, samples: int = IRF_SAMPLES
) -> tuple[float, float]:
    """q and its Monte Carlo standard error for clutter of ``whitened_density`` (lambda sqrt|R|,
    false alarms per unit of whitened measurement volume), P_D and P_G."""
    rng = np.random.default_rng(np.random.SeedSequence(IRF_SEED))
    scores = scan_scores(rng, samples, whitened_density, p_detect, gate_probability) / 3.0
    return float(scores.mean()), float(scores.std(ddof=1) / math.sqrt(samples))
