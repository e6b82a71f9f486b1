"""A picture of many targets: a scenario with ``targets:`` (a list) instead of ``target:``.

Each target is today's ``target:`` of legs and turns, planned from t = 0 as any target, with
the interval it is in the picture: ``appear_s`` (default 0) to ``disappear_s`` (default the end
of the run); outside it, it is neither detected nor scored. The radar detects each target with
``p_detect`` at each scan it is alive and in coverage, and its false alarms are either none or
``clutter: {per_scan: N}``: a Poisson number a scan, uniform in range, bearing and elevation
over its surveillance region (range up to ``coverage.max_range_m``, every bearing, elevation
from ``coverage.min_elevation_deg`` to ``clutter.max_elevation_deg``). A scan's detections are
given in order of range, with no name on them.

A target may be a recorded flight (scenario/picture_targets.py), and any target field may be
drawn anew for each run (scenario/picture_draws.py). What is not read yet, and refused with one
line: random fields outside ``targets``, and the per-noise-gate ``clutter`` of a single target.
``radar-ekf simulate`` makes a picture's plots and ``radar-ekf compare`` runs its
``trackers:`` (experiments/picture_compare.py); ``run`` and ``track`` of a plot file take one
target.
"""

from __future__ import annotations

import copy
import typing
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError

from radar_ekf.errors import InputError
from radar_ekf.scenario import random_fields
from radar_ekf.scenario.clutter import MAX_DETECTIONS_PER_SCAN
from radar_ekf.scenario.fields import SchemaVersion, StrictModel, name_from_stem
from radar_ekf.scenario.overrides import apply_overrides
from radar_ekf.scenario.picture_draws import outside_targets, random_target_problems
from radar_ekf.scenario.picture_targets import (
    AirPicture,
    AnyPictureTarget,
    beside,
    recorded_frame_problems,
    target_problems,
    with_recordings_beside,
)
from radar_ekf.scenario.picture_trackers import PictureRadar, TrackerEntry, clutter_problems, tracker_problems
from radar_ekf.scenario.problems import mover_problems, pydantic_problem, sample_count_problems
from radar_ekf.scenario.random_fields import RandomField
from radar_ekf.scenario.schema import SCHEMA_VERSION, Observer, Origin
from radar_ekf.scenario.yaml_safe import read_yaml

MAX_TARGETS = 200
TARGETS_KEY = "targets"
AIR_PICTURE_KEY = "air_picture"


class PictureCompare(StrictModel):
    runs: int = Field(default=100, ge=1, le=1_000_000)
    cutoff_m: float = Field(default=2000.0, gt=0.0, le=1e8, description="GOSPA's cutoff c (and the pairing's)")
    order: float = Field(default=2.0, ge=1.0, le=10.0, description="GOSPA's order p")


def _default_trackers() -> list[TrackerEntry]:
    return [TrackerEntry(name="gnn"), TrackerEntry(name="true-association", association="truth")]


class PictureScenario(StrictModel):
    """Many targets seen by one radar (module docstring)."""

    schema_version: SchemaVersion = SCHEMA_VERSION
    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    description: str = ""
    duration_s: float = Field(gt=0.0, le=1e8)
    seed: int = Field(ge=0, lt=2**63, description="root seed of every random draw")
    targets: list[AnyPictureTarget] = Field(default_factory=list, max_length=MAX_TARGETS)
    air_picture: AirPicture | None = Field(default=None, description="every aircraft of a recorded collection too")
    observer: Observer = Field(default_factory=Observer)
    radar: PictureRadar
    origin: Origin | None = Field(default=None, description="geodetic origin of the local frame (optional)")
    trackers: list[TrackerEntry] = Field(default_factory=_default_trackers, min_length=1, max_length=20)
    compare: PictureCompare = Field(default_factory=PictureCompare)
    random_fields: tuple[RandomField, ...] = Field(
        default=(), description="filled by the loader from the targets' fields written as {uniform|normal|choice} "
        "(scenario/picture_draws.py); not written by hand",
    )  # fmt: skip

    def target_names(self) -> list[str]:
        return [t.name or f"target-{i}" for i, t in enumerate(self.targets)]

    def lives(self) -> list[tuple[float, float]]:
        """Each target's ``(appear_s, disappear_s)``, the run's end for an open one."""
        return [(t.appear_s, self.duration_s if t.disappear_s is None else t.disappear_s) for t in self.targets]


class PlotTrackConfig(StrictModel):
    """What ``radar-ekf track`` needs to track a plot file (a picture's unlabelled scans): the
    radar (its noise, P_D and surveillance region, from which the trackers' false-alarm
    density comes), the trackers, the scoring's cutoff and order, and the frame's origin. A
    picture file holds all of it; a file of these keys alone does too."""

    schema_version: SchemaVersion = SCHEMA_VERSION
    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    description: str = ""
    radar: PictureRadar
    origin: Origin | None = Field(default=None, description="geodetic origin of the local frame (optional)")
    trackers: list[TrackerEntry] = Field(default_factory=_default_trackers, min_length=1, max_length=20)
    compare: PictureCompare = Field(default_factory=PictureCompare)


def is_picture(data: Any) -> bool:
    """Whether parsed YAML is a picture of many targets (``targets:`` or ``air_picture:`` at its top level)."""
    return isinstance(data, dict) and (TARGETS_KEY in data or AIR_PICTURE_KEY in data)


def picture_problems(picture: PictureScenario) -> list[tuple[str, str]]:
    """Checks that span fields: each life inside the run and not empty, each target's turns,
    names unique, the clutter's region bounded, the radar's jitter."""
    problems: list[tuple[str, str]] = []
    radar = picture.radar
    problems += sample_count_problems(picture.duration_s, radar.dt_s)
    if radar.time_jitter_s >= radar.dt_s / 2:
        problems.append(("radar.time_jitter_s", f"expected less than dt_s / 2 = {radar.dt_s / 2:g}, "
                         f"got {radar.time_jitter_s:g}"))  # fmt: skip
    names = picture.target_names()
    for i, target in enumerate(picture.targets):
        here = f"targets[{i}]"
        problems += target_problems(here, target, picture.duration_s)
        if names.index(names[i]) != i:
            problems.append((f"{here}.name", f"expected a name no other target has, got {names[i]!r}"))
    problems += mover_problems("observer", picture.observer, picture.duration_s)
    problems += recorded_frame_problems(picture.targets, picture.observer, picture.origin, picture.air_picture)
    if not picture.targets and picture.air_picture is None:
        problems.append(("targets", "expected at least one target, or an air_picture"))
    if picture.observer.gps_sigma_m > 0.0:
        problems.append(("observer.gps_sigma_m", "expected 0 in a picture: its trackers do not model the "
                         "observer's GPS error yet"))  # fmt: skip
    problems += clutter_problems(radar)
    problems += tracker_problems(picture.trackers, radar)
    if radar.clutter is not None:
        expected = radar.clutter.per_scan + len(picture.targets)
        if expected > MAX_DETECTIONS_PER_SCAN:
            problems.append(("radar.clutter.per_scan", f"expected at most {MAX_DETECTIONS_PER_SCAN} detections a "
                             f"scan with the {len(picture.targets)} targets, got {expected:g} on average"))  # fmt: skip
    return problems


def load_plot_track_config(path: Path) -> PlotTrackConfig:
    """A plot file's tracking config: a picture file's radar, trackers, compare and origin, or
    a file of those keys alone; the first problem as one :class:`InputError`."""
    data = read_yaml(path)
    source = str(path)
    if is_picture(data):
        picture = picture_from_data(data, source, default_name=path.stem)
        return PlotTrackConfig(name=picture.name, description=picture.description, radar=picture.radar,
                               origin=picture.origin, trackers=picture.trackers, compare=picture.compare)  # fmt: skip
    if not isinstance(data, dict):
        raise InputError(source, "", "expected a mapping of config keys at the top level")
    try:
        config = PlotTrackConfig.model_validate(data)
    except ValidationError as exc:
        errors = sorted(exc.errors(), key=lambda err: err["type"] != "extra_forbidden")
        raise InputError(source, *pydantic_problem(errors[0], PlotTrackConfig)) from None
    problems = clutter_problems(config.radar) + tracker_problems(config.trackers, config.radar)
    if problems:
        raise InputError(source, *problems[0])
    if not config.name:
        config = config.model_copy(update={"name": name_from_stem(path.stem, "track")})
    return config


def is_plot_track_config(data: Any) -> bool:
    """Whether parsed YAML configures the tracking of a plot file: a picture, or ``trackers:``."""
    return is_picture(data) or (isinstance(data, dict) and "trackers" in data)


def picture_from_data(data: Any, source: str, default_name: str = "picture") -> PictureScenario:
    """Validate parsed data as a picture; the first problem as one :class:`InputError`."""
    problems, picture = validate_picture(data, source, default_name)
    if problems:
        raise problems[0]
    assert picture is not None
    return picture


def validate_picture(
    data: Any, source: str, default_name: str = "picture"
) -> tuple[list[InputError], PictureScenario | None]:
    """All problems with ``data`` as a picture, and the picture if none."""
    if not isinstance(data, dict):
        return [InputError(source, "", "expected a mapping of scenario keys at the top level")], None
    data = copy.deepcopy(data)  # the distributions are replaced by their nominal values in the copy
    fields, found = random_fields.extract(data)
    found += outside_targets(fields)
    if found:
        return [InputError(source, path, message) for path, message in found], None
    try:
        picture = PictureScenario.model_validate(data)
    except ValidationError as exc:
        errors = sorted(exc.errors(), key=lambda err: err["type"] != "extra_forbidden")
        return [InputError(source, *pydantic_problem(err, PictureScenario)) for err in errors], None
    problems = [InputError(source, path, message) for path, message in picture_problems(picture)]
    if not problems and fields:
        problems = [InputError(source, path, message) for path, message in
                    random_target_problems(picture.targets, picture.duration_s, picture.seed, fields)]  # fmt: skip
        picture = picture.model_copy(update={"random_fields": tuple(f.model_copy(update={"source": source})
                                                                    for f in fields)})  # fmt: skip
    if problems:
        return problems, None
    if not picture.name:
        picture = picture.model_copy(update={"name": name_from_stem(default_name, "picture")})
    return [], picture


def load_picture(path: Path, overrides: typing.Sequence[str] = ()) -> PictureScenario:
    """Read, override and validate one picture file."""
    data = read_yaml(path)
    if overrides and isinstance(data, dict):
        apply_overrides(data, overrides, str(path), PictureScenario)
    return with_targets_beside(picture_from_data(data, str(path), default_name=path.stem), path)


def with_targets_beside(picture: PictureScenario, path: Path) -> PictureScenario:
    """The picture with its recorded targets' and air picture's relative files read from beside
    its file ``path``."""
    air = picture.air_picture
    moved = None if air is None else air.model_copy(update={"file": beside(air.file, path)})
    return picture.model_copy(update={"targets": with_recordings_beside(picture.targets, path), "air_picture": moved})
