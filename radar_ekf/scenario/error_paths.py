"""Pydantic's error locations as the user wrote the path. A location holds, beside the keys and
indices, a tag for each union member an error comes from: a discriminated union's tag (``ekf``,
``recorded``), a member's label (``constrained-float``, ``literal['estimated']``, ``float``, a
model's class name, ``function-after[...]``, ``list[union[...]]``) and ``[key]`` for a mapping's
key. They are dropped by walking the location along the schema's annotations, so that a user's
own key (a flight's name, a study's path ``models[1].sigma_w_mps2``, a plugin parameter named
``float``) is never taken for one; the member a tag names is followed, for an unknown key's hint."""

from __future__ import annotations

import re
import types
import typing
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Tag

from radar_ekf.scenario.fields import is_type_mismatch

SCALAR_LABELS: dict[str, type] = {"float": float, "int": int, "bool": bool, "str": str}


@dataclass
class UserPath:
    """``parts``: the location without tags; ``tags``: (how many parts precede it, the tag) for
    each tag dropped, and whether the location goes on past it (the member took the value's
    type); ``holders``: the model(s) whose field the last part is (the member a tag chose)."""

    parts: list[str | int] = field(default_factory=list)
    tags: list[tuple[int, str, bool]] = field(default_factory=list)
    holders: list[type[BaseModel]] = field(default_factory=list)


def _bare(annotation: Any) -> Any:
    while typing.get_origin(annotation) is Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _members(annotation: Any) -> list[Any]:
    """A union's members (each with its Annotated metadata), None left out; [] if not a union."""
    bare = _bare(annotation)
    if typing.get_origin(bare) not in (typing.Union, types.UnionType):
        return []
    return [m for m in typing.get_args(bare) if m is not type(None)]


def _position(annotation: Any) -> Any:
    """``X | None`` is X (pydantic puts no tag in the location for it); another union stays one."""
    members = _members(annotation)
    return _position(members[0]) if len(members) == 1 else annotation


def _is_model(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _takes_tag(member: Any, tag: str) -> bool:
    """Whether ``tag`` names ``member``: its Tag, its model (by class name or a single-value
    literal field, the discriminator), or its kind of value."""
    if typing.get_origin(member) is Annotated and any(
        isinstance(m, Tag) and m.tag == tag for m in typing.get_args(member)[1:]
    ):
        return True
    bare = _bare(member)
    if _is_model(bare):
        if tag == bare.__name__ or (tag.startswith("function-") and tag.endswith(f", {bare.__name__}]")):
            return True
        return any(typing.get_origin(f.annotation) is Literal and typing.get_args(f.annotation) == (tag,)
                   for f in bare.model_fields.values())  # fmt: skip
    origin = typing.get_origin(bare)
    if tag.startswith("literal["):
        return origin is Literal
    if tag.startswith(("list[", "tuple[", "dict[")):
        return origin is {"l": list, "t": tuple, "d": dict}[tag[0]]
    return bare is SCALAR_LABELS.get(tag.removeprefix("constrained-"))


def _index(annotation: Any, part: str | int) -> tuple[list[Any], bool]:
    """The annotations ``part`` leads to inside ``annotation``, and whether it is a mapping's key."""
    bare = _bare(annotation)
    origin, args = typing.get_origin(bare), typing.get_args(bare)
    if _is_model(bare):
        found = bare.model_fields.get(part) if isinstance(part, str) else None
        return ([] if found is None else [_position(found.annotation)]), False
    if origin in (list, tuple) and isinstance(part, int) and args:
        if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            return ([_position(args[part])] if part < len(args) else []), False
        return [_position(args[0])], False
    if origin is dict and len(args) == 2:
        return [_position(args[1])], True
    return [], False


def _looks_like_a_label(part: str) -> bool:
    """A schema's keys are snake_case; a label is not (``constrained-float``, ``Target``,
    ``literal[...]``) or names a kind of value (``float``)."""
    return part in SCALAR_LABELS or re.fullmatch(r"[a-z_][a-z0-9_]*", part) is None


def user_path(loc: typing.Sequence[str | int], root: type[BaseModel]) -> UserPath:
    """``loc`` (pydantic's) as the path written in the file (module docstring); past the schema
    (``root`` is not the model validated) a part that looks like a label is dropped."""
    out = UserPath(holders=[root])
    here: list[Any] = [root]
    after_key = False
    for i, part in enumerate(loc):
        if after_key and part == "[key]":  # the key itself was refused: the path ends at it
            out.tags.append((len(out.parts), part, False))
            continue
        after_key = False
        members = [m for a in here for m in _members(a)]
        if isinstance(part, str) and members and (all(_members(a) for a in here)
                                                  or any(_takes_tag(m, part) for m in members)):  # fmt: skip
            here = [_position(m) for m in ([m for m in members if _takes_tag(m, part)] or members)]
            out.tags.append((len(out.parts), part, i + 1 < len(loc)))
            continue
        if not here and isinstance(part, str) and _looks_like_a_label(part):  # a location off the schema
            out.tags.append((len(out.parts), part, i + 1 < len(loc)))
            continue
        if isinstance(part, str):
            out.holders = [_bare(a) for a in here if _is_model(_bare(a))]
        out.parts.append(part)
        found = [_index(a, part) for a in here]
        here = [o for options, _ in found for o in options]
        after_key = any(key for _, key in found)
    return out


def relevant_errors(errors: typing.Sequence[Any], root: type[BaseModel]) -> list[Any]:
    """``errors`` without those of a union's members that do not take the value's type, where
    another member does (the value ``{quantity: ..., phase: durin}`` is an objective of that
    kind with a bad phase, not a bad name of an objective): what the user meant."""
    paths = [user_path(err["loc"], root) for err in errors]

    def took(err: Any, tag: tuple[int, str, bool]) -> bool:
        """The location goes on past the tag, or ends at a bound the value broke or at names
        the string is not one of."""
        kind = str(err["type"])
        named = kind == "literal_error" and isinstance(err.get("input"), str)
        return tag[2] or tag[1] == "[key]" or named or not is_type_mismatch(kind)

    def at(path: UserPath, count: int) -> tuple[Any, ...]:
        return tuple(path.parts[:count])

    taken = {(at(p, t[0]), t[0]) for err, p in zip(errors, paths, strict=True) for t in p.tags if took(err, t)}
    return [err for err, p in zip(errors, paths, strict=True)
            if all(took(err, t) or (at(p, t[0]), t[0]) not in taken for t in p.tags)]  # fmt: skip
