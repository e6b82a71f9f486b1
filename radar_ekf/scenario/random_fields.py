"""Random scenario fields: a target field written as a distribution is drawn anew for each run.

    start_s: {uniform: [200, 400]}                 # lo <= x <= hi
    speed_mps: {normal: [400, 20], truncate: [300, 500]}
    direction: {choice: [clockwise, counterclockwise]}

``uniform`` and ``normal`` are for numbers; ``choice`` picks one of its options with equal
probability (numbers or, for a field such as ``direction``, names). A ``normal`` on a field with
bounds (every target number has them) needs ``truncate: [a, b]`` inside them: its tails would
leave them, and a draw is never clipped silently. Only ``target`` fields may be random: the
observer, radar and filter are shared by every run (sweep those instead).

The loader (scenario/loading.py) takes the distributions out of the raw data
(:func:`extract`), validates the scenario with each field at its nominal value (``uniform``:
the midpoint, ``normal``: the mean, ``choice``: the first option) and with each field at the
ends of its range, alone and (up to :data:`MAX_CORNERS` combinations) together, and records
them on the scenario as ``random_fields``. Run ``i`` draws its values from child
:data:`RANDOM_FIELDS_STREAM` of its own seed (scenario/seeds.py), a stream no other draw uses:
the same values whatever ``--runs``, ``--jobs`` or chunking, and the measurement noise of run
``i`` is the same as without the distributions.
"""

from __future__ import annotations

import itertools
import math
import typing
from typing import Any, Literal

import numpy as np
from pydantic import Field

from radar_ekf.scenario.fields import StrictModel
from radar_ekf.scenario.seeds import RANDOM_FIELDS_STREAM, child_stream

DISTRIBUTIONS = ("uniform", "normal", "choice")
DISTRIBUTION_KEYS = (*DISTRIBUTIONS, "truncate")
RANDOM_SECTIONS = ("target", "targets")  # a picture's targets too (scenario/picture_draws.py)
MIN_TRUNCATED_MASS = 0.01  # a truncation keeping less of the normal than this is refused (rejection cost)
MAX_CORNERS = 256  # combinations of range ends checked together; more fields are checked one by one
MAX_CHOICES = 100
CHECK_DRAWS = 500  # draws made when a file is read, beside the range ends, to find values that break it
CHECK_STREAM = 0x7E57  # their stream: SeedSequence([seed, CHECK_STREAM]), apart from every run's
# Fields that stay one value per scenario: the truth's white noise is also the bounds' model of it.
NOT_RANDOM = {("target", "process_noise_mps2"): "the truth's white noise is one per scenario (sweep it instead)"}

Value = float | str
Path = tuple[str | int, ...]


class RandomField(StrictModel):
    """One drawn field: its path in the scenario and its distribution."""

    path: tuple[str | int, ...] = Field(min_length=1)
    distribution: Literal["uniform", "normal", "choice"]
    values: tuple[float | str, ...] = Field(min_length=1)  # (lo, hi), (mean, sd) or the options
    truncate: tuple[float, float] | None = None
    source: str = Field(default="", exclude=True)  # the file, for a run's message (not in dumps or hashes)

    @property
    def dotted(self) -> str:
        return format_parts(self.path)

    def nominal(self) -> Value:
        """The value the scenario holds where one value is needed (the nominal scenario)."""
        if self.distribution == "uniform":
            return 0.5 * (float(self.values[0]) + float(self.values[1]))
        if self.distribution == "normal":
            return float(self.values[0])
        return self.values[0]

    def extremes(self) -> list[Value]:
        """The values that bound the range: the ends of a uniform or of a truncation, every option."""
        if self.distribution == "uniform":
            return [float(self.values[0]), float(self.values[1])]
        if self.distribution == "normal":
            assert self.truncate is not None  # refused untruncated on a bounded field (every target number)
            return [self.truncate[0], self.truncate[1]]
        return list(dict.fromkeys(self.values))

    def draw(self, rng: np.random.Generator) -> Value:
        """One draw: ``uniform(lo, hi)``; a normal redrawn until inside its truncation (at least
        :data:`MIN_TRUNCATED_MASS` of it, so a few draws at most on average); an option."""
        if self.distribution == "uniform":
            return float(rng.uniform(float(self.values[0]), float(self.values[1])))
        if self.distribution == "normal":
            mean, sd = float(self.values[0]), float(self.values[1])
            while True:
                value = float(rng.normal(mean, sd))
                if self.truncate is None or self.truncate[0] <= value <= self.truncate[1]:
                    return value
        return self.values[int(rng.integers(len(self.values)))]

    def describe(self) -> str:
        """``U(200, 400)``, ``N(400, 20) truncated to [300, 500]``, ``one of a, b``."""
        if self.distribution == "uniform":
            return f"U({self.values[0]:g}, {self.values[1]:g})"
        if self.distribution == "normal":
            cut = f" truncated to [{self.truncate[0]:g}, {self.truncate[1]:g}]" if self.truncate else ""
            return f"N({self.values[0]:g}, {self.values[1]:g}){cut}"
        return "one of " + ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in self.values)


def format_parts(parts: typing.Sequence[str | int]) -> str:
    """``target.maneuvers[0].start_s`` from its parts."""
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def is_distribution(node: Any) -> bool:
    """A mapping of distribution keys (``uniform``, ``normal``, ``choice``, ``truncate``) with
    one distribution in it: no scenario model has such keys, so it cannot be a section."""
    return (
        isinstance(node, dict)
        and bool(node)
        and all(isinstance(k, str) and k in DISTRIBUTION_KEYS for k in node)
        and any(k in node for k in DISTRIBUTIONS)
    )


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _pair(node: dict[str, Any], key: str, what: str) -> tuple[float, float] | str:
    value = node[key]
    if not (isinstance(value, list) and len(value) == 2 and all(_number(v) for v in value)):
        return f"expected {key}: [{what}] (two numbers), got {value!r}"
    return float(value[0]), float(value[1])


def normal_mass(mean: float, sd: float, low: float, high: float) -> float:
    """P(low <= X <= high) for X ~ N(mean, sd^2)."""
    cdf = [0.5 * (1.0 + math.erf((b - mean) / (sd * math.sqrt(2.0)))) for b in (low, high)]
    return cdf[1] - cdf[0]


def parse_distribution(parts: Path, node: dict[str, Any]) -> RandomField | str:
    """The :class:`RandomField` at ``parts``, or what is wrong with ``node`` (one phrase)."""
    kinds = [k for k in DISTRIBUTIONS if k in node]
    if len(kinds) > 1:
        return f"expected one distribution, got {' and '.join(kinds)}"
    kind = kinds[0]
    if "truncate" in node and kind != "normal":
        return f"truncate is for a normal; a {kind} is already bounded"
    if kind == "choice":
        options = node["choice"]
        if not (isinstance(options, list) and 1 <= len(options) <= MAX_CHOICES):
            return f"expected choice: [a, b, ...] (1 to {MAX_CHOICES} options), got {options!r}"
        if not all(_number(v) or isinstance(v, str) for v in options):
            return f"expected numbers or names as the options of choice, got {options!r}"
        values = tuple(float(v) if _number(v) else str(v) for v in options)
        return RandomField(path=parts, distribution="choice", values=values)
    pair = _pair(node, kind, "lo, hi" if kind == "uniform" else "mean, sd")
    if isinstance(pair, str):
        return pair
    if kind == "uniform":
        if pair[0] == pair[1]:
            return f"expected uniform: [lo, hi] with lo < hi, got [{pair[0]:g}, {pair[1]:g}] (a fixed value: write it)"
        if pair[0] > pair[1]:
            return f"expected uniform: [lo, hi] with lo < hi, got [{pair[0]:g}, {pair[1]:g}]"
        return RandomField(path=parts, distribution="uniform", values=pair)
    if not pair[1] > 0.0:
        return f"expected normal: [mean, sd] with sd > 0, got sd = {pair[1]:g} (a fixed value: write it)"
    truncate = None
    if "truncate" in node:
        cut = _pair(node, "truncate", "a, b")
        if isinstance(cut, str):
            return cut
        if not cut[0] < cut[1]:
            return f"expected truncate: [a, b] with a < b, got [{cut[0]:g}, {cut[1]:g}]"
        mass = normal_mass(pair[0], pair[1], *cut)
        if mass < MIN_TRUNCATED_MASS:
            return (f"expected a truncation that keeps at least {MIN_TRUNCATED_MASS:.0%} of the normal, "
                    f"got {mass:.2g} of it inside [{cut[0]:g}, {cut[1]:g}]")  # fmt: skip
        truncate = cut
    return RandomField(path=parts, distribution="normal", values=pair, truncate=truncate)


def extract(data: Any) -> tuple[list[RandomField], list[tuple[str, str]]]:
    """The distributions in raw scenario data, each replaced in ``data`` by its nominal value
    (in place), and the problems found: a distribution outside ``target``, a malformed one."""
    fields: list[RandomField] = []
    problems: list[tuple[str, str]] = []

    def walk(node: Any, parts: Path) -> None:
        items: typing.Iterable[tuple[str | int, Any]]
        if isinstance(node, dict):
            items = list(node.items())
        elif isinstance(node, list):
            items = list(enumerate(node))
        else:
            return
        for key, child in items:
            here = (*parts, key)
            if len(here) == 3 and here[0] == "filters" and key == "params":
                continue  # a plugin's own parameters: free-form, never a scenario field
            if not is_distribution(child):
                walk(child, here)
                continue
            dotted = format_parts(here)
            if here in NOT_RANDOM:
                problems.append((dotted, f"cannot be random: {NOT_RANDOM[here]}"))
                continue
            if here[0] not in RANDOM_SECTIONS:
                problems.append((dotted, f"a random value is drawn per run for target fields only; "
                                 f"{here[0]} is shared by every run (sweep it instead)"))  # fmt: skip
                continue
            parsed = parse_distribution(here, child)
            if isinstance(parsed, str):
                problems.append((dotted, parsed))
                continue
            fields.append(parsed)
            node[key] = parsed.nominal()

    if isinstance(data, dict) and "random_fields" in data:
        problems.append(("random_fields", "is filled by the loader: write a distribution at its field instead"))
    walk(data, ())
    return fields, problems


def set_at(data: Any, parts: Path, value: Any) -> None:
    """``data[parts[0]][parts[1]]... = value`` (the path exists: it came from the same data)."""
    node = data
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value


def corner_assignments(fields: typing.Sequence[RandomField]) -> list[dict[Path, Value]]:
    """Every combination of the fields' range ends (:meth:`RandomField.extremes`), if there are
    at most :data:`MAX_CORNERS`; else each field's ends alone, the others at their nominal."""
    ends = [f.extremes() for f in fields]
    if math.prod(len(e) for e in ends) <= MAX_CORNERS:
        return [dict(zip([f.path for f in fields], combo, strict=True)) for combo in itertools.product(*ends)]
    return [{f.path: value} for f, values in zip(fields, ends, strict=True) for value in values]


def check_assignments(fields: typing.Sequence[RandomField], seed: int) -> list[dict[Path, Value]]:
    """What a file is checked at when it is read: every combination of the range ends
    (:func:`corner_assignments`), then :data:`CHECK_DRAWS` draws of all the fields from a
    stream of the scenario's seed that no run uses. A value that breaks the scenario only
    inside a range (a turn's length is not monotone in its final course) is found by the
    draws when it is not rare; a run that still draws one stops with a one-line error."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, CHECK_STREAM]))
    drawn = [{f.path: f.draw(rng) for f in fields} for _ in range(CHECK_DRAWS)]
    return corner_assignments(fields) + drawn


def draw_values(fields: typing.Sequence[RandomField], seed: np.random.SeedSequence) -> dict[Path, Value]:
    """Run ``seed``'s values of ``fields``, in file order, from its child
    :data:`RANDOM_FIELDS_STREAM` (the same as ``seed.spawn(5)[4]``)."""
    rng = child_stream(seed, RANDOM_FIELDS_STREAM)
    return {f.path: f.draw(rng) for f in fields}


def flight_of(path: typing.Sequence[str | int]) -> str | None:
    """The flight a field belongs to (``target.flights.<name>...``), None for any other field."""
    return str(path[2]) if len(path) > 3 and tuple(path[:2]) == ("target", "flights") else None


def idle_paths(values: dict[Path, Value], flight: str | None) -> set[Path]:
    """The drawn fields a run does not use: those of ``target.flights.<name>`` for every flight
    but the one it flies (its draw of ``target.flight``, else ``flight``, the scenario's)."""
    flown = values.get(("target", "flight"), flight)
    return {p for p in values if flight_of(p) not in (None, flown)}


def describe_assignment(values: dict[Path, Value]) -> str:
    """``target.maneuvers[0].start_s = 400, ...`` (for a message)."""
    return ", ".join(f"{format_parts(p)} = {v:g}" if isinstance(v, float) else f"{format_parts(p)} = {v}"
                     for p, v in values.items())  # fmt: skip


UNBOUNDED = 1e300  # a normal's tail, as a value: refused by every bounded field


Problems = list[tuple[str, str]]


def range_end_problems(fields: typing.Sequence[RandomField],
                       problems_at: typing.Callable[[dict[Path, Value]], Problems]) -> Problems:  # fmt: skip
    """Each field alone over its range, by ``problems_at`` (the problems of the scenario with
    those values set): an untruncated normal whose tails leave the field's bounds, then each
    end of its range (each option of a choice); the first problem, with the value that makes it."""
    for field in fields:
        if field.distribution == "normal" and field.truncate is None:
            for tail in (-UNBOUNDED, UNBOUNDED):
                if problems_at({field.path: tail}):
                    return [(field.dotted, f"{field.describe()}: its tails leave this field's bounds; "
                             "add truncate: [a, b] inside them")]  # fmt: skip
        for value in field.extremes():
            for path, message in problems_at({field.path: value}):
                shown = f"{value:g}" if isinstance(value, float) else str(value)
                if path == field.dotted:
                    reach = f"option {shown} of the choice" if field.distribution == "choice" else (
                        f"{field.describe()} reaches {shown}")  # fmt: skip
                    return [(path, f"{reach}: {message}")]
                return [(path, f"{message} when {field.dotted} = {shown} ({field.describe()})")]
    return []
