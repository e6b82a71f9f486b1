"""The targets of a picture of many targets (scenario/picture.py): each one today's ``target:``,
legs and turns or a recorded flight, with the interval it is in the picture.

A recorded target is a :class:`~radar_ekf.scenario.recording.RecordedTarget` (``recording``, or
``flights`` and the ``flight`` flown) whose truth is its smoothed trajectory (truth/recorded.py)
at the picture's scans, from its ``start_s``; it is in the picture where it is inside its
interval and its recording has truth (no hole). Every recording is put in one frame: the
radar's, ``observer.site`` (a fixed radar at the frame's origin) or ``origin`` (a moving radar
in a geodetic frame), so a recording's own ``site`` is refused: a picture has one radar."""

from __future__ import annotations

import typing
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag

from radar_ekf.scenario.fields import StrictModel
from radar_ekf.scenario.problems import fixed_radar_problems, mover_problems
from radar_ekf.scenario.recording import RecordedTarget, Recording
from radar_ekf.scenario.schema import Observer, Origin, Target


class PictureTarget(Target):
    """A target of legs and turns with the interval it is in the picture."""

    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$", description="defaults to target-<i>")
    appear_s: float = Field(default=0.0, ge=0.0, le=1e8, description="when it enters the picture, s")
    disappear_s: float | None = Field(default=None, ge=0.0, le=1e8, description="when it leaves; none: the run's end")


class PictureRecordedTarget(RecordedTarget):
    """A recorded flight with the interval it is in the picture (module docstring)."""

    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$", description="defaults to target-<i>")
    appear_s: float = Field(default=0.0, ge=0.0, le=1e8, description="when it enters the picture, s")
    disappear_s: float | None = Field(default=None, ge=0.0, le=1e8, description="when it leaves; none: the run's end")

    def where_in(self, here: str) -> str:
        """The dotted path of the recording flown, as target ``here`` of the picture."""
        return f"{here}.recording" if self.recording is not None else f"{here}.flights.{self.flight}"


class AirPicture(StrictModel):
    """Every aircraft of a recorded collection (truth/air_picture.py: the ``traffic`` library's
    JSON or OpenSky's state-vector CSV, many aircraft interleaved) as a target of the picture:
    each one heard inside the window, born where its smoothed truth begins or it enters
    coverage, dying where it ends or leaves; its ground reports and implausible ones left out."""

    file: str = Field(min_length=1, description="path, relative to the picture file")
    format: Literal["auto", "traffic-json", "opensky-csv"] = Field(default="auto")
    start_s: float = Field(default=0.0, ge=0.0, le=1e8, description="the picture's t = 0, after the first report, s")
    altitude: Literal["barometric", "geometric"] = Field(default="barometric")
    max_gap_s: float = Field(default=20.0, gt=0.0, le=1e6, description="a longer gap between reports is a hole")
    smoothing_s: float = Field(default=5.0, gt=0.0, le=600.0, description="the smoothing spline's half-width, s")

    def recording(self, icao24: str) -> Recording:
        """Aircraft ``icao24``'s recording: the collection's, on its clock, from ``start_s``."""
        return Recording(file=self.file, format=self.format, icao24=icao24, start_s=self.start_s,
                         altitude=self.altitude, max_gap_s=self.max_gap_s, smoothing_s=self.smoothing_s,
                         collection=True)  # fmt: skip


def _kind(data: Any) -> str:
    """A target written with ``recording`` or ``flights`` is recorded; any other, legs and turns."""
    if isinstance(data, dict):
        return "recorded" if "recording" in data or "flights" in data else "legs"
    return "recorded" if isinstance(data, RecordedTarget) else "legs"


AnyPictureTarget = Annotated[
    Annotated[PictureTarget, Tag("legs")] | Annotated[PictureRecordedTarget, Tag("recorded")], Discriminator(_kind)
]


AnyTarget = PictureTarget | PictureRecordedTarget


def target_problems(here: str, target: AnyTarget, duration_s: float) -> list[tuple[str, str]]:
    """One target's life inside the run and not empty, and a planned one's manoeuvres."""
    problems = []
    appear = target.appear_s
    disappear = duration_s if target.disappear_s is None else target.disappear_s
    if appear >= duration_s:
        problems.append((f"{here}.appear_s", f"expected a time inside the run (< duration_s = {duration_s:g}), "
                         f"got {appear:g}"))  # fmt: skip
    if disappear <= appear:
        problems.append((f"{here}.disappear_s", f"expected a time after appear_s = {appear:g}, got {disappear:g}"))
    if isinstance(target, PictureTarget):
        problems += mover_problems(here, target, duration_s)
    return problems


def recordings_of(target: PictureRecordedTarget, here: str) -> dict[str, Recording]:
    """Every recording a recorded target names, by its dotted path."""
    if target.recording is not None:
        return {f"{here}.recording": target.recording}
    return {f"{here}.flights.{name}": recording for name, recording in (target.flights or {}).items()}


def recorded_frame_problems(targets: typing.Sequence[PictureTarget | PictureRecordedTarget], observer: Observer,
                            origin: Origin | None, air: AirPicture | None = None) -> list[tuple[str, str]]:  # fmt: skip
    """Recorded targets and an air picture need one geodetic frame: ``observer.site`` (the
    radar at rest at its origin) or ``origin``, and no recording's own site."""
    recordings: dict[str, Recording] = {}
    for n, target in enumerate(targets):
        if isinstance(target, PictureRecordedTarget):
            recordings |= recordings_of(target, f"targets[{n}]")
    if air is not None:
        recordings["air_picture"] = air.recording("")
    if not recordings:
        return []
    problems = [(f"{where}.site", "expected none in a picture: its one radar's site is observer.site")
                for where, recording in recordings.items() if recording.site is not None]  # fmt: skip
    if observer.site is None and origin is None:
        problems.append(("observer.site", f"required with a recorded target ({next(iter(recordings))}), or origin: "
                         "the frame to put the flights in"))  # fmt: skip
    if observer.site is not None:
        problems += fixed_radar_problems(observer, origin)
    return problems


def frame_origin(observer: Observer, origin: Origin | None) -> Origin | None:
    """The picture's geodetic frame: the radar's site, else ``origin``."""
    site = observer.site
    return Origin(lat_deg=site.lat_deg, lon_deg=site.lon_deg, alt_m=site.alt_m) if site is not None else origin


def beside(file: str, path: Path) -> str:
    """A file a picture names, relative to the picture file ``path`` unless absolute."""
    return file if Path(file).is_absolute() else str(path.parent / file)


def with_recordings_beside(targets: list[Any], path: Path) -> list[Any]:
    """The targets with their recordings' relative files read from beside the picture file ``path``."""

    def moved_file(recording: Recording) -> Recording:
        return recording.model_copy(update={"file": beside(recording.file, path)})

    moved = []
    for target in targets:
        if isinstance(target, PictureRecordedTarget) and target.recording is not None:
            target = target.model_copy(update={"recording": moved_file(target.recording)})
        elif isinstance(target, PictureRecordedTarget):
            flights = {k: moved_file(v) for k, v in (target.flights or {}).items()}
            target = target.model_copy(update={"flights": flights})
        moved.append(target)
    return moved
