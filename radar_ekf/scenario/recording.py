"""The schema of a recorded target (an aircraft's ADS-B trajectory as the truth), of a ground
radar's site and of its coverage: the parts of a scenario that real flights add. Data only:
the file is read by :mod:`radar_ekf.truth.recorded` when the truth is made."""

from __future__ import annotations

import re
from typing import Literal

from pydantic import Field, model_validator

from radar_ekf.scenario.fields import StrictModel


class ManeuverDetection(StrictModel):
    """Thresholds that find manoeuvres in a recorded truth (truth/maneuvers.py): a sample
    manoeuvres while its turn rate, horizontal (along-track) acceleration or vertical
    acceleration exceeds its threshold; runs of such samples shorter than ``min_duration_s``
    are dropped and calmer spells shorter than it are bridged."""

    turn_rate_dps: float = Field(default=1.0, gt=0.0, le=180.0, description="turn-rate threshold, deg/s")
    longitudinal_mps2: float = Field(default=0.5, gt=0.0, le=1e3, description="along-track acceleration, m/s^2")
    vertical_mps2: float = Field(default=0.5, gt=0.0, le=1e3, description="vertical acceleration, m/s^2")
    min_duration_s: float = Field(default=10.0, ge=0.0, le=1e6, description="shortest manoeuvre and calm kept, s")
    min_speed_mps: float = Field(
        default=5.0, ge=0.0, le=1e4, description="below this horizontal speed no turn rate is defined (a hover)"
    )


class Site(StrictModel):
    """A fixed radar's site (WGS-84): the origin of the local frame, the observer at rest there."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)
    alt_m: float = Field(default=0.0, ge=-500.0, le=10_000.0, description="antenna height above the ellipsoid, m")


class Recording(StrictModel):
    """A recorded trajectory file and the part of it that is the truth."""

    file: str = Field(min_length=1, description="path, relative to the scenario file")
    format: Literal["auto", "traffic-json", "opensky-csv", "csv"] = Field(
        default="auto", description="auto: by the file's name (.json[.gz]: traffic-json) and its header"
    )
    icao24: str | None = Field(default=None, description="the aircraft (24-bit address, hex) in a file of several")
    callsign: str | None = Field(default=None, description="the aircraft by callsign in a file of several")
    start_s: float = Field(default=0.0, ge=0.0, le=1e8, description="the truth starts this long after the first point")
    altitude: Literal["barometric", "geometric"] = Field(
        default="barometric", description="which recorded altitude is the truth's height above the ellipsoid"
    )
    max_gap_s: float = Field(
        default=20.0, gt=0.0, le=1e6, description="a gap between points longer than this is a hole in the truth"
    )
    smoothing_s: float = Field(
        default=5.0, gt=0.0, le=600.0, description="the smoothing spline's equivalent-kernel half-width, s"
    )
    maneuvers: ManeuverDetection = Field(default_factory=ManeuverDetection)
    site: Site | None = Field(
        default=None, description="the radar that watched this flight (else observer.site): the frame's origin"
    )
    collection: bool = Field(
        default=False, description="the aircraft icao24 of a file of many, on the file's clock, its ground and "
        "implausible reports left out (truth/air_picture.py): how a picture's air_picture names its aircraft",
    )


FLIGHT_NAME = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"  # no '.': a flight's name is a part of dotted paths


class RecordedTarget(StrictModel):
    """A target whose truth is a recorded trajectory (truth/recorded.py), not legs and turns:
    one ``recording``, or named ``flights`` and the ``flight`` flown, which a scenario may draw
    per run (``flight: {choice: [a, b]}``, scenario/random_fields.py) for a comparison over flights."""

    recording: Recording | None = None
    flights: dict[str, Recording] | None = Field(
        default=None, min_length=1, max_length=100, description="named recordings, one of which is the truth"
    )
    flight: str | None = Field(default=None, description="the name in flights of the one flown")

    @model_validator(mode="after")
    def _one_source(self) -> RecordedTarget:
        if (self.recording is None) == (self.flights is None):
            raise ValueError("expected either recording or flights (with flight naming one of them)")
        if self.flights is not None:
            bad = [name for name in self.flights if not re.match(FLIGHT_NAME, name)]
            if bad:
                raise ValueError(f"expected flight names of letters, digits, '_' or '-', got {bad[0]!r}")
            if self.flight is None:
                raise ValueError(f"expected flight: one of {', '.join(self.flights)} (or a choice of them)")
            if self.flight not in self.flights:
                raise ValueError(
                    f"expected flight to be one of {', '.join(self.flights)} (the names in flights), "
                    f"got {self.flight!r}"
                )
        elif self.flight is not None:
            raise ValueError("expected no flight without flights (the recording is the one flown)")
        return self

    @property
    def active(self) -> Recording:
        """The recording flown: ``recording``, or ``flights[flight]``."""
        if self.recording is not None:
            return self.recording
        assert self.flights is not None and self.flight is not None
        return self.flights[self.flight]

    @property
    def where(self) -> str:
        """The dotted path of the recording flown (for a message)."""
        return "target.recording" if self.recording is not None else f"target.flights.{self.flight}"

    @property
    def maneuvers(self) -> list[object]:
        """No declared manoeuvres: they are found in the truth (truth/maneuvers.py)."""
        return []

    @property
    def process_noise_mps2(self) -> float:
        """The recorded motion is the truth as it is: no added noise."""
        return 0.0


class Coverage(StrictModel):
    """Where the radar sees (sensor/coverage.py): within ``max_range_m``, above the horizon of
    an Earth of ``earth_radius_factor`` times its radius (4/3: standard refraction) and at least
    ``min_elevation_deg`` above it. Outside, no detection."""

    max_range_m: float | None = Field(default=None, gt=0.0, le=1e8, description="instrumented range, m")
    min_elevation_deg: float = Field(default=0.0, ge=-10.0, le=89.0, description="lowest beam, deg")
    earth_radius_factor: float = Field(default=4.0 / 3.0, ge=1.0, le=10.0, description="k of the k-Earth model")
