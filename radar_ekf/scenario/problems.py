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
from radar_ekf.scenario.filter_entries import FILTER_KINDS, EkfFilter, ImmFilter, ImmModel, PluginFilter, UkfFilter
from radar_ekf.scenario.recording import RecordedTarget
from radar_ekf.scenario.schema import MAX_SAMPLES, TARGET_KINDS, Observer, Scenario, Target, radar_sigmas

FILTER_MODELS: dict[str, type[BaseModel]] = {
    "ekf": EkfFilter,
    "imm": ImmFilter,
    "plugin": PluginFilter,
    "ukf": UkfFilter,
}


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
    mapping, or pydantic's first error (an unknown key first: it usually explains a "missing"
    one beside it, a typo). ``what`` names the file's kind (``study``, ``sweep``)."""
    if not isinstance(data, dict):
        kind = "an empty file" if data is None else type(data).__name__
        raise InputError(source, "", f"expected a mapping of {what} keys at the top level, got {kind}")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        errors = sorted(exc.errors(), key=lambda err: err["type"] != "extra_forbidden")
        raise InputError(source, *pydantic_problem(errors[0], model)) from None


def pydantic_problem(error: Any, root: type[BaseModel] | None = None) -> tuple[str, str]:
    """(dotted path, message) for one pydantic error, phrased as 'expected ..., got ...';
    ``root`` is the model validated (default :class:`Scenario`), for unknown-key hints."""
    loc = [p for p in error["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
    # A discriminated union (the `filters` entries) puts the entry's tag in the location:
    # filters[1].ekf.rho is the user's filters[1].rho.
    tags = [p for i, p in enumerate(loc) if i >= 2 and loc[i - 2] == "filters" and isinstance(loc[i - 1], int)
            and p in FILTER_KINDS]  # fmt: skip
    loc = [p for i, p in enumerate(loc) if not (i >= 2 and loc[i - 2] == "filters" and isinstance(loc[i - 1], int)
                                                  and p in FILTER_KINDS)]  # fmt: skip
    # and the target's kind (legs and turns, or recorded) likewise: target.legs.speed_mps is target.speed_mps.
    loc = [p for i, p in enumerate(loc) if not (i == 1 and loc[0] == "target" and p in TARGET_KINDS)]
    kind = error["type"]
    if kind == "extra_forbidden" and tags and len(loc) == 3:
        # an entry's own key: hint from its kind's fields, not the union's
        own = list(FILTER_MODELS[str(tags[0])].model_fields)
        return format_path(loc), unknown_key_message_among(str(loc[-1]), own, f"kind {tags[0]}")
    if kind == "union_tag_invalid":
        tag = (error.get("ctx") or {}).get("tag", "")
        return format_path([*loc, "kind"]), f"expected one of {', '.join(FILTER_KINDS)}, got {tag!r}"
    if kind == "union_tag_not_found":
        return format_path([*loc, "kind"]), f"required field is missing (one of {', '.join(FILTER_KINDS)})"
    if kind == "extra_forbidden":
        return format_path(loc), unknown_key_message(loc, root)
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
    if kind in ("float_type", "int_type", "bool_type") and isinstance(error.get("input"), str):
        message += " (a quoted string: remove the quotes)"
    if "input" in error and kind not in ("model_type", "dict_type"):
        message += f", got {_describe_input(error['input'])}"
    elif kind in ("model_type", "dict_type"):
        message = f"expected a mapping of keys, got {_describe_input(error.get('input'))}"
    return format_path(loc), message


def semantic_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """Checks that span fields: manoeuvre timing and turn rates, initialisation inputs."""
    problems: list[tuple[str, str]] = []
    if scenario.radar.time_jitter_s >= scenario.radar.dt_s / 2:
        problems.append(
            (
                "radar.time_jitter_s",
                f"expected less than half the sample time "
                f"({scenario.radar.dt_s / 2:g} s), got {scenario.radar.time_jitter_s:g}",
            )
        )
    samples = scenario.duration_s / scenario.radar.dt_s
    if samples > MAX_SAMPLES:
        problems.append(
            ("radar.dt_s", f"expected at most {MAX_SAMPLES:,} samples per run (duration_s / dt_s), got {samples:,.0f}")
        )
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
        moving = [key for key in ("speed_mps", "climb_rate_mps") if getattr(observer, key) != 0.0]
        moving += ["maneuvers"] if observer.maneuvers else []
        moving += ["start"] if (observer.start.x_m, observer.start.y_m, observer.start.z_m) != (0.0, 0.0, 0.0) else []
        for key in moving:
            problems.append((f"observer.{key}", "expected none with a site (a fixed radar at the frame's origin)"))
        if scenario.origin is not None:
            problems.append(("origin", "expected no origin with a site (the site is the frame's origin)"))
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


def _turn_problems(entry: EkfFilter | ImmModel, here: str) -> list[tuple[str, str]]:
    """The CT model's parameters on a CV entry are a mistake, not a no-op."""
    if entry.motion == "ct":
        return []
    return [
        (f"{here}.{key}", "only used with motion ct (this one's is cv)")
        for key in ("turn_rate_noise_dps2", "initial_turn_rate_sigma_dps")
        if getattr(entry, key) is not None
    ]


def _filter_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """Names unique; parameters only where the Q policy uses them; IMM matrices consistent."""
    problems: list[tuple[str, str]] = []
    seen: set[str] = set()
    for i, entry in enumerate(scenario.filters or []):
        here = f"filters[{i}]"
        if entry.name in seen:
            problems.append((f"{here}.name", f"expected a name not used by another filter, got {entry.name!r}"))
        seen.add(entry.name)
        if isinstance(entry, ImmFilter):
            models = len(entry.models)
            if len(entry.transition) != models:
                problems.append(
                    (f"{here}.transition", f"expected {models} rows (one per model), got {len(entry.transition)}")
                )
            for r, row in enumerate(entry.transition):
                if len(row) != models:
                    problems.append((f"{here}.transition[{r}]", f"expected {models} probabilities, got {len(row)}"))
                elif abs(sum(row) - 1.0) > PROBABILITY_SUM_TOLERANCE:
                    problems.append(
                        (f"{here}.transition[{r}]", f"expected probabilities summing to 1, got {sum(row):.6g}")
                    )
            if len(entry.initial_probabilities) != models:
                problems.append(
                    (
                        f"{here}.initial_probabilities",
                        f"expected {models} probabilities, got {len(entry.initial_probabilities)}",
                    )
                )
            elif abs(sum(entry.initial_probabilities) - 1.0) > PROBABILITY_SUM_TOLERANCE:
                problems.append(
                    (
                        f"{here}.initial_probabilities",
                        f"expected probabilities summing to 1, got {sum(entry.initial_probabilities):.6g}",
                    )
                )
            names = [m.name for m in entry.models]
            if len(set(names)) != len(names):
                problems.append((f"{here}.models", "expected distinct model names"))
            for m, model in enumerate(entry.models):
                problems.extend(_turn_problems(model, f"{here}.models[{m}]"))
            continue
        if isinstance(entry, PluginFilter):
            installed = installed_plugin_names()
            if entry.plugin not in installed:
                listing = ", ".join(installed) if installed else "none is installed"
                problems.append((f"{here}.plugin", f"expected an installed plugin ({listing}), got {entry.plugin!r}"))
            continue
        if isinstance(entry, EkfFilter):
            problems.extend(_turn_problems(entry, here))
        if entry.window is not None and entry.q_policy != "chi2_window":
            problems.append(
                (f"{here}.window", f"only used with q_policy chi2_window (this filter's is {entry.q_policy})")
            )
        if entry.rho is not None and entry.q_policy != "fading_memory":
            problems.append(
                (f"{here}.rho", f"only used with q_policy fading_memory (this filter's is {entry.q_policy})")
            )
        if entry.q_factor is not None and entry.q_policy == "fixed":
            problems.append((f"{here}.q_factor", "not used with q_policy fixed (Q never changes)"))
    return problems
