"""The trackers of a picture of many targets (``trackers:``) and the radar's surveillance clutter
their costs weigh detections against: each entry's association (GNN, JPDA, the MHT, or the
truth-association yardstick), its filter, gate and track logic, and the checks that span fields
(scenario/picture.py reads them as part of a picture or of a plot file's tracking config)."""

from __future__ import annotations

import math
import typing
from typing import Literal

from pydantic import Field, model_validator

from radar_ekf.scenario.clutter import MAX_DETECTIONS_PER_SCAN
from radar_ekf.scenario.fields import StrictModel
from radar_ekf.scenario.filter_entries import ImmModel, Motion, Probability, TurnSettings
from radar_ekf.scenario.problems import imm_matrix_problems
from radar_ekf.scenario.schema import Radar
from radar_ekf.scenario.unused_keys import picture_turn_problems, turn_problems


class SurveillanceClutter(StrictModel):
    """False alarms uniform over the radar's surveillance region (module docstring)."""

    per_scan: float = Field(ge=0.0, le=MAX_DETECTIONS_PER_SCAN, description="mean false alarms a scan")
    max_elevation_deg: float = Field(default=30.0, gt=-10.0, le=90.0, description="the region's top, deg")


class PictureRadar(Radar):
    clutter: SurveillanceClutter | None = Field(  # type: ignore[assignment]
        default=None, description="false alarms over the surveillance region; none: no clutter"
    )


class Confirmation(StrictModel):
    """M of N: a tentative track is confirmed at ``hits`` hits in its last ``scans`` scans. The
    two detections that start a track are its first two hits, so M is 3 at least: a smaller M
    would confirm every pair the speed gate lets through."""

    hits: int = Field(default=3, ge=3, le=62)
    scans: int = Field(default=4, ge=1, le=62)


class ScoreSettings(StrictModel):
    """The sequential track score's densities and error probabilities (tracking/logic.py;
    Blackman and Popoli 1999, ch. 6). Its P_D and false-alarm density are the radar's."""

    new_target_density: float = Field(default=1e-7, gt=0.0, le=1e3, description="beta_NT, per m rad^2")
    false_confirmation: float = Field(default=1e-4, gt=0.0, lt=0.5, description="P_FC: a false track confirmed")
    true_deletion: float = Field(default=1e-3, gt=0.0, lt=0.5, description="P_TM: a true track deleted")
    score_drop: float = Field(default=10.0, gt=0.0, le=1e4, description="a confirmed track's fall below its best")


class TrackImm(StrictModel):
    """Each track an interacting multiple model filter (filters/reference/track_imm.py): its
    models, CV or CT each with its own process noise, as a ``filters:`` IMM entry's, the
    transition matrix ``transition[i][j]`` = P(model j | model i) a scan, and the mode
    probabilities a new track starts with."""

    models: list[ImmModel] = Field(min_length=1, max_length=10)
    transition: list[list[Probability]] = Field(min_length=1, max_length=10)
    initial_probabilities: list[Probability] = Field(min_length=1, max_length=10)


class MhtSettings(StrictModel):
    """The track-oriented MHT's pruning (tracking/mht.py): decisions older than ``n_scan`` scans
    made final, at most ``max_branches`` hypotheses a track (those in one of its cluster's
    ``k_best`` global hypotheses first), and the branch and bound of a cluster's hypotheses
    stopped at ``max_search_nodes`` (the best found so far kept, counted); ``death_probability``
    the probability, each scan, that a target leaves the picture (the prior of the hypothesis
    that it did). The defaults of
    branches and hypotheses are MATLAB trackerTOMHT's; N = 3 is Blackman's (2004) usual one."""

    n_scan: int = Field(default=3, ge=1, le=20, description="scans after which a decision is final")
    max_branches: int = Field(default=3, ge=1, le=100, description="hypotheses a track keeps")
    k_best: int = Field(default=5, ge=1, le=100, description="a cluster's global hypotheses the cap keeps")
    max_search_nodes: int = Field(default=100_000, ge=100, le=100_000_000, description="a cluster's search, at most")
    death_probability: float = Field(default=1e-3, gt=0.0, lt=0.5,
                                     description="each scan's probability that a target leaves")  # fmt: skip


class TrackerEntry(TurnSettings):
    """One tracker of a picture: global nearest neighbour (``gnn``), JPDA (``jpda``, with
    ``hit_threshold``, ``max_joint_events`` and ``k_best_events``), the track-oriented MHT (``mht``, with its
    ``mht`` pruning; its logic the score), or the yardstick handed each target's own
    detections (``truth``), with its filter (an EKF per track, CV or CT as
    ``filters:`` entries' ``motion`` and turn settings, whose Q is fixed or raised by a
    manoeuvre detector per track, as their ``q_policy``; or an IMM per track, ``imm``), gate and
    track logic: M of N
    (``logic: history``, ``confirm`` and ``delete_misses``) or the track score (``logic:
    score``, ``score``), and either may delete a track whose position sigma passes
    ``delete_sigma_m``."""

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    association: Literal["gnn", "jpda", "mht", "truth"] = Field(
        default="gnn", description="gnn: one assignment a scan; jpda: gated detections weighed; mht: hypotheses "
        "over the last scans; truth: the yardstick",
    )  # fmt: skip
    mht: MhtSettings = Field(default_factory=MhtSettings, description="mht: its pruning")
    hit_threshold: float = Field(default=0.2, gt=0.0, le=1.0, description="jpda: the association probability of a hit")
    max_joint_events: int = Field(default=10_000, ge=1, le=10_000_000,
                                  description="jpda: a cluster's joint events enumerated exactly, at most")  # fmt: skip
    k_best_events: int = Field(default=100, ge=1, le=10_000,
                               description="jpda: a larger cluster's most probable events kept (Murty)")  # fmt: skip
    sigma_w_mps2: float = Field(default=2.0, gt=0.0, le=1e4, description="each track's CV process noise")
    motion: Motion = Field(default="cv", description="each track's model: cv, or ct (coordinated turn)")
    gate_probability: float = Field(default=0.999, gt=0.5, lt=1.0, description="the NIS gate, chi2_3 quantile")
    q_policy: Literal["fixed", "chi2_window", "fading_memory"] = Field(
        default="fixed", description="each track's Q: fixed, or raised by its manoeuvre detector"
    )
    window: int = Field(default=5, ge=1, le=1000, description="chi2_window: L, NIS values in the window")
    rho: float = Field(default=0.8, ge=0.05, le=0.99, description="fading_memory: D = rho D + NIS")
    alpha: float = Field(default=0.01, ge=1e-12, lt=1.0, description="the detector's false-alarm probability")
    q_factor: float = Field(default=10.0, ge=1.0, le=1e8, description="Q multiplier while manoeuvring")
    imm: TrackImm | None = Field(default=None, description="each track an IMM of these models; none: one EKF")
    logic: Literal["history", "score"] = Field(
        default="history",
        description="M of N, or the track score (the MHT's, whose hypotheses are weighed by their scores)",
    )

    @model_validator(mode="before")
    @classmethod
    def _mht_scores(cls, data: typing.Any) -> typing.Any:
        """The MHT's track logic is the score (its hypotheses are weighed by it): ``logic``
        unwritten on an MHT entry is ``score``, and ``history`` is refused (tracker_problems)."""
        if isinstance(data, dict) and data.get("association") == "mht" and "logic" not in data:
            return {**data, "logic": "score"}
        return data

    confirm: Confirmation = Field(default_factory=Confirmation)
    delete_misses: int = Field(default=3, ge=1, le=1000, description="misses in a row that delete a confirmed track")
    score: ScoreSettings = Field(default_factory=ScoreSettings)
    delete_sigma_m: float | None = Field(default=None, gt=0.0, le=1e8, description="sqrt(trace P_pos) that deletes")
    max_speed_mps: float = Field(default=400.0, gt=0.0, le=1e4, description="two-point initiation's speed bound")
    max_tracks: int = Field(default=200, ge=1, le=10_000, description="live tracks at once")


FALLBACK_DENSITY = 1e-12  # per m rad^2: the false-alarm density a tracker is given by a radar without clutter


def false_alarm_density(radar: PictureRadar) -> float:
    """beta_FA, the false alarms per m rad^2 of (range, bearing, elevation) that the trackers'
    costs and track score weigh detections against: the clutter's mean a scan over the
    surveillance region's volume (``max_range_m`` x 2 pi x the elevation span, in m rad^2), or
    :data:`FALLBACK_DENSITY` without clutter."""
    coverage = radar.coverage
    if radar.clutter is None or coverage is None or coverage.max_range_m is None:
        return FALLBACK_DENSITY
    span = math.radians(radar.clutter.max_elevation_deg - coverage.min_elevation_deg)
    return max(radar.clutter.per_scan / (coverage.max_range_m * 2.0 * math.pi * span), FALLBACK_DENSITY)


def tracker_problems(trackers: typing.Sequence[TrackerEntry], radar: PictureRadar) -> list[tuple[str, str]]:
    """An M of N with M > N, two trackers of one name, and a track score that could not
    work: without clutter (its false-alarm density would be the fallback's, and every pair a
    confirmed track), or with a new-target density that confirms a lone detection."""
    problems = []
    names = [entry.name for entry in trackers]
    for i, entry in enumerate(trackers):
        if entry.logic == "score":
            problems += _score_problems(f"trackers[{i}]", entry, radar)
        if entry.confirm.hits > entry.confirm.scans:
            problems.append((f"trackers[{i}].confirm.hits", f"expected at most confirm.scans = "
                             f"{entry.confirm.scans} (M of N), got {entry.confirm.hits}"))  # fmt: skip
        problems += picture_turn_problems(entry, f"trackers[{i}]")
        if entry.imm is not None:
            problems += _imm_problems(f"trackers[{i}]", entry, entry.imm)
            for m, model in enumerate(entry.imm.models):
                problems += picture_turn_problems(model, f"trackers[{i}].imm.models[{m}]")
        if entry.association == "mht":
            problems += _mht_problems(f"trackers[{i}]", entry)
        elif "mht" in entry.model_fields_set:
            problems.append((f"trackers[{i}].mht", f"only used with association mht (this one's is "
                             f"{entry.association})"))  # fmt: skip
        for key in ("hit_threshold", "max_joint_events", "k_best_events"):
            if key in entry.model_fields_set and entry.association != "jpda":
                problems.append((f"trackers[{i}].{key}", f"only used with association jpda (this one's is "
                                 f"{entry.association})"))  # fmt: skip
        if names.index(entry.name) != i:
            problems.append((f"trackers[{i}].name", f"expected a name no other tracker has, got {entry.name!r}"))
    return problems


def _mht_problems(here: str, entry: TrackerEntry) -> list[tuple[str, str]]:
    """The MHT as built: its hypotheses weighed by their scores, an EKF of fixed Q or an IMM
    each (a Q policy's detector per hypothesis is not built)."""
    if entry.logic != "score":
        return [(f"{here}.logic", "expected score with association mht: its hypotheses are weighed by their "
                 "track scores")]  # fmt: skip
    if entry.q_policy != "fixed":
        return [(f"{here}.q_policy", "expected fixed with association mht: a manoeuvre detector per hypothesis is "
                 "not built yet")]  # fmt: skip
    return []


def _imm_problems(here: str, entry: TrackerEntry, imm: TrackImm) -> list[tuple[str, str]]:
    """An IMM per track: its matrices, its models' turn keys, and none of the single filter's
    keys beside it (each model has its own noise and motion; its mode probabilities are its
    response to a manoeuvre, so no Q policy)."""
    problems = imm_matrix_problems(f"{here}.imm", len(imm.models), imm.transition, imm.initial_probabilities)
    names = [m.name for m in imm.models]
    if len(set(names)) != len(names):
        problems.append((f"{here}.imm.models", "expected distinct model names"))
    for m, model in enumerate(imm.models):
        problems += turn_problems(model, f"{here}.imm.models[{m}]")
    single = {"motion": "cv", "q_policy": "fixed", "turn_rate_noise_dps2": None, "initial_turn_rate_sigma_dps": None,
              "turn_rate_time_constant_s": None, "max_turn_rate_dps": None}
    for key in ("sigma_w_mps2", "window", "rho", "alpha", "q_factor", *single):
        if key in entry.model_fields_set and (key not in single or getattr(entry, key) != single[key]):
            problems.append((f"{here}.{key}", "only used without imm (each IMM model has its own noise and motion)"))
    return problems


def _score_problems(here: str, entry: TrackerEntry, radar: PictureRadar) -> list[tuple[str, str]]:
    if radar.clutter is None or radar.clutter.per_scan <= 0.0:
        return [(f"{here}.logic", "expected radar.clutter: {per_scan: N > 0} with logic: score, whose score weighs "
                 "each detection against the false-alarm density")]  # fmt: skip
    if clutter_problems(radar):
        return []  # the region's own problem says it; the density needs the region
    score = entry.score
    most = false_alarm_density(radar) * (1.0 - score.true_deletion) / score.false_confirmation
    if score.new_target_density >= most:
        return [(f"{here}.score.new_target_density", f"expected below {most:.4g} per m rad^2 (beta_FA (1 - P_TM) / "
                 f"P_FC), or a lone detection would confirm a track, got {score.new_target_density:g}")]  # fmt: skip
    return []


def clutter_problems(radar: PictureRadar) -> list[tuple[str, str]]:
    """The surveillance region of ``clutter: {per_scan}`` bounded: a range and an elevation span."""
    if radar.clutter is None:
        return []
    coverage = radar.coverage
    if coverage is None or coverage.max_range_m is None:
        return [("radar.coverage.max_range_m", "expected with clutter: {per_scan: ...}: the surveillance region's "
                 "range")]  # fmt: skip
    if radar.clutter.max_elevation_deg <= coverage.min_elevation_deg:
        return [("radar.clutter.max_elevation_deg", "expected above coverage.min_elevation_deg = "
                 f"{coverage.min_elevation_deg:g}, got {radar.clutter.max_elevation_deg:g}")]  # fmt: skip
    return []
