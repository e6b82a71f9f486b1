"""What is wrong with a scenario, in one line each: pydantic's errors turned into
``(dotted path, expectation)`` with a close-match hint for unknown keys, and the checks the
schema cannot express (manoeuvres inside the run, filter entries consistent with each other)."""

from __future__ import annotations

import difflib
import reprlib
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from radar_ekf.errors import InputError
from radar_ekf.scenario.clutter import MAX_DETECTIONS_PER_SCAN
from radar_ekf.scenario.error_paths import relevant_errors, user_path
from radar_ekf.scenario.fields import is_type_mismatch
from radar_ekf.scenario.filter_entries import FILTER_KINDS, EkfFilter, ImmFilter, PluginFilter
from radar_ekf.scenario.recording import RecordedTarget
from radar_ekf.scenario.schema import MAX_SAMPLES, Observer, Scenario, Target, TrackConfig, radar_sigmas
from radar_ekf.scenario.unused_keys import (
    association_problems,
    policy_problems,
    restart_problems,
    track_config_problems,
    turn_problems,
)

# An unknown key inside a union's member (the tag pydantic gives it): said as of that kind.
TAG_KINDS = {kind: f"kind {kind}" for kind in FILTER_KINDS}
TAG_KINDS["recorded"] = "a recorded target (one with recording or flights)"


def format_path(loc: typing.Sequence[str | int]) -> str:
    """Dotted path with list indices in brackets: ``target.maneuvers[0].start_s``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic model classes inside an annotation such as ``list[M]``, ``M | None`` or a
    discriminated union ``A | B`` (all of them, in order)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        found += [m for m in _models_in(arg) if m not in found]
    return found


def fields_at(loc: typing.Sequence[str | int], root: type[BaseModel] | None = None) -> list[str]:
    """Field names of the model(s) found by walking ``loc`` from ``root`` (:class:`Scenario`);
    inside a union (the ``filters`` entries) the fields of any of its models."""
    models: list[type[BaseModel]] = [root or Scenario]
    for part in loc:
        if not models:
            return []
        if isinstance(part, int):
            continue
        fields = [m.model_fields[part] for m in models if part in m.model_fields]
        if not fields:
            return []
        models = [m for f in fields for m in _models_in(f.annotation)]
    names: list[str] = []
    for m in models:
        names += [n for n in m.model_fields if n not in names]
    return names


def unknown_key_message(loc: typing.Sequence[str | int], root: type[BaseModel] | None = None) -> str:
    return unknown_key_message_among(str(loc[-1]), fields_at(loc[:-1], root))


def unknown_key_message_among(key: str, known: list[str], where: str = "") -> str:
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    hint = f" (did you mean '{close[0]}'?)" if close and close[0] != key else ""
    listing = f"; expected one of: {', '.join(known)}" if known and not hint else ""
    return f"unknown key{' for ' + where if where else ''}{hint}{listing}"


_SHORT = reprlib.Repr()


_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxstring, _SHORT.maxother = 2, 4, 4, 40, 40


def _describe_input(value: Any) -> str:
    """A short, bounded rendering of a bad value (never walks a large or deep structure)."""
    text = _SHORT.repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


Model = typing.TypeVar("Model", bound=BaseModel)


def validated_mapping(data: Any, source: str, model: type[Model], what: str) -> Model:
    """``data`` (a parsed file) as ``model``, or its first problem as one InputError: not a
    mapping, or pydantic's first error (:func:`first_problem`), or a key the file's settings do
    not use (a track config's, unused_keys.py). ``what`` names the file's kind (``study``, ``sweep``)."""
    if not isinstance(data, dict):
        kind = "an empty file" if data is None else type(data).__name__
        raise InputError(source, "", f"expected a mapping of {what} keys at the top level, got {kind}")
    try:
        result = model.model_validate(data)
    except ValidationError as exc:
        raise InputError(source, *first_problem(exc.errors(), model)) from None
    unused = track_config_problems(result) if isinstance(result, TrackConfig) else []
    if unused:
        raise InputError(source, *unused[0])
    return result


def first_problem(errors: typing.Sequence[Any], root: type[BaseModel]) -> tuple[str, str]:
    """The problem to report of pydantic's ``errors``: an unknown key first (it usually explains
    a "missing" one beside it, a typo), the errors of union members that do not take the value's
    type left out where one does (error_paths.relevant_errors); where no member takes it, one
    line saying each member's expectation (``expected a number, or a string, got [1]``)."""
    errors = sorted(relevant_errors(errors, root) or errors, key=lambda err: err["type"] != "extra_forbidden")
    path, message = pydantic_problem(errors[0], root)
    same = [pydantic_problem(err, root) for err in errors[1:] if is_type_mismatch(str(err["type"]))]
    others = [m for p, m in same if p == path]
    if not others or not is_type_mismatch(str(errors[0]["type"])):
        return path, message
    got = f", got {_describe_input(errors[0]['input'])}" if "input" in errors[0] else ""
    wanted = [m.removeprefix("expected ").removesuffix(got).replace("a valid integer", "an integer") for m in
              [message, *others]]  # fmt: skip
    return path, f"expected {', or '.join(dict.fromkeys(w.replace('a valid ', 'a ') for w in wanted))}{got}"


def pydantic_problem(error: Any, root: type[BaseModel] | None = None) -> tuple[str, str]:
    """(dotted path, message) for one pydantic error, phrased as 'expected ..., got ...';
    ``root`` is the model validated (default :class:`Scenario`): the path is the one written,
    pydantic's union tags dropped (error_paths.py), and an unknown key is hinted from its model's fields."""
    written = user_path(error["loc"], root or Scenario)
    loc = written.parts
    kind = error["type"]
    if kind == "extra_forbidden":
        last_tag = written.tags[-1][1] if written.tags and written.tags[-1][0] == len(loc) - 1 else ""
        known = list(dict.fromkeys(name for model in written.holders for name in model.model_fields))
        return format_path(loc), unknown_key_message_among(str(loc[-1]), known, TAG_KINDS.get(last_tag, ""))
    if kind == "union_tag_invalid":
        tag = (error.get("ctx") or {}).get("tag", "")
        return format_path([*loc, "kind"]), f"expected one of {', '.join(FILTER_KINDS)}, got {tag!r}"
    if kind == "union_tag_not_found":
        return format_path([*loc, "kind"]), f"required field is missing (one of {', '.join(FILTER_KINDS)})"
    if kind == "missing":
        return format_path(loc), "required field is missing"
    message = str(error["msg"])
    if kind == "value_error":  # a model's own check (recording.RecordedTarget): its message says it all
        return format_path(loc), message.removeprefix("Value error, ")
    for prefix in ("Input should be ", "Value should be ", "Value should have ", "List should have "):
        if message.startswith(prefix):
            message = "expected " + ("a list with " if prefix.startswith("List") else "") + message[len(prefix) :]
            break
    message = message.replace("greater than or equal to", ">=").replace("less than or equal to", "<=")
    message = message.replace("greater than", ">").replace("less than", "<")
    if _quoted_number(kind, error.get("input")):
        message += " (a quoted string: remove the quotes)"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        message = f"expected a mapping of keys, got {_describe_input(error.get('input'))}"
    elif "input" in error:
        message += f", got {_describe_input(error['input'])}"
    return format_path(loc), message


def _quoted_number(kind: str, value: Any) -> bool:
    """A number written in quotes, where a number (or a union with one) is expected."""
    if kind in ("float_type", "int_type", "bool_type"):
        return isinstance(value, str)
    if kind == "union_type" and isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return False
        return True
    return False


def sample_count_problems(duration_s: float, dt_s: float) -> list[tuple[str, str]]:
    """A run of more than :data:`MAX_SAMPLES` scans, refused before anything is allocated."""
    samples = duration_s / dt_s
    if samples > MAX_SAMPLES:
        return [
            ("radar.dt_s", f"expected at most {MAX_SAMPLES:,} samples per run (duration_s / dt_s), got {samples:,.0f}")
        ]
    return []


def semantic_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """Checks that span fields: manoeuvre timing and turn rates, initialisation inputs, and keys
    that the settings beside them do not use (unused_keys.py)."""
    problems: list[tuple[str, str]] = []
    if scenario.radar.time_jitter_s >= scenario.radar.dt_s / 2:
        problems.append(
            (
                "radar.time_jitter_s",
                f"expected less than half the sample time "
                f"({scenario.radar.dt_s / 2:g} s), got {scenario.radar.time_jitter_s:g}",
            )
        )
    problems += sample_count_problems(scenario.duration_s, scenario.radar.dt_s)
    if scenario.duration_s < 2 * scenario.radar.dt_s:
        problems.append(
            (
                "duration_s",
                f"expected at least two samples (>= 2 * radar.dt_s = "
                f"{2 * scenario.radar.dt_s:g} s), got {scenario.duration_s:g}",
            )
        )
    if isinstance(scenario.target, Target):
        problems += mover_problems("target", scenario.target, scenario.duration_s)
    problems += _site_problems(scenario)
    problems += _clutter_problems(scenario)
    problems += mover_problems("observer", scenario.observer, scenario.duration_s)
    problems += _filter_problems(scenario)
    init = scenario.filter.init
    if init.method == "assumed":
        for key in ("assumed_speed_mps", "assumed_course_deg", "sigma_speed_mps", "sigma_course_deg"):
            if getattr(init, key) is None:
                problems.append((f"filter.init.{key}", "required when filter.init.method is 'assumed'"))
    return problems


def _clutter_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """A scan's mean count of false alarms within the stated limit (the padded arrays' width)."""
    radar = scenario.radar
    if radar.clutter is None:
        return []
    mean = radar.clutter.expected_per_scan(radar_sigmas(radar))
    if mean <= MAX_DETECTIONS_PER_SCAN:
        return []
    return [("radar.clutter", f"expected at most {MAX_DETECTIONS_PER_SCAN} false alarms a scan on average over the "
             f"region of {' x '.join(f'{2 * c:g}' for c in radar.clutter.cell_sigmas)} sigmas, got {mean:.4g} (lower "
             "the density or cell_sigmas)")]  # fmt: skip


def fixed_radar_problems(observer: Observer, origin: object) -> list[tuple[str, str]]:
    """A radar with a site stands still at the frame's origin, and no other origin is given."""
    moving = [key for key in ("speed_mps", "climb_rate_mps") if getattr(observer, key) != 0.0]
    moving += ["maneuvers"] if observer.maneuvers else []
    moving += ["start"] if (observer.start.x_m, observer.start.y_m, observer.start.z_m) != (0.0, 0.0, 0.0) else []
    problems = [(f"observer.{key}", "expected none with a site (a fixed radar at the frame's origin)")
                for key in moving]  # fmt: skip
    if origin is not None:
        problems.append(("origin", "expected no origin with a site (the site is the frame's origin)"))
    return problems


def _site_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """A fixed radar stands still at the frame's origin; a recorded target needs a geodetic frame."""
    problems: list[tuple[str, str]] = []
    observer = scenario.observer
    target = scenario.target
    recordings = {}
    if isinstance(target, RecordedTarget):
        recordings = (
            {"target.recording": target.recording}
            if target.recording
            else {f"target.flights.{name}": recording for name, recording in (target.flights or {}).items()}
        )
    own_sites = [where for where, recording in recordings.items() if recording is not None and recording.site]
    if observer.site is not None:
        problems += [(f"{where}.site", "expected one site: observer.site or this one, not both") for where in own_sites]
    if observer.site is not None or own_sites:
        problems += fixed_radar_problems(observer, scenario.origin)
    if observer.site is None and scenario.origin is None:
        for where, recording in recordings.items():
            if recording is not None and recording.site is None and where == "target.recording":
                problems.append(("observer.site", "required with target.recording (or its site, or origin): "
                                 "the frame to put the flight in"))  # fmt: skip
            elif recording is not None and recording.site is None:
                problems.append((f"{where}.site", "required without observer.site (or origin): "
                                 "the radar that watched this flight, the frame to put it in"))  # fmt: skip
    return problems


def mover_problems(mover_name: str, mover: Target | Observer, duration_s: float) -> list[tuple[str, str]]:
    """A mover's manoeuvres: inside the run, one after the other, each changing something, a
    turn with a rate; ``final_course_deg`` or ``course_change_deg`` (with a direction)."""
    problems: list[tuple[str, str]] = []
    course = mover.course_deg
    busy_until = 0.0
    for i, man in enumerate(mover.maneuvers):
        here = f"{mover_name}.maneuvers[{i}]"
        if man.start_s >= duration_s:
            problems.append(
                (
                    f"{here}.start_s",
                    f"expected a start time inside the run (< duration_s = {duration_s:g}), got {man.start_s:g}",
                )
            )
        if i > 0 and man.start_s < busy_until:
            problems.append(
                (
                    f"{here}.start_s",
                    f"expected a start after the previous turn ends ({busy_until:g} s), got {man.start_s:g}",
                )
            )
        if (man.final_course_deg is None) == (man.course_change_deg is None):
            problems.append((f"{here}.final_course_deg", "expected exactly one of final_course_deg and "
                             "course_change_deg"))  # fmt: skip
        elif man.course_change_deg is not None and man.direction == "shortest":
            problems.append((f"{here}.direction", "expected clockwise or counterclockwise with "
                             "course_change_deg (a change has no shortest way)"))  # fmt: skip
        sweep = man.sweep_deg(course)
        if sweep != 0.0 and man.turn_rate_dps == 0.0:
            problems.append(
                (f"{here}.turn_rate_dps", f"expected a turn rate > 0 for a course change of {sweep:+g} deg, got 0")
            )
            duration = 0.0
        else:
            duration = abs(sweep) / man.turn_rate_dps if sweep != 0.0 else 0.0
        if mover_name == "target" and man.speed_mps is None and sweep == 0.0 and man.climb_rate_mps is None:
            problems.append(
                (
                    f"{here}.final_course_deg",
                    "expected a change of course, speed or climb "
                    f"rate; this manoeuvre changes nothing (course is already {course:g})",
                )
            )
        busy_until = man.start_s + duration
        course = course + sweep if man.final_course_deg is None else man.final_course_deg
    return problems


PROBABILITY_SUM_TOLERANCE = 1e-9  # rows written to 3 decimals sum to 1 far inside this


PLUGIN_GROUP = "radar_ekf.filters"  # the entry-point group filter plugins register under


def installed_plugin_names() -> list[str]:
    """Names registered under :data:`PLUGIN_GROUP` by installed distributions, sorted."""
    from importlib.metadata import entry_points

    return sorted({ep.name for ep in entry_points(group=PLUGIN_GROUP)})


def imm_matrix_problems(here: str, models: int, transition: list[list[float]],
                        initial: list[float]) -> list[tuple[str, str]]:  # fmt: skip
    """An IMM's transition matrix square in its models with rows summing to 1, and its initial
    probabilities one per model summing to 1 (within :data:`PROBABILITY_SUM_TOLERANCE`)."""
    problems: list[tuple[str, str]] = []
    if len(transition) != models:
        problems.append((f"{here}.transition", f"expected {models} rows (one per model), got {len(transition)}"))
    for r, row in enumerate(transition):
        if len(row) != models:
            problems.append((f"{here}.transition[{r}]", f"expected {models} probabilities, got {len(row)}"))
        elif abs(sum(row) - 1.0) > PROBABILITY_SUM_TOLERANCE:
            problems.append((f"{here}.transition[{r}]", f"expected probabilities summing to 1, got {sum(row):.6g}"))
    if len(initial) != models:
        problems.append((f"{here}.initial_probabilities", f"expected {models} probabilities, got {len(initial)}"))
    elif abs(sum(initial) - 1.0) > PROBABILITY_SUM_TOLERANCE:
        problems.append((f"{here}.initial_probabilities", f"expected probabilities summing to 1, got "
                         f"{sum(initial):.6g}"))  # fmt: skip
    return problems


def _filter_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """Names unique; IMM matrices consistent; plugins installed; parameters only where the Q
    policy, the motion model and the association method use them (unused_keys.py)."""
    problems: list[tuple[str, str]] = []
    seen: set[str] = set()
    for i, entry in enumerate(scenario.filters or []):
        here = f"filters[{i}]"
        if entry.name in seen:
            problems.append((f"{here}.name", f"expected a name not used by another filter, got {entry.name!r}"))
        seen.add(entry.name)
        if isinstance(entry, ImmFilter):
            problems += imm_matrix_problems(here, len(entry.models), entry.transition, entry.initial_probabilities)
            names = [m.name for m in entry.models]
            if len(set(names)) != len(names):
                problems.append((f"{here}.models", "expected distinct model names"))
            for m, model in enumerate(entry.models):
                problems.extend(turn_problems(model, f"{here}.models[{m}]"))
            problems.extend(association_problems(entry.association, f"{here}.association"))
            problems.extend(restart_problems(entry, entry.association, here, scenario.radar.dt_s))
            continue
        if isinstance(entry, PluginFilter):
            installed = installed_plugin_names()
            if entry.plugin not in installed:
                listing = ", ".join(installed) if installed else "none is installed"
                problems.append((f"{here}.plugin", f"expected an installed plugin ({listing}), got {entry.plugin!r}"))
            continue
        if isinstance(entry, EkfFilter):
            problems.extend(turn_problems(entry, here))
            problems.extend(association_problems(entry.association, f"{here}.association"))
        association = entry.association if isinstance(entry, EkfFilter) else None
        problems.extend(restart_problems(entry, association, here, scenario.radar.dt_s))
        problems.extend(policy_problems(entry, here))
    return problems
