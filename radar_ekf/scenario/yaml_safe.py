"""Safe YAML: ``yaml.SafeLoader`` semantics only, with duplicate keys, aliases and non-scalar
keys refused, and YAML 1.2's reading of ``1e-3`` as a number. Every failure is an
:class:`~radar_ekf.errors.InputError` naming the file."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from radar_ekf.errors import InputError
from radar_ekf.files.inputs import read_input_text

# libyaml's parser when PyYAML was built with it (its wheels are): a 1 MiB file in a second,
# where the pure-Python one takes tens of seconds.
_BaseLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
INT_TAG, FLOAT_TAG = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
MAX_EVENTS = 100_000  # parser events (a value, or a collection's start or end) in one file: ~1 s to read


class UniqueKeyLoader(_BaseLoader):  # type: ignore[misc]
    """``yaml.SafeLoader`` (libyaml's where present) that refuses duplicate keys (PyYAML
    silently keeps the last), reads numbers as YAML 1.2's core schema does (``1e-3`` a number;
    YAML 1.1's base-60 ``13:20`` a string, ``010`` decimal 10, not octal 8), with PyYAML's
    digit separators kept (``1_000``, as Python reads it), and, through :func:`load_yaml_text`,
    refuses aliases (``*name``: a scenario needs none, and nested aliases are the "billion
    laughs" bomb that expands exponentially once anything walks the data)."""


def _construct_unique_mapping(loader: UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, str | int | float | bool) and key is not None:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, "expected a plain key (a name), got a list or mapping", mark
            )
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


def _construct_core_int(loader: UniqueKeyLoader, node: yaml.ScalarNode) -> int:
    """YAML 1.2's integers: decimal (a leading 0 is no octal), ``0o`` octal, ``0x`` hex."""
    text = str(loader.construct_scalar(node))
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    return int(text.replace("_", ""), 10)


UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)
UniqueKeyLoader.add_constructor(INT_TAG, _construct_core_int)
UniqueKeyLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in entries if tag not in (INT_TAG, FLOAT_TAG)]
    for first, entries in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
UniqueKeyLoader.add_implicit_resolver(
    INT_TAG, re.compile(r"^(?:[-+]?[0-9][0-9_]*|0o[0-7]+|0x[0-9a-fA-F]+)$"), list("-+0123456789")
)
UniqueKeyLoader.add_implicit_resolver(
    FLOAT_TAG,
    re.compile(
        r"^(?:[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
    ),
    list("-+0123456789."),
)


def load_yaml_text(text: str) -> Any:
    """``text`` read by :class:`UniqueKeyLoader`, an alias refused first (its events only)."""
    for count, event in enumerate(yaml.parse(text, Loader=UniqueKeyLoader)):
        if count >= MAX_EVENTS:  # each value costs ~10 us to resolve and construct in Python
            raise yaml.composer.ComposerError(None, None, f"more than {MAX_EVENTS:,} values and collections: a "
                                              "scenario holds hundreds", event.start_mark)  # type: ignore[arg-type]  # fmt: skip
        if isinstance(event, yaml.events.AliasEvent) or getattr(event, "anchor", None):
            raise yaml.composer.ComposerError(None, None, "anchors and aliases (&name, *name) are not allowed",
                                              event.start_mark)  # type: ignore[arg-type]  # fmt: skip
    return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass


def read_yaml(path: Path) -> Any:
    """Read a YAML file safely; every failure is an :class:`InputError` naming the file."""
    source = str(path)
    text = read_input_text(path, "a YAML file")
    try:
        data = load_yaml_text(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "somewhere"
        problem = exc.problem or exc.context or "invalid YAML"
        if "could not determine a constructor for the tag" in problem:
            tag = problem.rsplit(" ", 1)[-1]
            problem = f"tag {tag} is not allowed (files are read with yaml.safe_load: plain data only)"
        kind = (
            "YAML syntax error"
            if isinstance(exc, yaml.scanner.ScannerError | yaml.parser.ParserError)
            else "YAML error"
        )
        raise InputError(source, "", f"{kind} at {where}: {problem}") from None
    except yaml.YAMLError as exc:
        raise InputError(source, "", f"YAML error: {exc}") from None
    except RecursionError:
        raise InputError(source, "", "YAML nested too deeply to read") from None
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        raise InputError(source, "", f"YAML value that cannot be read ({str(exc).split(':')[0]})") from None
    except (IndexError, AttributeError, TypeError):  # PyYAML's constructors on an explicit tag's odd value
        raise InputError(source, "", "YAML value that cannot be read (an explicit tag such as !!float on a value "
                         "it does not fit)") from None  # fmt: skip
    try:  # libyaml refuses such an escape itself; the pure-Python parser reads it
        odd = _surrogate_at(data, "") if _BaseLoader is yaml.SafeLoader else None
    except RecursionError:
        raise InputError(source, "", "YAML nested too deeply to read") from None
    if odd is not None:  # "\ud800" escaped in YAML: no UTF-8 file can hold it, so no result could
        raise InputError(source, odd.lstrip("."), "expected text, got a lone surrogate (an escape such as \\ud800)")
    return data


def _surrogate_at(data: Any, path: str) -> str | None:
    """The dotted path of the first string (key or value) with a lone surrogate, else None."""
    if isinstance(data, str):
        return path if any("\ud800" <= c <= "\udfff" for c in data) else None
    if isinstance(data, dict):
        for key, value in data.items():
            found = _surrogate_at(key, f"{path}.{key}") or _surrogate_at(value, f"{path}.{key}")
            if found is not None:
                return found
    if isinstance(data, list):
        for i, value in enumerate(data):
            found = _surrogate_at(value, f"{path}[{i}]")
            if found is not None:
                return found
    return None
