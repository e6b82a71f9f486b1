"""The layout's rules, read from the code's own import statements (every ``import`` and
``from ... import`` in a module, at any depth, including the lazy ones inside functions):

- data flows one way: a module imports only from its own stage or an earlier one
  (ARCHITECTURE.md, "Code map");
- the whole ``Scenario`` stops at experiments/: a stage below takes the sections it needs
  (the target's, the radar's), arrays and small settings, never the scenario;
- each third-party engine is confined to the one package that adapts it;
- no module is past the size that keeps it one role (the project's design guide: ~400 lines).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "radar_ekf"

# The stages in the order data flows through them; a module may import from its own stage
# or an earlier one. Keys are module paths relative to the package, or package prefixes.
STAGES: list[tuple[str, ...]] = [
    ("version", "errors", "stats", "portable", "geometry", "files"),  # leaves
    ("scenario",),
    ("truth",),  # a target's motion at the scans: planned, recorded, its manoeuvres
    ("sensor",),  # the radar: measurements, coverage, clutter, the measurement files
    ("tracking",),  # many targets: a track's life (logic), engine-agnostic, for both engines
    ("filters",),  # and the equations (models), the detectors and the initial estimate
    ("evaluation",),  # metrics, phases, track loss, bounds, their reductions
    ("experiments",),  # the first stage that sees a whole Scenario (reports and the faces too)
    ("reports",),
    ("api", "cli"),  # the faces
    ("entry", "__main__", "__init__"),  # the console script and the package's face
]

WHOLE_SCENARIO = "Scenario"
WHOLE = {WHOLE_SCENARIO, "PictureScenario"}  # a scenario of one target, or a picture of many

# Third-party packages that only one place of the package may import.
CONFINED: dict[str, tuple[str, ...]] = {
    "filterpy": ("filters/reference",),
    # executors.py sets a Dask worker's numba thread count to 1 (the workers share the cores)
    "numba": ("filters/fast", "experiments/executors.py"),
    "matplotlib": ("reports/plots",),
    "click": ("cli",),
    "distributed": ("experiments/executors.py",),
    "dask": ("experiments/executors.py",),
    "optuna": ("experiments/tuning_study.py", "experiments/study_storage.py"),
}
MAX_LINES = 400


def modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def relative(path: Path) -> str:
    return path.relative_to(PACKAGE).as_posix()


def stage_of(module: str) -> int:
    """``module`` is dotted and relative to the package (``experiments.compare``)."""
    first = module.split(".")[0]
    for rank, names in enumerate(STAGES):
        if first in names:
            return rank
    raise AssertionError(f"radar_ekf.{module} belongs to no stage: add it to STAGES and to ARCHITECTURE.md")


def imported(path: Path) -> list[str]:
    """Every absolute module name that ``path`` imports."""
    return imported_by(path.read_text(encoding="utf-8"))


def imported_by(source: str) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "radar_ekf":  # from radar_ekf import x: the submodule x, or a name of the face
                names += [f"radar_ekf.{alias.name}" for alias in node.names]
            else:
                names.append(node.module)
    return names


def own_stage(path: Path) -> int:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    if parts[-1] == "__main__":  # ``python -m``'s entry points stand above everything
        return len(STAGES) - 1
    return stage_of(".".join(parts))


def test_imports_flow_one_way() -> None:
    later = [
        f"{relative(path)} (stage {own_stage(path)}) imports {name}"
        for path in modules()
        for name in imported(path)
        if (name == "radar_ekf" and own_stage(path) < stage_of("__init__"))  # the package's face
        or (name.startswith("radar_ekf.") and stage_of(name.removeprefix("radar_ekf.")) > own_stage(path))
    ]
    assert not later, "imports that run back up the stages: " + "; ".join(later)


def scenario_doors() -> set[str]:
    """The scenario/ modules that take or give a whole ``Scenario``: a function of theirs names
    it (or a ``PictureScenario``) in its signature (loading, study loading, the problems found
    in one, ...), read from their code, so a new one is found without being listed. ``schema``
    and ``picture``, where the classes and their sections are defined, are not: their sections
    may be imported, the classes never."""
    doors = set()
    for path in sorted((PACKAGE / "scenario").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                annotations = [a.annotation for a in (*node.args.args, *node.args.kwonlyargs)] + [node.returns]
                names = {n.id for a in annotations if a is not None for n in ast.walk(a) if isinstance(n, ast.Name)}
                if WHOLE & names and path.stem not in {"schema", "picture"}:
                    doors.add(path.stem)
    return doors


def whole_scenario_uses(source: str, doors: set[str]) -> list[str]:
    """What in ``source`` reaches a whole scenario: the name ``Scenario`` (imported, annotated
    or an attribute), a scenario/ module of ``doors`` (:func:`scenario_doors`), or the
    scenario package itself (through which any of them can be reached)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.alias) and node.name in WHOLE:
            found.append(f"import {node.name}")
        elif isinstance(node, ast.Name) and node.id in WHOLE:
            found.append(node.id)
        elif isinstance(node, ast.Attribute) and node.attr in WHOLE:
            found.append(f"...{node.attr}")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == "radar_ekf.scenario":
            found += [f"radar_ekf.scenario.{a.name}" for a in node.names]  # a module of the package, whichever
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == "radar_ekf":
            found += [f"radar_ekf.{a.name}" for a in node.names if a.name == "scenario"]
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name == "radar_ekf.scenario"]
    for name in imported_by(source):
        parts = name.split(".")
        if parts[:2] == ["radar_ekf", "scenario"] and len(parts) > 2 and parts[2] in doors:
            found.append(name)
    return found


def test_only_experiments_and_above_see_a_whole_scenario() -> None:
    """Below experiments/ (the leaves, truth/, sensor/, filters/, evaluation/) a module is
    handed sections, arrays and small frozen settings: the door is experiments/simulation.py
    (and the other experiments that read a scenario). What the imports cannot show (a scenario
    handed down as ``Any`` or ``object``) is left to mypy's strict mode and to review."""
    below, doors = stage_of("experiments"), scenario_doors()
    assert {"loading", "study_loading"} <= doors  # the rule sees what it must
    seen = [
        f"{relative(path)}: {', '.join(sorted(set(uses)))}"
        for path in modules()
        if own_stage(path) < below and not relative(path).startswith("scenario/")
        for uses in [whole_scenario_uses(path.read_text(encoding="utf-8"), doors)]
        if uses
    ]
    assert not seen, "a whole Scenario below experiments/: " + "; ".join(seen)


def test_no_relative_imports() -> None:
    """Every import names its module from the package down, so the rules above read them all."""
    relative_imports = [
        f"{relative(path)}:{node.lineno}"
        for path in modules()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.ImportFrom) and node.level > 0
    ]
    assert not relative_imports, "relative imports: " + ", ".join(relative_imports)


def test_third_party_engines_stay_in_their_adapters() -> None:
    outside = [
        f"{relative(path)} imports {name} (only {' or '.join(CONFINED[name.split('.')[0]])} may)"
        for path in modules()
        for name in imported(path)
        if name.split(".")[0] in CONFINED and not relative(path).startswith(CONFINED[name.split(".")[0]])
    ]
    assert not outside, "; ".join(outside)


def test_modules_stay_small() -> None:
    sizes = {relative(path): len(path.read_text(encoding="utf-8").splitlines()) for path in modules()}
    large = [f"{name}: {lines} lines" for name, lines in sizes.items() if lines > MAX_LINES]
    assert not large, f"split by role (at most {MAX_LINES} lines): " + "; ".join(large)


def test_the_rules_can_fail() -> None:
    """The checks above see what they must: a lazy import inside a function, a later stage,
    a confined package outside its adapter, a module that belongs to no stage."""
    source = "def f():\n    from radar_ekf.reports.run import write_run_results\n    import filterpy.kalman\n"
    assert imported_by(source) == ["radar_ekf.reports.run", "filterpy.kalman"]
    assert stage_of("reports.run") > stage_of("filters.base")
    assert not "models.py".startswith(CONFINED["filterpy"])
    with pytest.raises(AssertionError, match="no stage"):
        stage_of("a_new_module")
    doors = {"loading"}
    assert whole_scenario_uses("from radar_ekf.scenario.schema import Radar, Target\n", doors) == []
    assert whole_scenario_uses("from radar_ekf.scenario.schema import Scenario\n", doors) == ["import Scenario"]
    assert whole_scenario_uses("def f(s: schema.Scenario) -> None: ...\n", doors) == ["...Scenario"]
    assert whole_scenario_uses("def f():\n    from radar_ekf.scenario.loading import with_values\n", doors) == [
        "radar_ekf.scenario.loading"
    ]
    assert whole_scenario_uses("from radar_ekf.scenario import loading\n", doors) == ["radar_ekf.scenario.loading"]
    assert whole_scenario_uses("from radar_ekf import scenario\n", doors) == ["radar_ekf.scenario"]
    assert whole_scenario_uses("import radar_ekf.scenario\n", doors) == ["radar_ekf.scenario"]
    assert stage_of("truth.planned") < stage_of("sensor.measure") < stage_of("evaluation.bounds")


def import_cycles() -> list[list[str]]:
    """Each circle of modules that import one another (deferred imports included), as found
    by a depth-first walk; a package's ``__init__`` counts as the package's own name."""
    graph: dict[str, set[str]] = {}
    for path in modules():
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        name = ".".join(("radar_ekf", *parts[:-1])) if parts[-1] == "__init__" else ".".join(("radar_ekf", *parts))
        graph[name] = {m for m in imported(path) if m.startswith("radar_ekf.")}
    graph = {name: {m for m in targets if m in graph and m != name} for name, targets in graph.items()}
    cycles: list[list[str]] = []
    state: dict[str, int] = {}  # 1: on the walk's path, 2: done
    path: list[str] = []

    def walk(node: str) -> None:
        state[node] = 1
        path.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == 1:
                cycles.append([*path[path.index(target) :], target])
            elif target not in state:
                walk(target)
        path.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            walk(node)
    return cycles


def test_no_module_imports_itself_through_another() -> None:
    """A circle of imports (reference/association.py and reference/ekf.py had one, through a
    deferred import) hides which module serves which."""
    circles = import_cycles()
    assert not circles, "; ".join(" -> ".join(c) for c in circles)
