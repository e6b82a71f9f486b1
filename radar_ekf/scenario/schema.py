"""The scenario schema: pydantic models of a scenario file and of a ``track`` config.

A scenario file is YAML validated against these models in strict mode: a quoted number, an
unknown key or a value out of range is an error that names the file, the dotted path of the
field and what was expected (:mod:`radar_ekf.scenario.problems`). Every quantity carries its
unit in its key name (``_m``, ``_s``, ``_deg``, ``_mps``, ``_dps``, ``_mps2``). Angles: bearing
and course from north, clockwise; elevation above the horizontal plane (MODEL.md, "Frames and
angles").

The schema mirrors Table 1 of the paper (target, observer, radar) plus what the paper leaves
out and MODEL.md makes a parameter: process noise ``sigma_w``, the initialisation and ``P0``,
the detector's window and false-alarm probability, the convergence tolerances, and the named
filters of ``radar-ekf compare``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag

from radar_ekf.geometry import turn_sweep_deg
from radar_ekf.scenario.clutter import Clutter, TrackLoss
from radar_ekf.scenario.fields import (
    AngleSigma,
    Coordinate,
    Course,
    Distance,
    Elevation,
    LargeSigma,
    Positive,
    Rate,
    SchemaVersion,
    Speed,
    StrictModel,
)
from radar_ekf.scenario.filter_entries import Association, FilterEntry
from radar_ekf.scenario.random_fields import RandomField
from radar_ekf.scenario.recording import Coverage, RecordedTarget, Site

SCHEMA_VERSION: Literal[1] = 1


MAX_SAMPLES = 1_000_000


class Maneuver(StrictModel):
    """A constant-rate turn from the mover's current course to ``final_course_deg``.

    Speed and climb rate, when given, change at ``start_s`` (a step change) and hold after it.
    The turn lasts ``|course change| / turn_rate_dps``; manoeuvres must not overlap.
    """

    start_s: float = Field(ge=0.0, description="time the turn starts, s from the start of the run")
    final_course_deg: Course | None = Field(default=None, description="the course after the turn")
    course_change_deg: float | None = Field(
        default=None,
        gt=0.0,
        le=360.0,
        description="instead of final_course_deg: the size of the turn, deg, with direction clockwise or "
        "counterclockwise",
    )
    turn_rate_dps: float = Field(ge=0.0, le=180.0, description="magnitude of the turn rate, deg/s")
    direction: Literal["shortest", "clockwise", "counterclockwise"] = Field(
        default="shortest", description="which way to turn; clockwise = course increasing"
    )
    speed_mps: Speed | None = Field(default=None, description="new horizontal speed from start_s")
    climb_rate_mps: Rate | None = Field(default=None, description="new climb rate from start_s")

    def sweep_deg(self, course_deg: float) -> float:
        """The signed course change (deg, + clockwise) from ``course_deg``: ``course_change_deg``
        with the sign of ``direction``, or the turn to ``final_course_deg`` (geometry.turn_sweep_deg)."""
        if self.course_change_deg is not None:
            return -self.course_change_deg if self.direction == "counterclockwise" else self.course_change_deg
        return turn_sweep_deg(course_deg, course_deg if self.final_course_deg is None else self.final_course_deg,
                              self.direction)  # fmt: skip


class Position(StrictModel):
    x_m: Coordinate = Field(default=0.0, description="east, m")
    y_m: Coordinate = Field(default=0.0, description="north, m")
    z_m: Coordinate = Field(default=0.0, description="up, m")


class Target(StrictModel):
    """Target motion: start point relative to the observer, then legs and turns (Table 1)."""

    initial_range_m: Distance
    initial_bearing_deg: Course
    initial_elevation_deg: Elevation = 0.0
    course_deg: Course
    speed_mps: Speed = Field(description="horizontal speed, m/s")
    climb_rate_mps: Rate = 0.0
    maneuvers: list[Maneuver] = Field(default_factory=list)
    process_noise_mps2: float = Field(
        default=0.0,
        ge=0.0,
        le=1e5,
        description="sigma of a white acceleration (held over each sample) added to the truth; "
        "0 = exact legs and turns as in the paper",
    )


def _target_kind(data: Any) -> str:
    """A target written with ``recording`` or ``flights`` is recorded; any other, legs and turns."""
    if isinstance(data, dict):
        return "recorded" if "recording" in data or "flights" in data else "legs"
    return "recorded" if isinstance(data, RecordedTarget) else "legs"


AnyTarget = Annotated[Annotated[Target, Tag("legs")] | Annotated[RecordedTarget, Tag("recorded")],
                      Discriminator(_target_kind)]  # fmt: skip


class Observer(StrictModel):
    """The radar platform (the paper's UAV): start position, course, speed, optional turns.
    Speed may be 0 (a ground radar)."""

    start: Position = Field(default_factory=Position)
    course_deg: Course = 0.0
    speed_mps: float = Field(default=0.0, ge=0.0, le=1e5, description="horizontal speed, m/s")
    climb_rate_mps: Rate = 0.0
    maneuvers: list[Maneuver] = Field(default_factory=list)
    gps_sigma_m: float = Field(
        default=0.0,
        ge=0.0,
        le=1e7,
        description="white GPS error (per axis, per sample) in the observer position the filter is given; "
        "the measurements are taken from the true position",
    )
    site: Site | None = Field(
        default=None, description="a fixed radar's geodetic site: the local frame's origin, the observer at rest there"
    )


class Radar(StrictModel):
    dt_s: float = Field(ge=1e-6, le=1e6, description="sample time, s")
    sigma_range_m: LargeSigma
    sigma_bearing_deg: AngleSigma
    sigma_elevation_deg: AngleSigma
    p_detect: float = Field(default=1.0, gt=0.0, le=1.0, description="probability that a sample is detected")
    time_jitter_s: float = Field(
        default=0.0, ge=0.0, description="sample times moved by a uniform draw in [-j, j] (j < dt_s / 2)"
    )
    coverage: Coverage | None = Field(default=None, description="range and line-of-sight limits; none: sees everywhere")
    clutter: Clutter | None = Field(
        default=None, description="false alarms in every scan (docs/clutter.md); none: no clutter"
    )


def radar_sigmas(radar: Radar | RadarNoise) -> tuple[float, float, float]:
    """The measurement noise's standard deviations in the filters' units: m, rad, rad."""
    return (radar.sigma_range_m, math.radians(radar.sigma_bearing_deg), math.radians(radar.sigma_elevation_deg))


class Initialisation(StrictModel):
    """How ``X(0|0)`` and ``P(0|0)`` are made (MODEL.md, "Initialisation").

    ``two_point``: position from the second measurement, velocity from the difference of the
    first two absolute positions, P0 from the polar-to-Cartesian Jacobians; the filter starts
    at the second measurement. ``assumed``: position from the first measurement, velocity from
    an assumed speed and course (the paper's group's habit), P0 from the stated sigmas.
    """

    method: Literal["two_point", "assumed"] = "two_point"
    assumed_speed_mps: Speed | None = None
    assumed_course_deg: Course | None = None
    assumed_climb_rate_mps: Rate = 0.0
    sigma_speed_mps: Speed | None = None
    sigma_course_deg: AngleSigma | None = None
    sigma_climb_rate_mps: Speed = 10.0


class P0Sigmas(StrictModel):
    """Explicit diagonal ``P0 = diag(sigma^2)``, replacing the one the initialisation derives."""

    velocity_mps: list[Speed] = Field(min_length=3, max_length=3)
    position_m: list[Distance] = Field(min_length=3, max_length=3)


class FilterConfig(StrictModel):
    sigma_w_mps2: float = Field(
        gt=0.0, le=1e4, description="process noise: sigma of the white acceleration in Q = sigma_w^2 Gamma Gamma^T"
    )
    init: Initialisation = Field(default_factory=Initialisation)
    p0_sigma: P0Sigmas | None = None
    observer_sigma_m: float = Field(
        default=0.0,
        ge=0.0,
        le=1e7,
        description="the filter's model of white error in the observer position it is given (GPS): "
        "each update's R gets H_r sigma^2 H_r^T added",
    )


class Detector(StrictModel):
    """Chi-square sliding-window manoeuvre detector and adaptive Q (MODEL.md, eqs. 28-32)."""

    enabled: bool = Field(default=True, description="scale Q while the window sum is over the threshold")
    window: int = Field(default=5, ge=1, le=1000, description="L, measurements in the window")
    alpha: float = Field(default=0.01, ge=1e-12, lt=1.0, description="false-alarm probability per step")
    q_factor: float = Field(default=10.0, ge=1.0, le=1e6, description="Q multiplier while manoeuvring")


class Convergence(StrictModel):
    """Acceptance tolerances (the paper's: course 3 deg, speed 1 m/s; elevation is not stated)."""

    course_tol_deg: AngleSigma = 3.0
    speed_tol_mps: Speed = 1.0
    elevation_tol_deg: AngleSigma = 1.0


class CompareSettings(StrictModel):
    """``radar-ekf compare``: runs, and the detector trade-off grid (window lengths and fading
    factors, each over the false-alarm probabilities)."""

    runs: int = Field(default=100, ge=1, le=1_000_000)
    tradeoff_windows: list[Annotated[int, Field(ge=1, le=1000)]] = Field(
        default_factory=lambda: [3, 5, 10], min_length=1, max_length=20
    )
    tradeoff_alphas: list[Annotated[float, Field(ge=1e-12, lt=1.0)]] = Field(
        default_factory=lambda: [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1], min_length=1, max_length=50
    )
    tradeoff_rhos: list[Annotated[float, Field(ge=0.05, le=0.99)]] = Field(default_factory=lambda: [0.8], max_length=20)


NullableSeconds = Annotated[float, Field(ge=0.0)] | None


class PhaseReference(StrictModel):
    course_s: NullableSeconds = None
    speed_s: NullableSeconds = None
    elevation_s: NullableSeconds = None
    solution_s: NullableSeconds = None


class Reference(StrictModel):
    """Published convergence times to print beside ours (the paper's Table 2)."""

    source: str = "Jahan et al., Table 2"
    before_maneuver: PhaseReference = Field(default_factory=PhaseReference)
    after_maneuver: PhaseReference = Field(default_factory=PhaseReference)


class Origin(StrictModel):
    """Geodetic origin (WGS-84) of the local ENU frame: x east, y north, z up from here."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)
    alt_m: float = Field(default=0.0, ge=-11_000.0, le=100_000.0, description="height above the ellipsoid, m")


class Scenario(StrictModel):
    """One experiment: truth, radar, filter, detector, tolerances and the paper's values."""

    schema_version: SchemaVersion = SCHEMA_VERSION
    name: str = Field(
        default="",
        pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$",
        description="results go to results/<name>/; defaults to the file's stem",
    )
    description: str = ""
    duration_s: float = Field(gt=0.0, le=1e8)
    seed: int = Field(ge=0, lt=2**63, description="root seed of every random draw")
    target: AnyTarget
    observer: Observer = Field(default_factory=Observer)
    radar: Radar
    filter: FilterConfig
    detector: Detector = Field(default_factory=Detector)
    convergence: Convergence = Field(default_factory=Convergence)
    track_loss: TrackLoss = Field(default_factory=TrackLoss)
    reference: Reference | None = None
    origin: Origin | None = Field(default=None, description="geodetic origin of the local frame (optional)")
    filters: list[FilterEntry] | None = Field(
        default=None,
        min_length=1,
        max_length=20,
        description="named filters for radar-ekf compare (default: ekf fixed, chi2_window, fading_memory, imm, ukf)",
    )
    compare: CompareSettings = Field(default_factory=CompareSettings)
    random_fields: tuple[RandomField, ...] = Field(
        default=(),
        description="filled by the loader from the target fields written as {uniform|normal|choice} "
        "(scenario/random_fields.py); not written by hand",
    )

    @property
    def is_random(self) -> bool:
        """Whether each run draws some target fields anew (``random_fields``)."""
        return bool(self.random_fields)

    @property
    def is_recorded(self) -> bool:
        """Whether the target's truth is a recorded trajectory (``target.recording``)."""
        return isinstance(self.target, RecordedTarget)

    @property
    def frame_origin(self) -> Origin | None:
        """The geodetic origin of the local frame: the radar's site (the flown recording's own,
        else ``observer.site``), else ``origin``."""
        own = self.target.active.site if isinstance(self.target, RecordedTarget) else None
        site = own or self.observer.site
        return Origin(lat_deg=site.lat_deg, lon_deg=site.lon_deg, alt_m=site.alt_m) if site else self.origin


class RadarNoise(StrictModel):
    """The radar's measurement noise, for filtering recorded data (sample times come from the file)."""

    sigma_range_m: LargeSigma
    sigma_bearing_deg: AngleSigma
    sigma_elevation_deg: AngleSigma
    dt_s: Positive | None = Field(
        default=None, description="refused (unused_keys.py): the times come from the measurement file"
    )


class TrackConfig(StrictModel):
    """Everything ``radar-ekf track`` needs: the radar's noise, filter, detector, origin."""

    schema_version: SchemaVersion = SCHEMA_VERSION
    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    description: str = ""
    radar: RadarNoise
    filter: FilterConfig
    detector: Detector = Field(default_factory=Detector)
    association: Association | None = Field(
        default=None, description="gate and association, for scans of several detections (docs/clutter.md)"
    )
    origin: Origin | None = None


def json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file, for editors and other tools."""
    schema = Scenario.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "radar-ekf scenario"
    schema["properties"].pop("random_fields", None)  # the loader's, from distributions written at their fields
    schema["$defs"].pop("RandomField", None)
    pair = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
    schema["$defs"]["Distribution"] = {
        "type": "object",
        "description": "a value drawn anew for each run (scenario/random_fields.py): one of uniform: [lo, hi], "
        "normal: [mean, sd] (with truncate: [a, b] on a bounded field), choice: [a, b, ...]; target fields only "
        "(the observer's manoeuvres share this schema's Maneuver, and the loader refuses one there)",
        "properties": {"uniform": pair, "normal": pair, "truncate": pair, "choice": {"type": "array", "minItems": 1}},
        "additionalProperties": False,
    }
    for model in ("Target", "Maneuver"):  # the fields a distribution may take the place of
        properties = schema["$defs"][model]["properties"]
        for key, field in properties.items():
            if key != "maneuvers":
                properties[key] = {"anyOf": [field, {"$ref": "#/$defs/Distribution"}]}
    return schema
