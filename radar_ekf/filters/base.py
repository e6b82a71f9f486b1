"""What every filter engine takes and returns; no engine is imported here."""

from __future__ import annotations

import typing
from dataclasses import dataclass

import numpy as np

from radar_ekf.filters.detector import DetectorSettings
from radar_ekf.filters.models import DIM_CT, DIM_X
from radar_ekf.geometry import FloatArray
from radar_ekf.stats import chi2_quantile

# Why a filter run stopped (failed_reason); 0 = it did not.
FAILED_NON_FINITE = 1
FAILED_SINGULAR_S = 2
FAILED_NOT_PD = 3
FAILED_NIS = 4
FAILED_PLUGIN = 5
FAILED_ENVELOPE = 6  # set by evaluation (envelope.py), never by an engine
FAILURE_REASONS = {
    0: "",
    FAILED_NON_FINITE: "non-finite state",
    FAILED_SINGULAR_S: "singular innovation covariance",
    FAILED_NOT_PD: "covariance not positive definite",
    FAILED_NIS: "implausible NIS",
    FAILED_PLUGIN: "the plugin raised, or returned a wrong shape or a non-finite number",
    FAILED_ENVELOPE: "the estimate left the physical envelope (track_loss.max_speed_mps, max_range_m)",
}
# No consistent filter reaches this: the turn of scenario 2 lifts the NIS of an untuned filter
# to about 1e5; 1e10 means the innovation is millions of its own standard deviations away.
NIS_IMPLAUSIBLE = 1e10


@dataclass(frozen=True)
class TurnModel:
    """What the nearly-coordinated-turn (CT) model adds to a filter (models.ct_transition):
    the turn rate omega in the state, its noise in Q, its prior at t0, and its bounds.

    ``turn_rate_noise``: sigma_omega (rad/s^2) of ``omega(k+1) = a omega(k) + dt w_omega``
    (models.ct_process_noise); ``time_constant``: tau of ``a = exp(-dt / tau)``, the turn rate's
    relaxation towards 0 (models.turn_rate_decay; inf: the random walk); ``max_turn_rate``: the
    bound on |omega| (rad/s) each update's estimate is projected onto
    (models.constrain_estimate; inf: none); ``initial_turn_rate_sigma``: the prior standard
    deviation of omega at t0 (rad/s), around omega = 0 (the two-point start measures no turn)."""

    turn_rate_noise: float
    initial_turn_rate_sigma: float
    time_constant: float = float("inf")
    max_turn_rate: float = float("inf")
    # A turn at this known rate (rad/s, positive clockwise): omega is no state of the model, which
    # is the CV model's six states turned at the rate (an IMM's left and right turn models:
    # Bar-Shalom et al. 2001, sec. 11.7.3); None: omega estimated
    fixed_rate: float | None = None

    @property
    def estimates_rate(self) -> bool:
        return self.fixed_rate is None

    def augmented_start(self, x0: FloatArray, P0: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``[x0, 0]`` and ``blockdiag(P0, initial_turn_rate_sigma^2)``: 7 states."""
        return augment_state(x0, P0, self.initial_turn_rate_sigma**2)


def augment_state(
    x: FloatArray, P: FloatArray, omega_variance: float = 0.0, omega: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """A 6-state estimate as a 7-state one, ``omega`` (default 0) with variance
    ``omega_variance``: the constant-velocity state augmented for mixing with CT models
    (Bar-Shalom et al. 2001, sec. 11.6-11.7: a CV model is the CT model with omega held at 0;
    a fixed-rate turn model, the CT model with omega held at its rate)."""
    x7 = np.zeros(DIM_CT)
    x7[:DIM_X] = x
    x7[DIM_X] = omega
    P7 = np.zeros((DIM_CT, DIM_CT))
    P7[:DIM_X, :DIM_X] = P
    P7[DIM_X, DIM_X] = omega_variance
    return x7, P7


def pinned_rate(turn: TurnModel | None) -> float:
    """The omega a model holds fixed in the mixing states: 0 for CV, the rate of a fixed-rate
    turn model, NaN for a CT model that estimates it."""
    if turn is None:
        return 0.0
    return float("nan") if turn.fixed_rate is None else turn.fixed_rate


NEAREST_NEIGHBOUR = 1  # AssociationSettings.method codes, read by both engines
PROBABILISTIC = 2
ASSOCIATION_METHODS = {"nn": NEAREST_NEIGHBOUR, "pda": PROBABILISTIC}


@dataclass(frozen=True)
class AssociationSettings:
    """How a filter picks its measurement from a scan of several detections (docs/clutter.md).

    Every detection's innovation ``y_i`` against the prior, ``d_i^2 = y_i^T S^-1 y_i``, is
    validated when ``d_i^2 <= gamma = chi2_3(gate_probability)`` (the gate of probability
    P_G). ``NEAREST_NEIGHBOUR``: the EKF update with the validated detection of least d^2.
    ``PROBABILISTIC``: the PDAF (Bar-Shalom and Tse 1975; Bar-Shalom, Daum and Huang 2009,
    eqs. 7-13) with Poisson clutter of density lambda (``clutter_density``, per m x rad x rad;
    0: estimated each scan as m / V, the gate's count over its volume, the nonparametric PDAF):
    ``beta_i = P_D N_i / b``, ``beta_0 = (1 - P_D P_G) lambda / b``, ``b = (1 - P_D P_G) lambda + P_D sum_j N_j``,
    ``N_i = N(y_i; 0, S)``; ``x = x- + K sum_i beta_i y_i`` and
    ``P = beta_0 P- + (1 - beta_0) P_c + K (sum_i beta_i y_i y_i^T - y y^T) K^T`` with P_c the
    Joseph-form update. No validated detection: the prior is the estimate (a missed scan).
    Either way the detector's NIS is the nearest validated detection's d^2."""

    method: int
    gate_probability: float
    p_detect: float
    clutter_density: float

    @property
    def gate_threshold(self) -> float:
        return chi2_quantile(self.gate_probability, 3)


@dataclass(frozen=True)
class FilterSetup:
    """Everything numeric a filter run needs, as written to run.json's ``"filter"``.

    The filter holds ``x0``/``P0`` at sample ``start_index`` (time ``t0``) and processes the
    samples after it. ``R`` is in radians for the angles; each update's R is ``R`` (or the
    row's own sigmas) plus ``observer_sigma^2 H_r H_r^T`` when ``observer_sigma`` > 0.
    """

    start_index: int
    t0: float
    x0: FloatArray
    P0: FloatArray
    R: FloatArray
    sigma_w: float
    detector: DetectorSettings
    observer_sigma: float = 0.0  # the filter's model of white error in the observer position (m)
    turn: TurnModel | None = None  # the CT model's settings; None: constant velocity
    association: AssociationSettings | None = None  # None: the scan's measurement is the target's (z)
    max_speed: float = float("inf")  # |v| bound (m/s) each update's estimate is projected onto
    # A detection this long (s) after the last update restarts the track (models.restart_estimate).
    restart_after: float = float("inf")
    max_climb_rate: float = float("inf")  # |vz| bound (m/s) each update's estimate is projected onto

    def max_turn_rate(self) -> float:
        """The CT model's bound on |omega| (rad/s; inf for constant velocity or unbounded)."""
        return float("inf") if self.turn is None else self.turn.max_turn_rate


@dataclass
class FilterTrack:
    """Per-sample filter output, NaN (``maneuver`` False) where the filter has not run yet.

    ``q_scale[k]`` is the factor that multiplied base Q in the prediction *to* sample k;
    ``maneuver[k]`` is the detector's decision after the update at k.
    """

    x: FloatArray  # (T, 6) posterior state
    P: FloatArray  # (T, 6, 6) posterior covariance
    nis: FloatArray  # (T,)
    window_sum: FloatArray  # (T,)
    maneuver: np.ndarray  # (T,) bool
    q_scale: FloatArray  # (T,)
    threshold: float
    failed_at: int = -1  # sample where the filter failed (later rows stay NaN), -1 if it did not
    failed_reason: int = 0  # a FAILED_* code
    mode_probability: FloatArray | None = None  # (T, M) posterior mode probabilities of an IMM

    @property
    def failure(self) -> str:
        """Why the filter stopped ("" if it did not)."""
        return FAILURE_REASONS[self.failed_reason]

    @property
    def estimated(self) -> np.ndarray:
        """Rows holding a posterior estimate."""
        return np.isfinite(self.x[:, 0])


def empty_track(count: int, threshold: float) -> FilterTrack:
    return FilterTrack(
        x=np.full((count, DIM_X), np.nan),
        P=np.full((count, DIM_X, DIM_X), np.nan),
        nis=np.full(count, np.nan),
        window_sum=np.full(count, np.nan),
        maneuver=np.zeros(count, dtype=bool),
        q_scale=np.full(count, np.nan),
        threshold=threshold,
    )


@dataclass
class BatchTrack:
    """Per-run, per-sample output of ``N`` runs of one filter: ``(N, T, ...)`` arrays.

    Full covariances ``P`` are kept for the first ``P.shape[0]`` runs only (a 1000-run batch
    of 800 steps would otherwise hold 230 MB of them); ``nees`` is computed for every run.
    ``failed_at[n]`` is the sample at which run n's filter failed (non-finite state, singular
    innovation covariance), -1 if it did not; a failed run's later rows stay NaN.
    """

    x: FloatArray
    P: FloatArray
    nis: FloatArray
    window_sum: FloatArray
    maneuver: np.ndarray
    q_scale: FloatArray
    nees: FloatArray
    failed_at: np.ndarray
    threshold: float
    failed_reason: np.ndarray | None = None  # FAILED_* codes, (N,)
    mode_probability: FloatArray | None = None  # (N, T, M) posterior mode probabilities of an IMM

    def __post_init__(self) -> None:
        if self.failed_reason is None:
            self.failed_reason = np.zeros(self.failed_at.shape, dtype=np.int64)

    @classmethod
    def empty(cls, runs: int, steps: int, threshold: float, covariance_runs: int) -> BatchTrack:
        nan = np.nan
        return cls(
            x=np.full((runs, steps, DIM_X), nan),
            P=np.full((max(covariance_runs, 1), steps, DIM_X, DIM_X), nan),
            nis=np.full((runs, steps), nan),
            window_sum=np.full((runs, steps), nan),
            maneuver=np.zeros((runs, steps), dtype=bool),
            q_scale=np.full((runs, steps), nan),
            nees=np.full((runs, steps), nan),
            failed_at=np.full(runs, -1, dtype=np.int64),
            threshold=threshold,
        )

    @classmethod
    def stack(cls, tracks: list[FilterTrack], nees: list[FloatArray]) -> BatchTrack:
        """A batch from single-run tracks (the reference engine run once per run)."""
        return cls(
            x=np.stack([t.x for t in tracks]),
            P=np.stack([t.P for t in tracks]),
            nis=np.stack([t.nis for t in tracks]),
            window_sum=np.stack([t.window_sum for t in tracks]),
            maneuver=np.stack([t.maneuver for t in tracks]),
            q_scale=np.stack([t.q_scale for t in tracks]),
            nees=np.stack(nees),
            failed_at=np.array([t.failed_at for t in tracks], dtype=np.int64),
            failed_reason=np.array([t.failed_reason for t in tracks], dtype=np.int64),
            threshold=tracks[0].threshold,
            mode_probability=None
            if tracks[0].mode_probability is None
            else np.stack([typing.cast(FloatArray, t.mode_probability) for t in tracks]),
        )

    @property
    def runs(self) -> int:
        return int(self.x.shape[0])

    @property
    def reasons(self) -> np.ndarray:
        assert self.failed_reason is not None
        return self.failed_reason

    def run(self, i: int) -> FilterTrack:
        """Run ``i`` as a single-run track (its covariance must have been kept)."""
        if i >= self.P.shape[0]:
            raise IndexError(f"covariances of run {i} were not kept")
        return FilterTrack(
            self.x[i], self.P[i], self.nis[i], self.window_sum[i], self.maneuver[i], self.q_scale[i], self.threshold,
            int(self.failed_at[i]), int(self.reasons[i]),
            None if self.mode_probability is None else self.mode_probability[i],
        )  # fmt: skip


@dataclass(frozen=True)
class ImmSettings:
    """An interacting multiple model filter over EKFs that differ in their process noise
    ``sigma_w[j]`` and their motion model ``turns[j]`` (None: constant velocity; a
    :class:`TurnModel`: coordinated turn), Bar-Shalom, Li and Kirubarajan (2001), sec. 11.6.6
    and 11.7. With any CT model, every model's estimate is kept in the 7 CT states for
    mixing: a CV model's omega is 0 with variance 0 (:func:`augment_state`).

    ``transition[i, j]`` = P(model j at k | model i at k-1) (rows sum to 1);
    ``initial_probability[j]`` the mode probabilities at the start. The track's ``maneuver``
    flag is "the manoeuvre model's probability exceeds ``flag_probability``" (:attr:`high_model`) and its
    ``window_sum`` holds that probability, so the IMM's manoeuvre decisions are scored like a
    detector's.
    """

    sigma_w: tuple[float, ...]
    transition: tuple[tuple[float, ...], ...]
    initial_probability: tuple[float, ...]
    flag_probability: float = 0.5
    turns: tuple[TurnModel | None, ...] = ()  # per model; empty: every model constant velocity

    @property
    def models(self) -> int:
        return len(self.sigma_w)

    def turn(self, j: int) -> TurnModel | None:
        """Model j's CT settings (None: constant velocity)."""
        return self.turns[j] if self.turns else None

    @property
    def state_dim(self) -> int:
        """6 if every model is constant velocity, else 7 (the CT state, for mixing)."""
        return DIM_CT if any(turn is not None for turn in self.turns) else DIM_X

    def model_start(self, j: int, x0: FloatArray, P0: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Model j's starting estimate in :attr:`state_dim` states."""
        if self.state_dim == DIM_X:
            return x0, P0
        turn = self.turn(j)
        if turn is None or not turn.estimates_rate:
            return augment_state(x0, P0, 0.0, pinned_rate(turn))
        return augment_state(x0, P0, turn.initial_turn_rate_sigma**2)

    @property
    def high_model(self) -> int:
        """The manoeuvre model whose probability is the flag: the highest-noise model (the first
        of equals), among the CT models if there are any (a turn is what they are for)."""
        candidates = [j for j in range(self.models) if self.turn(j) is not None] or list(range(self.models))
        return max(candidates, key=lambda j: (self.sigma_w[j], -j))
