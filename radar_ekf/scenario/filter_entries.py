"""The ``filters:`` entries of a scenario (``radar-ekf compare``): EKF, UKF and IMM, each
with its Q policy, motion model and parameters, and installed plugins; unset parameters come from the scenario's
``filter`` and ``detector`` sections (experiments/filter_choice.py)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from radar_ekf.scenario.fields import StrictModel, one_error

FilterName = Annotated[
    str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,39}$", description="a label for tables and plots")
]


Probability = Annotated[float, Field(ge=0.0, le=1.0)]


ProcessSigma = Annotated[float, Field(gt=0.0, le=1e4)]


QPolicy = Literal["fixed", "chi2_window", "fading_memory"]


class SinglePolicy(StrictModel):
    """What an EKF or UKF entry shares: its Q policy and the policy's parameters. Unset
    parameters come from the scenario's ``detector`` and ``filter`` sections.

    ``fixed``: Q never changes (the paper's window detector still runs, to show what it would
    have said). ``chi2_window``: the paper's sliding window of ``window`` NIS values against
    ``chi2.ppf(1 - alpha, 3 L)``. ``fading_memory``: ``D = rho D + NIS`` against
    ``chi2.ppf(1 - alpha, 3 (1 + rho) / (1 - rho)) / (1 + rho)`` (Bar-Shalom et al. 2001,
    sec. 11.2.2). While the statistic is at or above its threshold the next prediction uses
    ``q_factor * Q``.
    """

    name: FilterName
    q_policy: QPolicy = "chi2_window"
    sigma_w_mps2: ProcessSigma | None = Field(default=None, description="default: filter.sigma_w_mps2")
    window: int | None = Field(default=None, ge=1, le=1000, description="chi2_window only; default detector.window")
    rho: float | None = Field(default=None, ge=0.05, le=0.99, description="fading_memory only; default 0.8")
    alpha: float | None = Field(default=None, ge=1e-12, lt=1.0, description="default: detector.alpha")
    q_factor: float | None = Field(default=None, ge=1.0, le=1e8, description="default: detector.q_factor")


Motion = Literal["cv", "ct"]


DEFAULT_TURN_RATE_NOISE_DPS2 = 0.3
DEFAULT_INITIAL_TURN_RATE_SIGMA_DPS = 3.0
# An airliner's turns are rate-one (3 deg/s) or gentler; 6 deg/s is twice that, a fighter's
# sustained rate at 400 m/s (43 m/s^2, 4.4 g) and the fastest of s2-random-turn's turns.
DEFAULT_MAX_TURN_RATE_DPS = 6.0
# A turn lasts tens of seconds (a 90-degree rate-one turn: 30 s); the turn rate forgets over a
# minute, so a coasted track does not integrate an old turn for minutes.
DEFAULT_TURN_RATE_TIME_CONSTANT_S = 60.0


class TurnSettings(StrictModel):
    """The nearly-coordinated-turn (CT) model's two parameters (docs/model.md, "Coordinated
    turn"): the turn-rate random walk and the prior of omega at t0 (mean 0). Defaults: a turn
    rate that drifts by 0.3 deg/s in a second at 1 sigma (about 1 deg/s over 10 s: a "nearly
    constant" turn), and a standard-rate turn (3 deg/s, a 2-minute circle) as one sigma of the
    unknown rate at the start."""

    turn_rate_noise_dps2: float | None = Field(
        default=None,
        gt=0.0,
        le=1e4,
        description="ct only: sigma_omega of the turn-rate random walk, deg/s^2 "
        f"(default {DEFAULT_TURN_RATE_NOISE_DPS2:g})",
    )
    initial_turn_rate_sigma_dps: float | None = Field(
        default=None,
        gt=0.0,
        le=1e4,
        description="ct only: prior sigma of the turn rate at t0, deg/s "
        f"(default {DEFAULT_INITIAL_TURN_RATE_SIGMA_DPS:g})",
    )
    turn_rate_time_constant_s: float | None = Field(
        default=None,
        gt=0.0,
        le=1e9,
        description="ct only: tau of the turn rate's relaxation to 0, omega' = exp(-dt/tau) omega, s "
        f"(default {DEFAULT_TURN_RATE_TIME_CONSTANT_S:g})",
    )
    max_turn_rate_dps: float | None = Field(
        default=None,
        gt=0.0,
        le=360.0,
        description="ct only: the bound on |omega| each estimate is projected onto, deg/s "
        f"(default {DEFAULT_MAX_TURN_RATE_DPS:g})",
    )


class SpeedBound(StrictModel):
    """Bounds on the estimate's speed and climb rate (docs/model.md, "Bounds on the estimate"),
    and the gap after which a detection restarts the track (docs/model.md, "Restart after a
    gap"), whose velocity prior the speed bound gives."""

    max_speed_mps: float | None = Field(
        default=None,
        gt=0.0,
        le=1e5,
        description="the bound on |v| each updated estimate is projected onto, m/s (default: none)",
    )
    max_climb_rate_mps: float | None = Field(
        default=None,
        gt=0.0,
        le=1e5,
        description="the bound on |vz| each updated estimate is projected onto, m/s (default: none)",
    )
    restart_after_s: float | None = Field(
        default=None,
        gt=0.0,
        le=1e9,
        description="a detection this long after the last update restarts the track at it, s (default: never; "
        "needs max_speed_mps)",
    )


AssumedDensity = Annotated[
    Annotated[float, Field(ge=0.0, le=1e12)] | Literal["estimated"], one_error("a number >= 0 or 'estimated'")
]


ASSOCIATION_KEYS: dict[str, tuple[str, ...]] = {  # the keys each method uses (scenario/unused_keys.py)
    "nn": ("method", "gate_probability"),
    "pda": ("method", "gate_probability", "p_detect", "clutter_density"),
}


class Association(StrictModel):
    """How a tracker picks its measurement from a scan of several detections (docs/clutter.md):
    a validation gate of probability ``gate_probability`` (P_G) around the predicted measurement,
    then the nearest validated detection (``nn``) or the probabilistic data association filter
    (``pda``, Bar-Shalom and Tse 1975) with the clutter density and P_D it assumes. A PDA-only key
    on ``nn`` is refused (:data:`ASSOCIATION_KEYS`)."""

    method: Literal["nn", "pda"]
    gate_probability: float = Field(default=0.99, gt=0.0, lt=1.0, description="P_G: the gate chi2_3(P_G)")
    p_detect: float | None = Field(
        default=None, gt=0.0, le=1.0, description="pda only: P_D assumed; default radar.p_detect"
    )
    clutter_density: AssumedDensity | None = Field(
        default=None,
        description="pda only: the clutter density assumed, false alarms per m x rad x rad; default the scenario's "
        "(radar.clutter); estimated: each scan's count in the gate over its volume (nonparametric PDAF)",
    )


class EkfFilter(SinglePolicy, TurnSettings, SpeedBound):
    """filterpy's ExtendedKalmanFilter (or the fast engine's equal) with a Q policy, on the
    constant-velocity model (``motion: cv``, MODEL.md) or the coordinated-turn model (``ct``),
    whose Q the policy scales whole; with ``association``, a tracker that picks its measurement
    from the scan (nearest neighbour or PDA); without, it is given the target's own detection."""

    kind: Literal["ekf"]
    motion: Motion = Field(default="cv", description="cv: constant velocity; ct: coordinated turn")
    association: Association | None = Field(
        default=None, description="gate and association in clutter; none: the target's own detection is used"
    )


class SigmaPoints(StrictModel):
    """Merwe's scaled sigma points: ``lambda = alpha^2 (n + kappa) - n`` (Wan and van der Merwe 2000)."""

    alpha: float = Field(default=0.5, gt=0.0, le=1.0)
    beta: float = Field(default=2.0, ge=0.0, le=10.0)
    kappa: float = Field(default=0.0, ge=-5.0, le=10.0)


class UkfFilter(SinglePolicy, SpeedBound):
    """filterpy's UnscentedKalmanFilter with the same h, a bearing-aware residual and mean."""

    kind: Literal["ukf"]
    sigma_points: SigmaPoints = Field(default_factory=SigmaPoints)


ImmMotion = Literal["cv", "ct", "fixed_turn"]


class ImmModel(TurnSettings):
    """One model of an IMM: constant velocity, the coordinated turn with omega estimated, or a
    turn at a known rate (``fixed_turn``, ``turn_rate_dps``: the left and right turn models of
    Bar-Shalom et al. 2001, sec. 11.7.3)."""

    name: FilterName
    sigma_w_mps2: ProcessSigma
    motion: ImmMotion = Field(
        default="cv", description="cv: constant velocity; ct: coordinated turn; fixed_turn: a turn at turn_rate_dps"
    )
    turn_rate_dps: float | None = Field(
        default=None,
        ge=-30.0,
        le=30.0,
        description="fixed_turn only: the turn's rate, deg/s, positive clockwise (a right turn), negative left",
    )


class ImmFilter(SpeedBound):
    """An interacting multiple model filter over EKFs that differ in their process noise and
    motion model, constant velocity or coordinated turn (Bar-Shalom et al. 2001, sec. 11.6.6
    and 11.7). ``transition[i][j]`` is the probability of switching from model i to model j
    in one sample (rows sum to 1)."""

    name: FilterName
    kind: Literal["imm"]
    models: list[ImmModel] = Field(min_length=1, max_length=10)
    transition: list[list[Probability]] = Field(min_length=1, max_length=10)
    initial_probabilities: list[Probability] = Field(min_length=1, max_length=10)
    flag_probability: float = Field(
        default=0.5,
        gt=0.0,
        lt=1.0,
        description="the manoeuvre model (the highest-noise CT model, else the highest-noise one) above this is a flag",
    )
    association: Association | None = Field(
        default=None, description="gate and association in clutter (pda: the IMM-PDAF); none: the target's detection"
    )


PluginParameter = Annotated[
    Annotated[float, Field(allow_inf_nan=False)] | int | bool | str, one_error("a number, true or false, or a string")
]


class PluginFilter(StrictModel):
    """A filter from an installed package: the factory it registered under the entry-point
    group ``radar_ekf.filters`` (docs/plugins.md), called with the run's setup and ``params``.
    Only an installed plugin's name can be given, never an import path: a scenario file is data."""

    name: FilterName
    kind: Literal["plugin"]
    plugin: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$", description="an installed plugin's name")
    params: dict[str, PluginParameter] = Field(default_factory=dict, description="passed to the factory as given")


FilterEntry = Annotated[EkfFilter | UkfFilter | ImmFilter | PluginFilter, Field(discriminator="kind")]


FILTER_KINDS = ("ekf", "imm", "plugin", "ukf")
