"""``--set`` overrides: dotted paths into a scenario (``filters[2].models[1].sigma_w_mps2``)
parsed, and a value set at one in the raw data, with the same checks as the file's own keys;
a path may go on into a distribution's parameters (``target.maneuvers[0].start_s.uniform[1]``)."""

from __future__ import annotations

import re
import typing
from typing import Any

import yaml
from pydantic import BaseModel

from radar_ekf.errors import InputError, shown
from radar_ekf.scenario.problems import fields_at, format_path, unknown_key_message
from radar_ekf.scenario.random_fields import DISTRIBUTION_KEYS, is_distribution
from radar_ekf.scenario.yaml_safe import load_yaml_text

_INDEX = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_]*)(?P<idx>(\[\d+\])*)$")


def parse_dotted_path(path: str) -> list[str | int]:
    """``"target.maneuvers[0].start_s"`` (or ``target.maneuvers.0.start_s``) to its parts."""
    parts: list[str | int] = []
    for piece in path.split("."):
        if piece.isdigit():
            parts.append(int(piece))
            continue
        match = _INDEX.match(piece)
        if not match:
            raise ValueError(piece)
        parts.append(match["key"])
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", match["idx"]))
    return parts


def set_checked(data: dict[str, Any], parts: list[str | int], value: Any, source: str, dotted: str,
                root: type[BaseModel] | None = None) -> None:  # fmt: skip
    """Set ``value`` at ``parts`` inside ``data``, checking the path against the schema
    (``root``: the file's model, a single target's :class:`Scenario` by default)."""
    model_loc: list[str | int] = []
    node: Any = data
    in_distribution = plugin_params = False
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise InputError(
                    source,
                    f"--set {dotted}",
                    f"no list item [{part}] at {format_path(model_loc)} (the file has {size})",
                )
        elif (is_distribution(node) or in_distribution) and not plugin_params:
            # a distribution's parameters (target.maneuvers[0].start_s.uniform[1]): checked with
            # the distribution once the file is loaded (random_fields.parse_distribution)
            if in_distribution:
                after = "nothing after" if isinstance(model_loc[-1], int) else "an index [i] after"
                raise InputError(source, f"--set {dotted}", f"expected {after} {format_path(model_loc)}")
            if part not in DISTRIBUTION_KEYS:
                raise InputError(source, f"--set {dotted}", f"expected one of {', '.join(DISTRIBUTION_KEYS)} "
                                 f"after {format_path(model_loc)} (a distribution)")  # fmt: skip
            in_distribution = True
        else:
            known = fields_at(model_loc, root)
            if part not in known:
                raise InputError(source, f"--set {dotted}", unknown_key_message([*model_loc, part], root))
            if not isinstance(node, dict):
                raise InputError(source, f"--set {dotted}", f"{format_path(model_loc)} is not a mapping")
        model_loc.append(part)
        # a plugin's own params: free-form data, never a distribution (random_fields.extract)
        plugin_params = len(model_loc) >= 3 and model_loc[0] == "filters" and model_loc[2] == "params"
        if last:
            node[part] = value
        else:
            if isinstance(part, str) and part not in node:
                node[part] = {}
            node = node[part]


def apply_overrides(data: dict[str, Any], overrides: typing.Sequence[str], source: str,
                    root: type[BaseModel] | None = None) -> None:  # fmt: skip
    """Apply ``--set path.to.key=value`` overrides; each value is parsed as a YAML scalar
    (``safe_load``, never evaluated) and validated with the rest of the file (``root``: its
    model, a picture's :class:`PictureScenario` or a single target's :class:`Scenario`)."""
    for item in overrides:
        if "=" not in item:
            raise InputError(source, f"--set {item}", "expected path.to.key=value")
        dotted, _, text = item.partition("=")
        dotted = dotted.strip()
        try:
            parts = parse_dotted_path(dotted)
        except ValueError:
            raise InputError(source, f"--set {dotted}", "expected a dotted path like radar.dt_s") from None
        try:
            value = load_yaml_text(text) if text.strip() else None
        except (yaml.YAMLError, RecursionError, ValueError, IndexError, AttributeError, TypeError):  # odd tags too
            raise InputError(source, f"--set {dotted}", f"cannot parse value {shown(text)} as YAML") from None
        set_checked(data, parts, value, source, dotted, root)
