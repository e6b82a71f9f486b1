"""Sweep files: a grid of dotted-path overrides of a base scenario, resolved into cells.

A sweep file names its base scenario (relative to the sweep file), a grid of overrides
(``radar.sigma_bearing_deg: [0.1, 0.33, 1.0]``), ``mode: product | zip``, the runs per cell,
a root seed and the filters. Each cell's resolved scenario is validated as a scenario file
would be, and its configuration hashed: the hash names the cell's file, so ``--resume``
recognises finished cells.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field

from radar_ekf.errors import InputError
from radar_ekf.experiments.filter_choice import default_filters
from radar_ekf.experiments.geometry_check import geometry_problems
from radar_ekf.experiments.memory import memory_problems
from radar_ekf.scenario.fields import StrictModel
from radar_ekf.scenario.loading import validate_data
from radar_ekf.scenario.overrides import parse_dotted_path, set_checked
from radar_ekf.scenario.problems import validated_mapping
from radar_ekf.scenario.schema import Scenario
from radar_ekf.scenario.yaml_safe import read_yaml
from radar_ekf.version import __version__

MAX_CELLS = 100_000


Scalar = bool | int | float | str | None


LEGACY_FILTERS = ("adaptive_q", "fixed_q")  # the scenario's own detector: adaptive and fixed Q


FilterName = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,39}$")]


def _both_filters() -> list[str]:
    return list(LEGACY_FILTERS)


class Axis(StrictModel):
    """How to label the cells on plots: a name and one value per cell (zip mode)."""

    name: str = Field(min_length=1)
    values: list[float] = Field(min_length=1)


class SweepFile(StrictModel):
    """A sweep over one base scenario."""

    schema_version: Literal[1] = 1
    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
    description: str = ""
    base: str = Field(min_length=1, description="base scenario, relative to the sweep file")
    mode: Literal["product", "zip"] = "product"
    grid: dict[str, list[Scalar]] = Field(min_length=1, description="dotted path -> values")
    axis: Axis | None = None
    runs: int = Field(default=100, ge=1, le=1_000_000)
    seed: int = Field(ge=0, description="root seed of every cell's runs")
    filters: list[FilterName] = Field(
        default_factory=_both_filters,
        min_length=1,
        description="adaptive_q, fixed_q, or names of the base scenario's `filters:` entries (radar-ekf compare's)",
    )
    engine: Literal["fast", "filterpy"] = "fast"


@dataclass(frozen=True)
class Cell:
    """One point of the grid: its overrides, the resolved scenario and the config hash."""

    index: int
    overrides: dict[str, Scalar]
    scenario: Scenario
    digest: str

    @property
    def file_name(self) -> str:
        return f"cell-{self.index:04d}-{self.digest[:16]}.json"


@dataclass(frozen=True)
class Sweep:
    source: Path
    spec: SweepFile
    name: str
    cells: list[Cell]
    runs: int
    digest: str

    @property
    def keys(self) -> list[str]:
        return list(self.spec.grid)

    def axis_values(self) -> tuple[str, list[float | str]]:
        """The x axis of the plots: ``axis`` if given, else the first grid key."""
        if self.spec.axis is not None:
            return self.spec.axis.name, list(self.spec.axis.values)
        first = self.keys[0]
        return first, [typing.cast(float | str, c.overrides[first]) for c in self.cells]


def _canonical(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _cell_digest(scenario: Scenario, index: int, runs: int, spec: SweepFile) -> str:
    payload = {
        "radar_ekf": __version__,
        "scenario": scenario.model_dump(mode="json"),
        "cell": index,
        "runs": runs,
        "filters": list(spec.filters),
        "engine": spec.engine,
    }
    return hashlib.sha256(_canonical(payload).encode()).hexdigest()


def grid_rows(spec: SweepFile, source: str) -> list[dict[str, Scalar]]:
    keys = list(spec.grid)
    values = [spec.grid[k] for k in keys]
    for key, vals in zip(keys, values, strict=True):
        if not vals:
            raise InputError(source, f"grid.{key}", "expected a non-empty list of values")
    if spec.mode == "zip":
        lengths = {len(v) for v in values}
        if len(lengths) != 1:
            detail = ", ".join(f"{k}: {len(v)}" for k, v in zip(keys, values, strict=True))
            raise InputError(source, "grid", f"expected lists of one length in zip mode, got {detail}")
        return [dict(zip(keys, row, strict=True)) for row in zip(*values, strict=True)]
    return [dict(zip(keys, row, strict=True)) for row in itertools.product(*values)]


def is_sweep_data(data: Any) -> bool:
    """A parsed file is a sweep (not a scenario): it names a ``base`` and a ``grid``."""
    return isinstance(data, dict) and "base" in data and "grid" in data


def load_sweep(path: Path, runs: int | None = None) -> Sweep:
    """Read and validate a sweep file and every cell's resolved scenario."""
    source = str(path)
    spec = validated_mapping(read_yaml(path), source, SweepFile, "sweep")
    base_path = (path.parent / spec.base).resolve()
    base_data = read_yaml(base_path)
    if not isinstance(base_data, dict):
        raise InputError(str(base_path), "", "expected a mapping of scenario keys at the top level")
    problems, base = validate_data(copy.deepcopy(base_data), str(base_path), base_path.stem)
    if problems:
        raise problems[0]
    assert base is not None
    known = list(LEGACY_FILTERS) + [e.name for e in base.filters or default_filters(base)]
    for i, name in enumerate(spec.filters):
        if name not in known:
            raise InputError(source, f"filters[{i}]", f"unknown filter {name!r}; expected one of: {', '.join(known)}")
    if len(set(spec.filters)) != len(spec.filters):
        raise InputError(source, "filters", "expected each filter once")
    for key in spec.grid:
        try:
            parse_dotted_path(key)
        except ValueError:
            raise InputError(source, f"grid.{key}", "expected a dotted path like radar.dt_s") from None
        if key == "seed":
            raise InputError(source, "grid.seed", "cannot be swept: the sweep's `seed` is the root seed of every "
                             "cell (cell c, run i draws from SeedSequence(seed, spawn_key=(c, i)))")  # fmt: skip
    cell_count = math.prod(len(v) for v in spec.grid.values()) if spec.mode == "product" else 0
    if cell_count > MAX_CELLS:
        raise InputError(source, "grid", f"expected at most {MAX_CELLS:,} cells, got {cell_count:,}")
    rows = grid_rows(spec, source)
    if spec.axis is not None and len(spec.axis.values) != len(rows):
        raise InputError(
            source, "axis.values", f"expected one value per cell ({len(rows)}), got {len(spec.axis.values)}"
        )
    total_runs = runs if runs is not None else spec.runs
    cells = []
    for index, overrides in enumerate(rows):
        cell_data = copy.deepcopy(base_data)
        for key, value in overrides.items():
            try:
                set_checked(cell_data, parse_dotted_path(key), value, source, key)
            except InputError as exc:
                raise InputError(source, f"grid.{key}", exc.message) from None
        cell_data["seed"] = spec.seed
        problems, scenario = validate_data(cell_data, f"{source} (cell {index})", base.name)
        if problems:
            first = problems[0]
            raise InputError(source, f"grid (cell {index}: {_describe(overrides)}) {first.path}", first.message)
        assert scenario is not None
        for where, message in geometry_problems(scenario) + memory_problems(scenario):
            raise InputError(source, f"grid (cell {index}: {_describe(overrides)}) {where}", message)
        if "adaptive_q" in spec.filters and not scenario.detector.enabled:
            where = f"grid (cell {index}: {_describe(overrides)}) detector.enabled"
            raise InputError(
                source, where, "is false, so the cell has no adaptive-Q filter: drop adaptive_q from `filters`"
            )
        cells.append(Cell(index, overrides, scenario, _cell_digest(scenario, index, total_runs, spec)))
    name = spec.name or path.stem
    digest = hashlib.sha256(_canonical([c.digest for c in cells]).encode()).hexdigest()
    return Sweep(path, spec, name, cells, total_runs, digest)


def _describe(overrides: dict[str, Scalar]) -> str:
    return ", ".join(f"{k}={v}" for k, v in overrides.items())
