"""Random fields in a picture of many targets: a distribution written at any field of a target
(``targets[2].speed_mps: {uniform: [200, 250]}``, ``targets[0].recording.start_s: ...``),
drawn anew for each run as a single target's are (scenario/random_fields.py: the same
distributions, from child 4 of the run's seed, in file order), so each run flies its own
picture. Fields outside ``targets`` stay one value per picture (sweep them instead).

A file is checked when it is read as a single target's is: each field's range ends alone, a
normal's tails, then the ends together and 500 draws of all of them, each assignment as the
targets it changes (their schema, life and manoeuvres); a rare draw that breaks a run's truth
(a target the radar never sees) stops that run with one line naming the draw."""

from __future__ import annotations

import typing
from typing import Any

from pydantic import ValidationError

from radar_ekf.errors import InputError
from radar_ekf.scenario import random_fields
from radar_ekf.scenario.picture_targets import PictureRecordedTarget, PictureTarget, target_problems
from radar_ekf.scenario.problems import pydantic_problem

TARGETS = "targets"

AnyTarget = PictureTarget | PictureRecordedTarget
Values = dict[random_fields.Path, random_fields.Value]
Fields = typing.Sequence[random_fields.RandomField]


def outside_targets(fields: Fields) -> list[tuple[str, str]]:
    """A distribution outside ``targets`` (a single target's ``target`` section, in a picture)."""
    return [(f.dotted, "expected a fixed value: a picture draws its targets' fields only (targets[i]...)")
            for f in fields if f.path[0] != TARGETS]  # fmt: skip


def targets_with(targets: typing.Sequence[AnyTarget], duration_s: float,
                 values: Values) -> tuple[list[tuple[str, str]], list[AnyTarget]]:  # fmt: skip
    """``targets`` with ``values`` set (paths ``("targets", i, ...)``), each changed target
    validated as its own kind, with its life and manoeuvres checked: the problems (dotted
    paths), and the targets."""
    changed: dict[int, dict[str, Any]] = {}
    for parts, value in values.items():
        i = int(parts[1])
        if i not in changed:
            changed[i] = targets[i].model_dump()
        random_fields.set_at(changed[i], parts[2:], value)
    out = list(targets)
    problems: list[tuple[str, str]] = []
    for i, data in changed.items():
        kind = type(targets[i])
        here = f"{TARGETS}[{i}]"
        try:
            out[i] = kind.model_validate(data)
        except ValidationError as exc:
            problems += [(f"{here}.{path}" if path else here, message)
                         for path, message in (pydantic_problem(err, kind) for err in exc.errors())]  # fmt: skip
            continue
        problems += target_problems(here, out[i], duration_s)
    return problems, out


def random_target_problems(targets: typing.Sequence[AnyTarget], duration_s: float, seed: int,
                           fields: Fields) -> list[tuple[str, str]]:  # fmt: skip
    """Each drawn field over its whole range (module docstring); the first problem found, with
    the values that make it."""
    ends = random_fields.range_end_problems(fields, lambda values: targets_with(targets, duration_s, values)[0])
    if ends:
        return ends
    checks = random_fields.check_assignments(fields, seed)
    corners = len(checks) - random_fields.CHECK_DRAWS
    for i, values in enumerate(checks):
        problems = targets_with(targets, duration_s, values)[0]
        if problems:
            path, message = problems[0]
            drawn = random_fields.describe_assignment(values)
            where = ("ends of their ranges" if i < corners else
                     f"one of {random_fields.CHECK_DRAWS} draws made to check the file")  # fmt: skip
            return [(path, f"{message} when {drawn} ({where})")]
    return []


def drawn_targets(targets: typing.Sequence[AnyTarget], duration_s: float, fields: Fields, seed: Any,
                  source: str) -> list[AnyTarget]:  # fmt: skip
    """The targets run ``seed`` (a SeedSequence) flies: its draws of ``fields`` set; a draw the
    file's check missed that breaks them is one :class:`InputError` naming the run and its draw."""
    values = random_fields.draw_values(fields, seed)
    problems, out = targets_with(targets, duration_s, values)
    if problems:
        path, message = problems[0]
        drawn = random_fields.describe_assignment(values)
        raise InputError(source, path, f"{message} (run {seed.spawn_key[-1]} drew {drawn})")
    return out
