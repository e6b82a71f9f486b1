"""Keys that do nothing are refused: a setting that the method, model, policy or section chosen
beside it does not use is a mistake (a PDA setting left on a nearest-neighbour tracker, a CT
parameter on a CV filter), never a silent no-op. Each check gives ``(dotted path, expectation)``
for the keys written that are not used; a key left to its default is never one of them."""

from __future__ import annotations

from radar_ekf.scenario.filter_entries import (
    ASSOCIATION_KEYS,
    Association,
    EkfFilter,
    ImmModel,
    SinglePolicy,
    SpeedBound,
    TurnSettings,
)
from radar_ekf.scenario.schema import TrackConfig


def turn_problems(entry: EkfFilter | ImmModel, here: str) -> list[tuple[str, str]]:
    """The CT model's parameters on an entry of another motion, and a fixed turn's rate: given
    with ``fixed_turn``, on no other."""
    rate = getattr(entry, "turn_rate_dps", None)
    problems = []
    if entry.motion == "fixed_turn" and rate is None:
        problems.append((f"{here}.turn_rate_dps", "expected the turn's rate in deg/s with motion fixed_turn"))
    elif entry.motion == "fixed_turn" and rate == 0.0:
        problems.append((f"{here}.turn_rate_dps", "expected a rate other than 0 (a turn at 0 deg/s is motion cv)"))
    elif entry.motion != "fixed_turn" and rate is not None:
        problems.append((f"{here}.turn_rate_dps", f"only used with motion fixed_turn (this one's is {entry.motion})"))
    if entry.motion == "ct":
        return problems
    return problems + [
        (f"{here}.{key}", f"only used with motion ct (this one's is {entry.motion})")
        for key in TURN_KEYS
        if getattr(entry, key) is not None
    ]


TURN_KEYS = ("turn_rate_noise_dps2", "initial_turn_rate_sigma_dps", "turn_rate_time_constant_s", "max_turn_rate_dps")
BOUND_KEYS = ("turn_rate_time_constant_s", "max_turn_rate_dps")  # the single-target filters' only


def picture_turn_problems(entry: TurnSettings, here: str) -> list[tuple[str, str]]:
    """The turn rate's relaxation and bound, and a fixed-rate turn model, on a picture's tracker:
    its CT model is the random walk, unbounded (a track that leaves its detections is deleted,
    tracking/logic.py), and its engines have no fixed-rate model."""
    problems = [
        (f"{here}.{key}", "only used by a single-target filter (a picture's CT tracks: the unbounded random walk)")
        for key in BOUND_KEYS
        if getattr(entry, key) is not None
    ]
    if getattr(entry, "motion", "cv") == "fixed_turn":
        problems.append((f"{here}.motion", "expected cv or ct: fixed_turn is a single-target IMM's model only"))
    return problems


def restart_problems(
    entry: SpeedBound, association: Association | None, here: str, scan_period: float
) -> list[tuple[str, str]]:
    """A climb-rate bound below the speed bound (equal, their rows are one); a restart after a
    gap longer than the scan period (shorter, every detection would restart the track), with
    the speed bound (its velocity prior, models.restart_estimate) and no association (which of
    a scan's detections would start the track is not known)."""
    climb, speed = entry.max_climb_rate_mps, entry.max_speed_mps
    if climb is not None and speed is not None and climb >= speed:
        return [(f"{here}.max_climb_rate_mps", f"expected less than max_speed_mps ({speed:g}), got {climb:g}")]
    if entry.restart_after_s is None:
        return []
    if entry.restart_after_s <= scan_period:
        return [(f"{here}.restart_after_s", f"expected more than the scan period radar.dt_s ({scan_period:g} s)")]
    if association is not None:
        return [(f"{here}.restart_after_s", "not used with an association (a restart needs the target's detection)")]
    if entry.max_speed_mps is None:
        return [(f"{here}.restart_after_s", "needs max_speed_mps on the same entry (the restarted velocity's prior)")]
    return []


def policy_problems(entry: SinglePolicy, here: str) -> list[tuple[str, str]]:
    """A Q policy's parameters on an entry of another policy."""
    problems: list[tuple[str, str]] = []
    if entry.window is not None and entry.q_policy != "chi2_window":
        problems.append((f"{here}.window", f"only used with q_policy chi2_window (this filter's is {entry.q_policy})"))
    if entry.rho is not None and entry.q_policy != "fading_memory":
        problems.append((f"{here}.rho", f"only used with q_policy fading_memory (this filter's is {entry.q_policy})"))
    if entry.q_factor is not None and entry.q_policy == "fixed":
        problems.append((f"{here}.q_factor", "not used with q_policy fixed (Q never changes)"))
    return problems


def association_problems(association: Association | None, here: str) -> list[tuple[str, str]]:
    """A PDA-only key (the P_D and the clutter density the PDAF assumes) on a nearest-neighbour
    association, which takes the nearest validated detection whatever they are."""
    if association is None:
        return []
    method = association.method
    problems = []
    for key in Association.model_fields:
        if key not in ASSOCIATION_KEYS[method] and getattr(association, key) is not None:
            users = " or ".join(m for m, keys in ASSOCIATION_KEYS.items() if key in keys)
            problems.append((f"{here}.{key}", f"only used with method {users} (this association's is {method})"))
    return problems


def track_config_problems(config: TrackConfig) -> list[tuple[str, str]]:
    """A track config's keys that ``radar-ekf track`` does not use: the sample time (the times
    come from the measurement file) and a PDA-only key on a nearest-neighbour association."""
    problems = association_problems(config.association, "association")
    if config.radar.dt_s is not None:
        problems.insert(0, ("radar.dt_s", "not used by a track config: the times come from the measurement file"))
    return problems
