"""The filters a comparison runs: a scenario's ``filters:`` entries (or the default five)
resolved against its ``filter`` and ``detector`` sections into complete settings, and the
engine each runs on."""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass

from radar_ekf.filters.base import (
    ASSOCIATION_METHODS,
    NEAREST_NEIGHBOUR,
    AssociationSettings,
    ImmSettings,
    TurnModel,
)
from radar_ekf.filters.detector import DetectorSettings
from radar_ekf.scenario.filter_entries import (
    DEFAULT_INITIAL_TURN_RATE_SIGMA_DPS,
    DEFAULT_MAX_TURN_RATE_DPS,
    DEFAULT_TURN_RATE_NOISE_DPS2,
    DEFAULT_TURN_RATE_TIME_CONSTANT_S,
    Association,
    EkfFilter,
    FilterEntry,
    ImmFilter,
    ImmModel,
    PluginFilter,
    SpeedBound,
    TurnSettings,
    UkfFilter,
)
from radar_ekf.scenario.schema import Scenario, TrackConfig, radar_sigmas

DEFAULT_RHO = 0.8  # Bar-Shalom et al. 2001, sec. 11.2.2: effective window 1 / (1 - rho) = 5


def default_filters(scenario: Scenario) -> list[FilterEntry]:
    """The comparison a user asks first: fixed Q, the paper's chi-square window, the
    fading-memory alternative, a two-model IMM between the same two Q levels the adaptive EKF
    switches between (``sigma_w`` and ``sqrt(q_factor) sigma_w``), and the UKF with the
    paper's policy."""
    sigma_w = scenario.filter.sigma_w_mps2
    high = sigma_w * math.sqrt(scenario.detector.q_factor)
    return [
        EkfFilter(name="ekf-fixed", kind="ekf", q_policy="fixed"),
        EkfFilter(name="ekf-chi2", kind="ekf", q_policy="chi2_window"),
        EkfFilter(name="ekf-fading", kind="ekf", q_policy="fading_memory"),
        ImmFilter(
            name="imm",
            kind="imm",
            models=[ImmModel(name="quiet", sigma_w_mps2=sigma_w), ImmModel(name="manoeuvre", sigma_w_mps2=high)],
            transition=[[0.95, 0.05], [0.05, 0.95]],
            initial_probabilities=[0.9, 0.1],
        ),
        UkfFilter(name="ukf", kind="ukf", q_policy="chi2_window"),
    ]


@dataclass(frozen=True)
class ResolvedFilter:
    """A filter entry with every default filled in from the scenario."""

    name: str
    kind: str  # "ekf", "ukf" or "imm"
    q_policy: str  # "fixed", "chi2_window", "fading_memory"; "imm" for the IMM
    sigma_w: float
    detector: DetectorSettings
    imm: ImmSettings | None = None
    sigma_points: tuple[float, float, float] | None = None  # UKF (alpha, beta, kappa)
    model_names: tuple[str, ...] = ()
    turn: TurnModel | None = None  # an EKF on the coordinated-turn model
    plugin: str | None = None  # an installed plugin's name (kind "plugin")
    params: tuple[tuple[str, typing.Any], ...] = ()  # the plugin's params, in the file's order
    factory: typing.Any = None  # a plugin factory handed to the API directly (extra_filters)
    association: AssociationSettings | None = None  # picks from the scan; None: given the target's detection
    max_speed: float = math.inf  # the |v| bound of every updated estimate (m/s)
    restart_after: float = math.inf  # a detection this long after the last update restarts the track (s)
    max_climb_rate: float = math.inf  # the |vz| bound of every updated estimate (m/s)

    @property
    def decides(self) -> bool:
        """Whether the filter acts on a manoeuvre decision (detection delay and false alarms
        are reported for these only)."""
        return self.q_policy not in ("fixed", "plugin")

    def describe(self) -> str:
        """One line for tables: kind, policy and its numbers."""
        kind = self.kind.upper()
        d = self.detector
        if self.kind == "plugin":
            given = ", ".join(f"{k}={v!r}" for k, v in self.params)
            source = f"plugin {self.plugin!r}" if self.plugin else "a factory given to the API"
            return f"{source}{' (' + given + ')' if given else ''}, on the reference engine"
        if self.imm is not None:
            imm = self.imm
            levels = ", ".join(
                f"{name} {describe_motion(imm.sigma_w[j], imm.turn(j))}" for j, name in enumerate(self.model_names)
            )
            tail = "" if self.association is None else f", {describe_association(self.association)}"
            return f"IMM, {levels}{tail}{self._speed_bound()}"
        base = f"{kind}{'-CT' if self.turn else ''}, {describe_motion(self.sigma_w, self.turn)}"
        if self.association is not None:
            base = f"{base}, {describe_association(self.association)}"
        base += self._speed_bound()
        if self.q_policy == "fixed":
            return f"{base}, fixed Q"
        if self.q_policy == "chi2_window":
            return f"{base}, chi-square window L={d.window}, alpha={d.alpha:g}, Q x{d.q_factor:g}"
        return f"{base}, fading memory rho={d.rho:g}, alpha={d.alpha:g}, Q x{d.q_factor:g}"


    def _speed_bound(self) -> str:
        text = f", |v| <= {self.max_speed:g} m/s" if math.isfinite(self.max_speed) else ""
        text += f", |vz| <= {self.max_climb_rate:g} m/s" if math.isfinite(self.max_climb_rate) else ""
        return text + (f", restarted after {self.restart_after:g} s gaps" if math.isfinite(self.restart_after) else "")


def describe_motion(sigma_w: float, turn: TurnModel | None) -> str:
    """``sigma_w 0.1 m/s^2``, and for the CT model its turn-rate noise and prior too."""
    text = f"sigma_w {sigma_w:g} m/s^2"
    if turn is None:
        return text
    if turn.fixed_rate is not None:
        return f"turn at {math.degrees(turn.fixed_rate):+g} deg/s, {text}"
    noise, sigma0 = math.degrees(turn.turn_rate_noise), math.degrees(turn.initial_turn_rate_sigma)
    text = f"CT {text}, sigma_omega {noise:g} deg/s^2, omega0 sigma {sigma0:g} deg/s"
    if math.isfinite(turn.time_constant):
        text += f", tau {turn.time_constant:g} s"
    if math.isfinite(turn.max_turn_rate):
        text += f", |omega| <= {math.degrees(turn.max_turn_rate):.4g} deg/s"
    return text


def describe_association(association: AssociationSettings) -> str:
    """``PDA gate 0.99, P_D 1, lambda 94.2 /(m rad^2)`` or ``NN gate 0.99``."""
    gate = f"gate {association.gate_probability:g}"
    if association.method == NEAREST_NEIGHBOUR:
        return f"NN {gate}"
    density = "estimated" if association.clutter_density <= 0.0 else f"{association.clutter_density:.4g} /(m rad^2)"
    return f"PDA {gate}, P_D {association.p_detect:g}, lambda {density}"


def association_settings(scenario: Scenario | TrackConfig, entry: Association | None) -> AssociationSettings | None:
    """An entry's association with its defaults from the scenario: P_D from ``radar.p_detect``
    (1 for a track config), the density from ``radar.clutter``; ``estimated``, a density of 0 and
    a track config without one: 0, the kernels' code for the nonparametric PDAF (lambda = m / V)."""
    if entry is None:
        return None
    clutter = getattr(scenario.radar, "clutter", None)
    if entry.clutter_density == "estimated":
        density = 0.0
    elif entry.clutter_density is not None:
        density = float(entry.clutter_density)
    else:
        density = 0.0 if clutter is None else clutter.density(radar_sigmas(scenario.radar))
    p_detect = getattr(scenario.radar, "p_detect", 1.0) if entry.p_detect is None else entry.p_detect
    return AssociationSettings(ASSOCIATION_METHODS[entry.method], entry.gate_probability, p_detect, density)


def turn_model(entry: TurnSettings, motion: str, bounded: bool = True) -> TurnModel | None:
    """The CT settings of an entry (its defaults filled in, degrees to radians), None for CV;
    ``bounded`` False: the random walk without bounds (a picture's trackers, which refuse the
    relaxation and bound keys: scenario/unused_keys.py)."""
    if motion == "fixed_turn":
        rate = getattr(entry, "turn_rate_dps", None)
        assert rate is not None  # scenario/unused_keys.turn_problems
        return TurnModel(0.0, 0.0, fixed_rate=math.radians(rate))
    if motion != "ct":
        return None
    noise = DEFAULT_TURN_RATE_NOISE_DPS2 if entry.turn_rate_noise_dps2 is None else entry.turn_rate_noise_dps2
    sigma0 = (
        DEFAULT_INITIAL_TURN_RATE_SIGMA_DPS
        if entry.initial_turn_rate_sigma_dps is None
        else entry.initial_turn_rate_sigma_dps
    )
    if not bounded:
        return TurnModel(math.radians(noise), math.radians(sigma0))
    tau = entry.turn_rate_time_constant_s
    tau = DEFAULT_TURN_RATE_TIME_CONSTANT_S if tau is None else tau
    max_rate = DEFAULT_MAX_TURN_RATE_DPS if entry.max_turn_rate_dps is None else entry.max_turn_rate_dps
    return TurnModel(math.radians(noise), math.radians(sigma0), float(tau), math.radians(max_rate))


def imm_settings(models: typing.Sequence[ImmModel], transition: typing.Sequence[typing.Sequence[float]],
                 initial: typing.Sequence[float], flag_probability: float = 0.5,
                 bounded: bool = True) -> ImmSettings:  # fmt: skip
    """An IMM's settings from its entry's models (each one's noise and motion, degrees to
    radians; ``bounded``: as :func:`turn_model`'s)."""
    return ImmSettings(
        sigma_w=tuple(m.sigma_w_mps2 for m in models),
        transition=tuple(tuple(row) for row in transition),
        initial_probability=tuple(initial),
        flag_probability=flag_probability,
        turns=tuple(turn_model(m, m.motion, bounded) for m in models),
    )


def resolve_filter(scenario: Scenario, entry: FilterEntry) -> ResolvedFilter:
    """Fill an entry's unset parameters from the scenario's ``filter`` and ``detector``."""
    det = scenario.detector
    if isinstance(entry, PluginFilter):
        detector = DetectorSettings.sliding(det.window, det.alpha, det.q_factor, adapt=False)
        return ResolvedFilter(
            entry.name, "plugin", "plugin", scenario.filter.sigma_w_mps2, detector,
            plugin=entry.plugin, params=tuple(entry.params.items()),
        )  # fmt: skip
    if isinstance(entry, ImmFilter):
        imm = imm_settings(entry.models, entry.transition, entry.initial_probabilities, entry.flag_probability)
        # The setup's detector is unused by the IMM; a fixed window detector keeps it complete.
        detector = DetectorSettings.sliding(det.window, det.alpha, 1.0, adapt=False)
        return ResolvedFilter(
            entry.name,
            "imm",
            "imm",
            min(imm.sigma_w),
            detector,
            imm=imm,
            model_names=tuple(m.name for m in entry.models),
            association=association_settings(scenario, entry.association),
            max_speed=speed_bound(entry),
            restart_after=restart_gap(entry),
            max_climb_rate=climb_bound(entry),
        )
    alpha = det.alpha if entry.alpha is None else entry.alpha
    q_factor = det.q_factor if entry.q_factor is None else entry.q_factor
    if entry.q_policy == "fading_memory":
        rho = DEFAULT_RHO if entry.rho is None else entry.rho
        detector = DetectorSettings.fading(rho, alpha, q_factor, adapt=True)
    else:
        window = det.window if entry.window is None else entry.window
        detector = DetectorSettings.sliding(window, alpha, q_factor, adapt=entry.q_policy == "chi2_window")
    sigma_w = scenario.filter.sigma_w_mps2 if entry.sigma_w_mps2 is None else entry.sigma_w_mps2
    points = None
    if isinstance(entry, UkfFilter):
        sp = entry.sigma_points
        points = (sp.alpha, sp.beta, sp.kappa)
    turn = turn_model(entry, entry.motion) if isinstance(entry, EkfFilter) else None
    association = association_settings(scenario, entry.association) if isinstance(entry, EkfFilter) else None
    return ResolvedFilter(entry.name, entry.kind, entry.q_policy, sigma_w, detector, sigma_points=points, turn=turn,
                          association=association, max_speed=speed_bound(entry),
                          restart_after=restart_gap(entry), max_climb_rate=climb_bound(entry))  # fmt: skip


def speed_bound(entry: SpeedBound) -> float:
    """An entry's ``max_speed_mps``, inf when unset."""
    return math.inf if entry.max_speed_mps is None else float(entry.max_speed_mps)


def climb_bound(entry: SpeedBound) -> float:
    """An entry's ``max_climb_rate_mps``, inf when unset."""
    return math.inf if entry.max_climb_rate_mps is None else float(entry.max_climb_rate_mps)


def restart_gap(entry: SpeedBound) -> float:
    """An entry's ``restart_after_s``, inf when unset."""
    return math.inf if entry.restart_after_s is None else float(entry.restart_after_s)


def resolved_filters(scenario: Scenario) -> list[ResolvedFilter]:
    return [resolve_filter(scenario, e) for e in (scenario.filters or default_filters(scenario))]


def plugin_filter(scenario: Scenario, name: str, factory: typing.Any) -> ResolvedFilter:
    """A factory handed to the API (``compare_filters(extra_filters={name: factory})``) as a
    filter of the comparison, with empty ``params``."""
    det = scenario.detector
    detector = DetectorSettings.sliding(det.window, det.alpha, det.q_factor, adapt=False)
    return ResolvedFilter(name, "plugin", "plugin", scenario.filter.sigma_w_mps2, detector, factory=factory)


def engine_for(resolved: ResolvedFilter, engine: str) -> str:
    """The engine a filter runs on: the one asked for (every built-in filter has both), but
    the reference engine for a plugin (Python code of its own)."""
    return "filterpy" if resolved.kind == "plugin" else engine
