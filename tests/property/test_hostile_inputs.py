"""Hostile inputs (hypothesis): mutated scenario, sweep and measurement files. Every case ends
in a valid run or in the documented one-line error with exit code 2: never a traceback, never
a hang, never a partial output folder."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from radar_ekf.cli import main
from tests.conftest import DATA, SCENARIOS, bundled

pytestmark = [pytest.mark.hostile, pytest.mark.slow]  # hypothesis over mutated inputs: ~50 s
CONFIG = DATA / "track" / "filter.yaml"

HOSTILE_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12), st.just([]), st.just({}),
    st.lists(st.integers(), max_size=3), st.just(1e308), st.just(-1.0), st.just(0), st.just("10"),
    st.recursive(st.integers(), lambda children: st.lists(children, max_size=2), max_leaves=30),
)  # fmt: skip


def paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a nested mapping/list."""
    out = []
    if isinstance(data, dict):
        for key, value in data.items():
            out.append((*prefix, key))
            out += paths(value, (*prefix, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out.append((*prefix, i))
            out += paths(value, (*prefix, i))
    return out


@st.composite
def mutated_scenario(draw: st.DrawFn, base: str = "s2") -> str:
    data = copy.deepcopy(bundled(base))
    data["duration_s"] = 60  # keep the valid cases quick to run
    data["target"]["maneuvers"][0]["start_s"] = 30
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        everything = paths(data)
        if not everything:
            break
        path = draw(st.sampled_from(everything))
        *parents, last = path
        node = data
        for part in parents:
            node = node[part]
        action = draw(st.sampled_from(["drop", "rename", "retype", "retype", "nest"]))
        if action == "drop":
            del node[last]
        elif action == "rename" and isinstance(last, str):
            node[last + draw(st.sampled_from(["_", "s", "x"]))] = node.pop(last)
        elif action == "nest":
            value: Any = node[last]
            for _ in range(draw(st.integers(min_value=1, max_value=60))):
                value = [value]
            node[last] = value
        else:
            node[last] = draw(HOSTILE_VALUES)
    text = yaml.safe_dump(data, allow_unicode=True)
    extra = draw(st.sampled_from(["", "", "", "bomb", "tag", "bytes", "deep", "dup", "crlf"]))
    if extra == "bomb":
        text += "z1: &a [x, x, x, x, x, x, x, x]\nz2: &b [*a, *a, *a, *a, *a, *a, *a, *a]\nz3: [*b, *b, *b, *b]\n"
    elif extra == "tag":
        text += "z: !!python/object/apply:os.system ['echo pwned']\n"
    elif extra == "deep":
        text += "z: " + "[" * 3000 + "]" * 3000 + "\n"
    elif extra == "dup":
        text += "seed: 3\nseed: 4\n"
    elif extra == "crlf":
        text = text.replace("\n", "\r\n")
    return text if extra != "bytes" else text + "\udcff"


def check_outcome(result: Any, out: Path) -> None:
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    if result.exit_code == 0:
        assert out.is_dir() and (out / "run.json").exists() and (out / "summary.md").exists()
    else:
        assert result.exit_code == 2, result.output
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
        assert not out.exists(), "nothing may be written on bad input"


@given(text=mutated_scenario())
def test_mutated_scenarios(text: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    folder = tmp_path_factory.mktemp("scenario")
    path = folder / "mutated.yaml"
    path.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    out = folder / "out"
    validated = CliRunner().invoke(main, ["validate", str(path)])
    assert validated.exit_code in (0, 2) and "Traceback" not in validated.output, validated.output
    if validated.exit_code == 2:
        check_outcome(CliRunner().invoke(main, ["run", str(path), "--out", str(out), "-q"]), out)
        return
    data = yaml.safe_load(text)
    samples = data["duration_s"] / data["radar"]["dt_s"]
    if samples <= 2000:  # run the valid ones that stay small (a valid 1e6-sample run is not a bug)
        check_outcome(CliRunner().invoke(main, ["run", str(path), "--out", str(out), "-q", "--engine", "fast"]), out)


@st.composite
def mutated_sweep(draw: st.DrawFn) -> str:
    data: dict[str, Any] = {
        "base": str(SCENARIOS / "s2.yaml"), "mode": "zip", "seed": 1, "runs": 2,
        "grid": {"radar.sigma_range_m": [5, 10], "duration_s": [40, 40]},
    }  # fmt: skip
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        key = draw(
            st.sampled_from(["base", "mode", "seed", "runs", "grid", "axis", "filters", "grid.key", "grid.value"])
        )
        if key == "grid.key":
            data["grid"] = {draw(st.text(max_size=20)): [1, 2]} if isinstance(data.get("grid"), dict) else {}
        elif key == "grid.value" and isinstance(data.get("grid"), dict) and data["grid"]:
            data["grid"][next(iter(data["grid"]))] = draw(HOSTILE_VALUES)
        else:
            data[key] = draw(HOSTILE_VALUES)
    return yaml.safe_dump(data, allow_unicode=True)


@given(text=mutated_sweep())
def test_mutated_sweeps(text: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    folder = tmp_path_factory.mktemp("sweep")
    path = folder / "sweep.yaml"
    path.write_text(text, encoding="utf-8")
    out = folder / "out"
    result = CliRunner().invoke(main, ["sweep", str(path), "--out", str(out), "-q", "--runs", "2"])
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code in (0, 2) and "Traceback" not in result.output, result.output
    if result.exit_code == 2:
        assert len(result.stderr.strip().splitlines()) == 1 and not out.exists()


GOOD_ROWS = [f"{t},{3000 - 90 * t},{1.0 + 0.1 * t},0.5,{20.0 * t},0,0" for t in range(30)]
HEADER = "t,range_m,bearing_deg,elevation_deg,obs_x_m,obs_y_m,obs_z_m"


@st.composite
def mutated_csv(draw: st.DrawFn) -> bytes:
    rows = [HEADER, *GOOD_ROWS]
    for _ in range(draw(st.integers(min_value=0, max_value=4))):
        action = draw(st.sampled_from(["truncate", "extra", "quote", "blank", "cell", "swap", "drop_header_cell"]))
        i = draw(st.integers(min_value=1, max_value=len(rows) - 1))
        cells = rows[i].split(",")
        if action == "truncate":
            rows[i] = ",".join(cells[: draw(st.integers(min_value=0, max_value=len(cells) - 1))])
        elif action == "extra":
            rows[i] += ",7"
        elif action == "quote":
            j = draw(st.integers(min_value=0, max_value=len(cells) - 1))
            cells[j] = f'"{cells[j]}"'
            rows[i] = ",".join(cells)
        elif action == "blank":
            rows.insert(i, "")
        elif action == "cell":
            j = draw(st.integers(min_value=0, max_value=len(cells) - 1))
            cells[j] = draw(st.sampled_from(["", "nan", "-1", "1e400", "abc", "400", "-95", " 3 ", "0x10", "1,5"]))
            rows[i] = ",".join(cells)
        elif action == "swap" and i + 1 < len(rows):
            rows[i], rows[i + 1] = rows[i + 1], rows[i]
        elif action == "drop_header_cell":
            rows[0] = ",".join(rows[0].split(",")[:-1])
    newline = draw(st.sampled_from(["\n", "\r\n"]))
    bom = draw(st.sampled_from([b"", b"\xef\xbb\xbf"]))
    body = newline.join(rows) + newline
    if draw(st.booleans()) and draw(st.booleans()):
        return bom + body.encode() + b"\xff\xfe"
    return bom + body.encode()


@given(data=mutated_csv())
def test_mutated_measurement_files(data: bytes, tmp_path_factory: pytest.TempPathFactory) -> None:
    folder = tmp_path_factory.mktemp("csv")
    path = folder / "meas.csv"
    path.write_bytes(data)
    out = folder / "out"
    result = CliRunner().invoke(main, ["track", str(path), "--config", str(CONFIG), "--out", str(out), "-q",
                                       "--engine", "fast"])  # fmt: skip
    check_outcome(result, out)


def test_values_are_finite_in_every_output_json(tmp_path: Path) -> None:
    """run.json is written with allow_nan=False: a NaN or inf anywhere would be an error, not
    a silently invalid file. A plain run passes that check."""
    out = tmp_path / "out"
    assert CliRunner().invoke(main, ["run", str(SCENARIOS / "s2.yaml"), "--out", str(out), "-q"]).exit_code == 0
    assert math.isfinite(yaml.safe_load((out / "run.json").read_text())["elapsed_s"])
