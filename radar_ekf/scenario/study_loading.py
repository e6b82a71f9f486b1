"""Reading a study file (scenario/study.py): its scenario, the entry it tunes, and the entry
(and the scenario's ``filter``/``detector`` sections, for ``scenario.`` paths) with a trial's
values set at the space's dotted paths; every problem one ``InputError``."""

from __future__ import annotations

import copy
import typing
from pathlib import Path

from pydantic import TypeAdapter, ValidationError

from radar_ekf.errors import InputError
from radar_ekf.scenario.fields import name_from_stem
from radar_ekf.scenario.filter_entries import FILTER_KINDS, FilterEntry
from radar_ekf.scenario.loading import load_scenario
from radar_ekf.scenario.problems import pydantic_problem, semantic_problems, validated_mapping
from radar_ekf.scenario.schema import Detector, FilterConfig, Scenario
from radar_ekf.scenario.study import SCENARIO_SECTIONS, Study, path_parts
from radar_ekf.scenario.yaml_safe import read_yaml

ENTRY = TypeAdapter(FilterEntry)
Value = float | int | str
SCENARIO = "scenario."
SECTIONS: dict[str, type[FilterConfig] | type[Detector]] = {"filter": FilterConfig, "detector": Detector}


def is_study_data(data: typing.Any) -> bool:
    """A parsed file is a study of ``tune`` (not a scenario): it names a ``scenario`` file and a
    search ``space``."""
    return isinstance(data, dict) and "scenario" in data and "space" in data


def load_study(
    path: Path, default_entries: typing.Callable[[Scenario], list[FilterEntry]] | None = None
) -> tuple[Study, Scenario, FilterEntry]:
    """The study, its scenario (read from beside the study file) and the entry it tunes (one
    of the scenario's ``filters:``, or of ``default_entries(scenario)`` when it has none, as
    compare runs it), each path of its space checked at the ends of its range."""
    source = str(path)
    study = validated_mapping(read_yaml(path), source, Study, "study")
    if not study.name:
        study = study.model_copy(update={"name": name_from_stem(path.stem, "study")})
    scenario_path = Path(study.scenario) if Path(study.scenario).is_absolute() else path.parent / study.scenario
    if not scenario_path.is_file():
        raise InputError(source, "scenario", f"no such file: {scenario_path}")
    scenario = load_scenario(scenario_path)
    entries = list(scenario.filters or (default_entries(scenario) if default_entries else []))
    entry = next((e for e in entries if e.name == study.filter), None)
    if entry is None:
        names = ", ".join(e.name for e in entries) or "none: the scenario has no filters: list"
        raise InputError(source, "filter", f"expected one of the scenario's filters ({names}), got {study.filter!r}")
    if "reference" in study.objectives and scenario.reference is None:
        raise InputError(source, "objective", f"expected a scenario with a reference: table for the reference "
                         f"objective; {scenario_path} has none")  # fmt: skip
    for dotted, parameter in study.space.items():
        if path_parts(dotted) is None:
            raise InputError(source, f"space.{dotted}", "expected a dotted path such as models[1].sigma_w_mps2")
        if dotted.startswith(SCENARIO):
            if not dotted.startswith(SCENARIO_SECTIONS) or not _settable(
                scenario.model_dump(), dotted[len(SCENARIO) :]
            ):
                raise InputError(source, f"space.{dotted}", "expected a field of the scenario's filter or detector "
                                 "section, such as scenario.filter.sigma_w_mps2")  # fmt: skip
        elif value_at(entry, dotted) is None and not _settable(entry.model_dump(), dotted):
            raise InputError(source, f"space.{dotted}", f"expected a field of the {entry.kind} entry {entry.name!r}")
        # the other scenario. paths at their first ends: they may be needed together (an
        # assumed initialisation's speed and course)
        others = {k: v.ends()[0] for k, v in study.space.items() if k.startswith(SCENARIO) and k != dotted}
        for end in parameter.ends():
            try:
                with_values(scenario, entry, {**others, dotted: end}, "space", source)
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
    return _value_in(entry.model_dump(), dotted)


def scenario_value_at(scenario: Scenario, dotted: str) -> Value | None:
    """The scenario's value at ``scenario.<dotted>`` (None if unset or not there)."""
    return _value_in(scenario.model_dump(), dotted[len(SCENARIO) :])


def _value_in(data: dict[str, typing.Any], dotted: str) -> Value | None:
    parts = path_parts(dotted)
    found = _walk(data, parts) if parts else None
    if found is None:
        return None
    node, last = found
    value = node[last] if isinstance(last, int) else node.get(last)
    return value if isinstance(value, (int, float, str)) and not isinstance(value, bool) else None


def _settable(data: dict[str, typing.Any], dotted: str) -> bool:
    parts = path_parts(dotted)
    found = _walk(data, parts) if parts else None
    return found is not None and (isinstance(found[1], int) or found[1] in found[0])


def with_values(
    scenario: Scenario, entry: FilterEntry, values: dict[str, Value], where: str, source: str = ""
) -> tuple[Scenario, FilterEntry]:
    """The scenario and the entry with a trial's ``values`` set: ``scenario.filter.*`` and
    ``scenario.detector.*`` paths in the scenario's sections (what the entry inherits; never
    what is simulated), the others in the entry (:func:`with_parameters`)."""
    own = {k: v for k, v in values.items() if not k.startswith(SCENARIO)}
    inherited = {k[len(SCENARIO) :]: v for k, v in values.items() if k.startswith(SCENARIO)}
    return with_sections(scenario, inherited, where, source), with_parameters(entry, own, where, source)


def with_sections(scenario: Scenario, values: dict[str, Value], where: str, source: str = "") -> Scenario:
    """``scenario`` with ``values`` set at dotted paths into its ``filter`` and ``detector``
    sections, each section validated and the scenario's cross-field checks run again."""
    if not values:
        return scenario
    data = {name: getattr(scenario, name).model_dump() for name in SECTIONS}
    for dotted, value in values.items():
        parts = path_parts(dotted)
        found = _walk(data, parts) if parts else None
        if found is None:
            raise InputError(source, f"{where}.{SCENARIO}{dotted}", "expected a field of the filter or detector "
                             "section")  # fmt: skip
        node, last = found
        node[last] = value
    update = {}
    for name, model in SECTIONS.items():
        try:
            update[name] = model.model_validate(data[name])
        except ValidationError as exc:
            path, message = pydantic_problem(dict(exc.errors()[0]), None)
            raise InputError(source, f"{where}.{SCENARIO}{name}.{path}", message) from None
    tuned = scenario.model_copy(update=update)
    problems = semantic_problems(tuned)
    if problems:
        path, message = problems[0]
        raise InputError(source, f"{where}.{SCENARIO}{path}", message)
    return tuned


def with_parameters(entry: FilterEntry, values: dict[str, Value], where: str, source: str = "") -> FilterEntry:
    """``entry`` with ``values`` set at their dotted paths, validated. An IMM's transition entry
    ``transition[i][j]`` in a row of two sets the row's other entry to ``1 - p``; in a longer row
    whose diagonal is not searched, the diagonal takes up the rest, ``1 - sum_{j != i} p_ij``
    (rows sum to 1)."""
    data = copy.deepcopy(entry.model_dump())
    rows: dict[int, set[int]] = {}  # the longer transition rows searched, and their columns searched
    for dotted, value in values.items():
        parts = path_parts(dotted)
        found = _walk(data, parts) if parts else None
        if found is None:
            raise InputError(source, f"{where}.{dotted}", f"expected a field of the entry {entry.name!r}")
        node, last = found
        node[last] = value
        if parts and parts[0] == "transition" and len(parts) == 3 and isinstance(last, int):
            if len(node) == 2:
                node[1 - last] = 1.0 - float(value)
            elif isinstance(parts[1], int):
                rows.setdefault(parts[1], set()).add(last)
    for i, columns in rows.items():
        if i not in columns:
            row = data["transition"][i]
            row[i] = 1.0 - sum(float(p) for j, p in enumerate(row) if j != i)
    try:
        return ENTRY.validate_python(data)
    except ValidationError as exc:
        error: dict[str, typing.Any] = dict(exc.errors()[0])
        loc = list(error["loc"])
        error["loc"] = tuple(loc[1:] if loc and loc[0] in FILTER_KINDS else loc)  # the union's tag
        path, message = pydantic_problem(error, None)
        raise InputError(source, f"{where}.{path}" if path else where, message) from None
