"""Reading a study file (scenario/study.py): its scenario, the entry it tunes, and the entry
with a trial's values set at the space's dotted paths; every problem one ``InputError``."""

from __future__ import annotations

import copy
import typing
from pathlib import Path

from pydantic import TypeAdapter, ValidationError

from radar_ekf.errors import InputError
from radar_ekf.scenario.fields import name_from_stem
from radar_ekf.scenario.filter_entries import FILTER_KINDS, FilterEntry
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.scenario.problems import pydantic_problem, validated_mapping
from radar_ekf.scenario.schema import Scenario
from radar_ekf.scenario.study import Study, path_parts
from radar_ekf.scenario.yaml_safe import read_yaml

ENTRY = TypeAdapter(FilterEntry)
Value = float | int | str


def load_study(path: Path) -> tuple[Study, Scenario, FilterEntry]:
    """The study, its scenario (read from beside the study file) and the entry it tunes, each
    path of its space checked at the ends of its range."""
    source = str(path)
    study = validated_mapping(read_yaml(path), source, Study, "study")
    if not study.name:
        study = study.model_copy(update={"name": name_from_stem(path.stem, "study")})
    scenario_path = Path(study.scenario) if Path(study.scenario).is_absolute() else path.parent / study.scenario
    if not scenario_path.is_file():
        raise InputError(source, "scenario", f"no such file: {scenario_path}")
    scenario = load_scenario(scenario_path)
    entries = list(scenario.filters or [])
    entry = next((e for e in entries if e.name == study.filter), None)
    if entry is None:
        names = ", ".join(e.name for e in entries) or "none: the scenario has no filters: list"
        raise InputError(source, "filter", f"expected one of the scenario's filters ({names}), got {study.filter!r}")
    for dotted, parameter in study.space.items():
        if path_parts(dotted) is None:
            raise InputError(source, f"space.{dotted}", "expected a dotted path such as models[1].sigma_w_mps2")
        if value_at(entry, dotted) is None and not _settable(entry, dotted):
            raise InputError(source, f"space.{dotted}", f"expected a field of the {entry.kind} entry {entry.name!r}")
        for end in parameter.ends():
            try:
                with_parameters(entry, {dotted: end}, "space", source)
            except InputError as exc:
                raise InputError(source, f"space.{dotted}", f"at {end!r}: {exc.message}") from None
    return study, scenario, entry


def _walk(data: typing.Any, parts: list[str | int]) -> tuple[typing.Any, str | int] | None:
    """The container holding the last part, and that part; None if the path leaves the data."""
    node = data
    for part in parts[:-1]:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    last = parts[-1]
    if isinstance(last, int) and not (isinstance(node, list) and last < len(node)):
        return None
    if isinstance(last, str) and not isinstance(node, dict):
        return None
    return node, last


def value_at(entry: FilterEntry, dotted: str) -> Value | None:
    """The entry's value at ``dotted`` (None if unset or not there)."""
    parts = path_parts(dotted)
    found = _walk(entry.model_dump(), parts) if parts else None
    if found is None:
        return None
    node, last = found
    value = node[last] if isinstance(last, int) else node.get(last)
    return value if isinstance(value, (int, float, str)) and not isinstance(value, bool) else None


def _settable(entry: FilterEntry, dotted: str) -> bool:
    parts = path_parts(dotted)
    found = _walk(entry.model_dump(), parts) if parts else None
    return found is not None and (isinstance(found[1], int) or found[1] in found[0])


def with_parameters(entry: FilterEntry, values: dict[str, Value], where: str, source: str = "") -> FilterEntry:
    """``entry`` with ``values`` set at their dotted paths, validated. An IMM's transition entry
    ``transition[i][j]`` in a row of two sets the row's other entry to ``1 - p`` (rows sum to 1)."""
    data = copy.deepcopy(entry.model_dump())
    for dotted, value in values.items():
        parts = path_parts(dotted)
        found = _walk(data, parts) if parts else None
        if found is None:
            raise InputError(source, f"{where}.{dotted}", f"expected a field of the entry {entry.name!r}")
        node, last = found
        node[last] = value
        if parts and parts[0] == "transition" and len(parts) == 3 and isinstance(last, int) and len(node) == 2:
            node[1 - last] = 1.0 - float(value)
    try:
        return ENTRY.validate_python(data)
    except ValidationError as exc:
        error: dict[str, typing.Any] = dict(exc.errors()[0])
        loc = list(error["loc"])
        error["loc"] = tuple(loc[1:] if loc and loc[0] in FILTER_KINDS else loc)  # the union's tag
        path, message = pydantic_problem(error, None)
        raise InputError(source, f"{where}.{path}" if path else where, message) from None
