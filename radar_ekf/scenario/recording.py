"""The schema of a recorded target (an aircraft's ADS-B trajectory as the truth), of a ground
radar's site and of its coverage: the parts of a scenario that real flights add. Data only:
the file is read by :mod:`radar_ekf.recorded` when the truth is made."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from radar_ekf.scenario.fields import StrictModel


class ManeuverDetection(StrictModel):
    """Thresholds that find manoeuvres in a recorded truth (recorded/maneuvers.py): a sample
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


class RecordedTarget(StrictModel):
    """A target whose truth is a recorded trajectory (recorded/truth.py), not legs and turns."""

    recording: Recording

    @property
    def maneuvers(self) -> list[object]:
        """No declared manoeuvres: they are found in the truth (recorded/maneuvers.py)."""
        return []

    @property
    def process_noise_mps2(self) -> float:
        """The recorded motion is the truth as it is: no added noise."""
        return 0.0


class Site(StrictModel):
    """A fixed radar's site (WGS-84): the origin of the local frame, the observer at rest there."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)
    alt_m: float = Field(default=0.0, ge=-500.0, le=10_000.0, description="antenna height above the ellipsoid, m")


class Coverage(StrictModel):
    """Where the radar sees (recorded/coverage.py): within ``max_range_m``, above the horizon of
    an Earth of ``earth_radius_factor`` times its radius (4/3: standard refraction) and at least
    ``min_elevation_deg`` above it. Outside, no detection."""

    max_range_m: float | None = Field(default=None, gt=0.0, le=1e8, description="instrumented range, m")
    min_elevation_deg: float = Field(default=0.0, ge=-10.0, le=89.0, description="lowest beam, deg")
    earth_radius_factor: float = Field(default=4.0 / 3.0, ge=1.0, le=10.0, description="k of the k-Earth model")
