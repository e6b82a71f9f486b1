"""A recorded flight as the truth at the radar's scan times: WGS-84 points put in the radar's
local frame (east, north, up at the site), then a smoothing spline through each coordinate.

Method: each stretch of the flight without a gap longer than ``max_gap_s`` gets, per
coordinate, the cubic smoothing spline of ``scipy.interpolate.make_smoothing_spline``
(minimising ``sum (x_i - s(t_i))^2 + lam * integral s''(t)^2 dt``, Reinsch 1967). ADS-B
positions are rounded on transmission and the barometric altitude comes in 25 ft steps, so an
interpolating spline would put that rounding into the velocity. ``lam = h^4 rho`` for points
``rho`` per second makes the spline a kernel smoother of half-width about ``h`` =
``smoothing_s`` (Silverman's equivalent kernel, Ann. Statist. 12(3), 1984); 5 s measured best
against the recorded ground speed and vertical rate of the bundled flights (generalised
cross-validation chose less smoothing, 10-40 times slower). The truth's position, velocity and acceleration are
the spline and its first two derivatives. The whole flight is smoothed once (every window of
it, each run's ``start_s``, reads the same splines). Scan times inside a gap (and outside every
stretch) are holes: no truth (NaN), no measurement; the filters coast through them scan by
scan, and no error is scored there. benchmarks/recorded_flights.py measures the derived velocity against
the recorded ground speed, track and vertical rate.

The frame conversion uses :mod:`radar_ekf.portable`'s libm sine and cosine, so the truth does
not depend on NumPy's SIMD code paths (docs/numerical-contract.md)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from radar_ekf import portable
from radar_ekf.errors import InputError
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.recording import RecordedTarget, Recording
from radar_ekf.scenario.schema import Origin
from radar_ekf.truth.flight_readers import Flight, file_stamp, read_flight

WGS84_A = 6_378_137.0  # semi-major axis, m
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
MIN_POINTS = 5  # a stretch with fewer points than this is too short for a spline with its own lam


def ecef_from_geodetic(lat_deg: FloatArray, lon_deg: FloatArray, alt_m: FloatArray) -> FloatArray:
    """Earth-centred, Earth-fixed (m), (N, 3): ``N(phi) = a / sqrt(1 - e^2 sin^2 phi)``,
    ``X = (N + h) cos phi cos lambda``, ``Y = (N + h) cos phi sin lambda``,
    ``Z = (N (1 - e^2) + h) sin phi`` (WGS-84; e.g. Hofmann-Wellenhof et al., GNSS, 2008)."""
    phi = np.radians(np.asarray(lat_deg, dtype=float))
    lam = np.radians(np.asarray(lon_deg, dtype=float))
    sin_phi, cos_phi = portable.sin(phi), portable.cos(phi)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sin_phi * sin_phi)
    h = np.asarray(alt_m, dtype=float)
    return np.stack(((n + h) * cos_phi * portable.cos(lam), (n + h) * cos_phi * portable.sin(lam),
                     (n * (1.0 - WGS84_E2) + h) * sin_phi), axis=-1)  # fmt: skip


def enu_from_geodetic(lat_deg: FloatArray, lon_deg: FloatArray, alt_m: FloatArray, origin: Origin) -> FloatArray:
    """East, north, up (m) at ``origin``, (N, 3): the ECEF difference rotated into the local
    tangent frame (the same as pymap3d.geodetic2enu, with libm's sine and cosine)."""
    d = ecef_from_geodetic(lat_deg, lon_deg, alt_m) - ecef_from_geodetic(
        np.array([origin.lat_deg]), np.array([origin.lon_deg]), np.array([origin.alt_m])
    )
    phi, lam = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    sp, cp, sl, cl = math.sin(phi), math.cos(phi), math.sin(lam), math.cos(lam)
    east = -sl * d[:, 0] + cl * d[:, 1]
    north = -sp * cl * d[:, 0] - sp * sl * d[:, 1] + cp * d[:, 2]
    up = cp * cl * d[:, 0] + cp * sl * d[:, 1] + sp * d[:, 2]
    return np.stack((east, north, up), axis=-1)


@dataclass(frozen=True)
class Stretch:
    """A gap-free part of the flight: its time span (s from the first point) and the smoothing
    splines of east, north and up."""

    start: float
    end: float
    splines: tuple[Any, ...]  # scipy's BSpline of east, north, up


def stretches(t: FloatArray, enu: FloatArray, max_gap_s: float, smoothing_s: float) -> list[Stretch]:
    """The flight cut at every gap longer than ``max_gap_s``; each part with at least
    ``MIN_POINTS`` points gets its splines of half-width ``smoothing_s`` (module docstring)."""
    from scipy.interpolate import make_smoothing_spline

    cuts = np.flatnonzero(np.diff(t) > max_gap_s) + 1
    parts = []
    for index in np.split(np.arange(t.size), cuts):
        if index.size < MIN_POINTS:
            continue
        tt = t[index]
        lam = smoothing_s**4 * (tt.size - 1) / (tt[-1] - tt[0])
        splines = tuple(make_smoothing_spline(tt, enu[index, axis], lam=lam) for axis in range(3))
        parts.append(Stretch(float(tt[0]), float(tt[-1]), splines))
    return parts


@dataclass(frozen=True)
class RecordedTruth:
    """The truth at the scan times ``t`` (s from the window's start): position, velocity and
    acceleration (T, 3) in the local frame, NaN at a hole (``has_truth`` False: a scan in a
    gap, before the flight's first point or past its last); ``flight`` the points it was made from."""

    t: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    flight: Flight
    window_start_s: float

    @property
    def has_truth(self) -> np.ndarray:
        return np.asarray(np.isfinite(self.position[:, 0]))


def evaluate(parts: list[Stretch], times: FloatArray) -> tuple[np.ndarray, FloatArray, FloatArray, FloatArray]:
    """Which of ``times`` (s from the first point) fall in a stretch, and the splines' value and
    first two derivatives there (NaN elsewhere)."""
    inside = np.zeros(times.size, dtype=bool)
    out = np.full((3, times.size, 3), np.nan)
    for part in parts:
        here = (times >= part.start) & (times <= part.end)
        inside |= here
        for axis, spline in enumerate(part.splines):
            for order in range(3):
                out[order, here, axis] = spline(times[here], nu=order)
    return inside, out[0], out[1], out[2]


@dataclass(frozen=True)
class SmoothedFlight:
    """A whole flight in the radar's frame, smoothed once: every window of it (each run's
    ``start_s``) is read from the same splines."""

    flight: Flight
    parts: list[Stretch]


@functools.lru_cache(maxsize=256)  # an air picture's aircraft each one (truth/air_picture.py)
def _flight(path: str, stamp: tuple[float, int], reading_json: str) -> Flight:
    """The flight's points as read (``stamp``: :func:`file_stamp`), once per process."""
    recording = Recording.model_validate_json(reading_json)
    if recording.collection:  # one aircraft of an air picture, on the file's clock (truth/air_picture.py)
        from radar_ekf.truth.air_picture import read_collection

        flights = read_collection(Path(path), recording.format, recording.altitude).flights
        if recording.icao24 is None or recording.icao24.lower() not in flights:
            raise InputError(path, "air_picture", f"expected aircraft {recording.icao24!r} in the collection")
        return flights[recording.icao24.lower()]
    return read_flight(Path(path), recording.format, recording.icao24, recording.callsign, recording.altitude)


def _reading(recording: Recording) -> str:
    return recording.model_dump_json(include={"file", "format", "icao24", "callsign", "altitude", "collection"})


@functools.lru_cache(maxsize=256)
def _smoothed(path: str, stamp: tuple[float, int], reading_json: str, origin_json: str) -> SmoothedFlight:
    """The flight's points read, put in the frame at the origin and smoothed (``stamp``:
    :func:`file_stamp`)."""
    recording = Recording.model_validate_json(reading_json)
    origin = Origin.model_validate_json(origin_json)
    flight = _flight(path, stamp, _reading(recording))
    enu = enu_from_geodetic(flight.lat_deg, flight.lon_deg, flight.alt_m, origin)
    return SmoothedFlight(flight, stretches(flight.t, enu, recording.max_gap_s, recording.smoothing_s))


def smoothed_flight(recording: Recording, origin: Origin) -> SmoothedFlight:
    """:class:`SmoothedFlight` of ``recording`` in the frame at ``origin``, made once per process
    for the same file and the settings that shape the splines (not the window's start)."""
    shaping = recording.model_dump_json(include={"file", "format", "icao24", "callsign", "altitude", "collection",
                                                 "max_gap_s", "smoothing_s"})  # fmt: skip
    return _smoothed(recording.file, file_stamp(recording.file), shaping, origin.model_dump_json())


def recordings_read(target: RecordedTarget) -> list[dict[str, object]]:
    """What the results' provenance says of each recording of ``target``: its file, the format
    read and the columns of an open format read past (unused by the truth), once a file."""
    named = target.flights or {"recording": target.active}
    out: list[dict[str, object]] = []
    for name, recording in named.items():
        flight = _flight(recording.file, file_stamp(recording.file), _reading(recording))
        out.append({"name": name, "file": recording.file, "format": flight.format_read,
                    "columns_read_past": list(flight.columns_read_past)})  # fmt: skip
    return out


def recorded_truth(
    recording: Recording, origin: Origin, scans: FloatArray, where: str = "target.recording"
) -> RecordedTruth:
    """The truth of ``recording`` at the scan times ``scans`` (s from ``recording.start_s``;
    NaN at a hole), in the frame at ``origin``; ``where``: the recording's dotted path (for a
    message). Kept for the last few windows asked for (a scenario asks for its own many times)."""
    scan_bytes = np.ascontiguousarray(scans, dtype=float).tobytes()
    stamp = file_stamp(recording.file)
    return _window(recording.model_dump_json(), stamp, origin.model_dump_json(), scan_bytes, where)


@functools.lru_cache(maxsize=512)
def _window(
    recording_json: str, stamp: tuple[float, int], origin_json: str, scan_bytes: bytes, where: str
) -> RecordedTruth:
    recording = Recording.model_validate_json(recording_json)
    origin = Origin.model_validate_json(origin_json)
    scans = np.frombuffer(scan_bytes, dtype=float)
    smoothed = smoothed_flight(recording, origin)
    flight = smoothed.flight
    span = float(flight.t[-1])
    if recording.start_s >= span:
        raise InputError(recording.file, f"{where}.start_s",
                         f"expected less than the flight's length ({span:g} s), got {recording.start_s:g}")  # fmt: skip
    inside, position, velocity, acceleration = evaluate(smoothed.parts, recording.start_s + scans)
    if inside.sum() < 2:
        duration = float(scans[-1])
        raise InputError(recording.file, where,
                         f"expected the flight to hold at least two scans from start_s = {recording.start_s:g} s "
                         f"for duration_s = {duration:g} s (the flight is {span:g} s long)")  # fmt: skip
    return RecordedTruth(np.asarray(scans, dtype=float).copy(), position, velocity, acceleration, flight,
                         recording.start_s)  # fmt: skip
