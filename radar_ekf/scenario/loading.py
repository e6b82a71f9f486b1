"""Reading scenario, sweep and track files: safe YAML (no tags, aliases or duplicate keys),
``--set`` overrides applied to the raw data, then the schema and the semantic checks. Every
failure is an :class:`~radar_ekf.errors.InputError` naming the file and the field."""

from __future__ import annotations

import copy
import typing
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from radar_ekf.errors import InputError
from radar_ekf.scenario import random_fields
from radar_ekf.scenario.fields import name_from_stem
from radar_ekf.scenario.overrides import apply_overrides
from radar_ekf.scenario.problems import mover_problems, pydantic_problem, semantic_problems, validated_mapping
from radar_ekf.scenario.recording import RecordedTarget, Recording
from radar_ekf.scenario.schema import RadarNoise, Scenario, Target, TrackConfig
from radar_ekf.scenario.yaml_safe import read_yaml


def scenario_from_data(data: Any, source: str, default_name: str = "scenario") -> Scenario:
    """Validate already-parsed data; raise :class:`InputError` on the first problem found
    (``validate_data`` gives all of them)."""
    problems, scenario = validate_data(data, source, default_name)
    if problems:
        raise problems[0]
    assert scenario is not None
    return scenario


def validate_data(data: Any, source: str, default_name: str = "scenario") -> tuple[list[InputError], Scenario | None]:
    """All problems with ``data`` as :class:`InputError` objects, and the scenario if none."""
    if not isinstance(data, dict):
        kind = "an empty file" if data is None else type(data).__name__
        return [InputError(source, "", f"expected a mapping of scenario keys at the top level, got {kind}")], None
    if "targets" in data or "air_picture" in data:  # scenario/picture.py
        expected = ("expected target: (one target) here: a picture of many targets is read by radar-ekf "
                    "simulate, validate and compare")  # fmt: skip
        return [InputError(source, "targets" if "targets" in data else "air_picture", expected)], None
    data = copy.deepcopy(data)  # the distributions are replaced by nominal values in the copy
    fields, found = random_fields.extract(data)
    if found:
        return [InputError(source, path, msg) for path, msg in found], None
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        # An unknown key usually explains a "missing" one beside it (a typo): report it first.
        errors = sorted(exc.errors(), key=lambda err: err["type"] != "extra_forbidden")
        drawn = {f.dotted: f for f in fields}
        problems: list[InputError] = []
        for err in errors:
            path, message = pydantic_problem(err)
            if path in drawn:  # the nominal value of a distribution: say which
                message = f"{drawn[path].describe()} at its nominal value: {message}"
            problems.append(InputError(source, path, message))
        return problems, None
    drawn = {f.dotted: f for f in fields}
    problems = [
        InputError(source, path, f"{drawn[path].describe()} at its nominal value: {msg}" if path in drawn else msg)
        for path, msg in semantic_problems(scenario)
    ]
    if not problems and fields:
        problems = [InputError(source, path, msg) for path, msg in random_field_problems(scenario, fields)]
        fields = [f.model_copy(update={"source": source}) for f in fields]
        scenario = scenario.model_copy(update={"random_fields": tuple(fields)})
    if problems:
        return problems, None
    if not scenario.name:
        scenario = scenario.model_copy(update={"name": name_from_stem(default_name, "scenario")})
    return [], scenario


def with_values(scenario: Scenario, values: dict[random_fields.Path, random_fields.Value], where: str = "") -> Scenario:
    """``scenario`` with its target's drawn fields set to ``values`` (a run's draws, or range
    ends); an :class:`InputError` naming the file, ``where`` (``run 62``) and the values if
    the result is not valid."""
    problems, target = _target_with(scenario, values)
    if problems:
        path, message = problems[0]
        drawn = random_fields.describe_assignment(values)
        raise InputError(drawn_source(scenario), path, f"{message} ({where + ' ' if where else ''}drew {drawn})")
    return scenario.model_copy(update={"target": target})


def drawn_source(scenario: Scenario) -> str:
    """The file a random scenario was read from (for a run's message), else its name."""
    return next((f.source for f in scenario.random_fields if f.source), scenario.name)


def _target_with(
    scenario: Scenario, values: dict[random_fields.Path, random_fields.Value]
) -> tuple[list[tuple[str, str]], Target | RecordedTarget | None]:
    data = {"target": scenario.target.model_dump()}
    for parts, value in values.items():
        random_fields.set_at(data, parts, value)
    kind = type(scenario.target)
    try:
        target = kind.model_validate(data["target"])
    except ValidationError as exc:
        return [(f"target.{path}" if path else "target", message) for path, message in
                (pydantic_problem(err, kind) for err in exc.errors())], None  # fmt: skip
    if isinstance(target, RecordedTarget):
        return [], target
    return mover_problems("target", target, scenario.duration_s), target


def random_field_problems(scenario: Scenario, fields: list[random_fields.RandomField]) -> list[tuple[str, str]]:
    """Each drawn field checked over its whole range: a normal's tails against the field's
    bounds, each range end alone, then the ends together and 500 draws of all the fields
    (random_fields.check_assignments); the first problem found, with the values that make it."""
    ends = random_fields.range_end_problems(fields, lambda values: _target_with(scenario, values)[0])
    if ends:
        return ends
    checks = random_fields.check_assignments(fields, scenario.seed)
    corners = len(checks) - random_fields.CHECK_DRAWS
    failing = [(i, problems) for i, values in enumerate(checks) for problems in [_target_with(scenario, values)[0]]
               if problems]  # fmt: skip
    if not failing:
        return []
    i, problems = failing[0]
    path, message = problems[0]
    values = random_fields.describe_assignment(checks[i])
    if i < corners:
        return [(path, f"{message} when {values} (ends of their ranges)")]
    share = sum(1 for j, _ in failing if j >= corners)
    return [
        (path, f"{message} when {values} ({share} of {random_fields.CHECK_DRAWS} draws made to check the file fail)")
    ]


def load_scenario(path: Path, overrides: typing.Sequence[str] = ()) -> Scenario:
    """Read, override and validate one scenario file."""
    data = read_yaml(path)
    if overrides and isinstance(data, dict):
        apply_overrides(data, overrides, str(path))
    return with_recording_beside(scenario_from_data(data, str(path), default_name=path.stem), path)


def with_recording_beside(scenario: Scenario, path: Path) -> Scenario:
    """A recorded target's files, when relative, are read from beside the scenario file ``path``."""
    target = scenario.target
    if not isinstance(target, RecordedTarget):
        return scenario

    def beside(recording: Recording) -> Recording:
        if Path(recording.file).is_absolute():
            return recording
        return recording.model_copy(update={"file": str(path.parent / recording.file)})

    if target.recording is not None:
        moved = target.model_copy(update={"recording": beside(target.recording)})
    else:
        moved = target.model_copy(update={"flights": {k: beside(v) for k, v in (target.flights or {}).items()}})
    return scenario.model_copy(update={"target": moved})


def check_scenario_file(
    path: Path, extra: typing.Callable[[Scenario], list[tuple[str, str]]] | None = None
) -> list[InputError]:
    """Every problem in one file (for ``radar-ekf validate``); ``extra`` adds checks of a valid
    scenario that need later stages (the truth's geometry)."""
    try:
        data = read_yaml(path)
    except InputError as exc:
        return [exc]
    problems, scenario = validate_data(data, str(path), default_name=path.stem)
    if scenario is not None:
        scenario = with_recording_beside(scenario, path)
    if scenario is not None and extra is not None:
        try:
            problems = [InputError(str(path), where, message) for where, message in extra(scenario)]
        except InputError as exc:  # a file the scenario names (a recording) that cannot be read
            problems = [exc]
    return problems


def load_track_config(path: Path) -> TrackConfig:
    """A track config file, or a full scenario file (it has ``target``) whose truth parts are ignored."""
    data = read_yaml(path)
    source = str(path)
    if isinstance(data, dict) and "target" in data:
        scenario = scenario_from_data(data, source, default_name=path.stem)
        radar = scenario.radar
        return TrackConfig(
            name=scenario.name,
            description=scenario.description,
            radar=RadarNoise(
                sigma_range_m=radar.sigma_range_m,
                sigma_bearing_deg=radar.sigma_bearing_deg,
                sigma_elevation_deg=radar.sigma_elevation_deg,
            ),
            filter=scenario.filter,
            detector=scenario.detector,
            origin=scenario.origin,
        )
    config = validated_mapping(data, source, TrackConfig, "track config")
    if not config.name:
        config = config.model_copy(update={"name": name_from_stem(path.stem, "track")})
    return config
