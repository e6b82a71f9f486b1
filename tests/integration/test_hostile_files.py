"""Hostile files for every reader (issue 30): each class of bad file answers with one line on
stderr naming the file (and the row or column where known), exit code 2, nothing written and
no traceback, within seconds; the heavy classes also under a 3 GB address-space limit. The
readers go through one guarded way in (radar_ekf/files/inputs.py)."""

from __future__ import annotations

import gzip
import json
import os
import resource
import socket
import subprocess
import sys
import zlib
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from radar_ekf.errors import InputError
from radar_ekf.files.inputs import LIMITS, read_input_text
from radar_ekf.sensor.measurement_files import read_measurements
from radar_ekf.truth.flight_readers import read_flight
from tests.conftest import DATA, ROOT, SCENARIOS

FLIGHT = ROOT / "data" / "flights" / "belevingsvlucht.json.gz"
CONFIG = DATA / "track" / "filter.yaml"
ADDRESS_SPACE = 3 * 2**30


def invoke(*args: str) -> Any:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def assert_one_line(result: Any, *needles: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def records(n: int = 300) -> list[dict[str, Any]]:
    return json.loads(gzip.decompress(FLIGHT.read_bytes()))[:n]


def scenario_of(tmp_path: Path, recording: Path | str, name: str = "flight") -> Path:
    """A ground-radar scenario over the first minutes of ``recording``."""
    text = (SCENARIOS / "flight-belevingsvlucht.yaml").read_text()
    text = text.replace("file: ../data/flights/belevingsvlucht.json.gz", f"file: {json.dumps(str(recording))}")
    text = text.replace("start_s: 3000", "start_s: 0").replace("duration_s: 3600", "duration_s: 200")
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def validate_recording(tmp_path: Path, data: bytes, suffix: str = ".json") -> Any:
    file = tmp_path / f"recording{suffix}"
    file.write_bytes(data)
    return invoke("validate", str(scenario_of(tmp_path, file)))


def test_a_valid_recording_passes_the_guards(tmp_path: Path) -> None:
    result = validate_recording(tmp_path, json.dumps(records()).encode())
    assert result.exit_code == 0, result.output


# --------------------------------------------------------------------------- not regular files


@pytest.mark.parametrize("kind", ["fifo", "socket", "device", "directory"])
def test_a_recording_that_is_not_a_regular_file_is_one_line_at_once(tmp_path: Path, kind: str) -> None:
    target: Path
    server = socket.socket(socket.AF_UNIX)
    if kind == "fifo":
        target = tmp_path / "pipe.json"
        os.mkfifo(target)  # opening it for reading would wait for a writer forever
    elif kind == "socket":
        target = tmp_path / "s.json"
        server.bind(str(target))
    elif kind == "device":
        target = Path("/dev/zero")  # endless: reading it would fill memory
    else:
        target = tmp_path
    words = {
        "fifo": "is a FIFO",
        "socket": "is a socket",
        "device": "is a character device",
        "directory": "is a directory",
    }
    with server:
        assert_one_line(invoke("validate", str(scenario_of(tmp_path, target))), words[kind], "(a regular file)")


@pytest.mark.parametrize("command", ["validate", "run"])
def test_a_scenario_that_is_a_fifo_or_a_device_is_one_line_at_once(tmp_path: Path, command: str) -> None:
    pipe = tmp_path / "scenario.yaml"
    os.mkfifo(pipe)
    assert_one_line(invoke(command, str(pipe)), f"{pipe}: is a FIFO", "expected a YAML file")
    assert_one_line(invoke(command, "/dev/zero"), "/dev/zero: is a character device")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml"]


def test_a_measurement_file_that_is_a_fifo_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    pipe = tmp_path / "meas.csv"
    os.mkfifo(pipe)
    assert_one_line(invoke("track", str(pipe), "--config", str(CONFIG), "--out", str(tmp_path / "out")), "is a FIFO")
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- sizes


@pytest.mark.parametrize(
    ("kind", "suffix"), [("a YAML file", ".yaml"), ("a CSV file", ".csv"), ("a recording", ".json")]
)
def test_a_file_past_its_kinds_limit_is_refused_from_its_size_before_reading(
    tmp_path: Path, kind: str, suffix: str
) -> None:
    big = tmp_path / f"big{suffix}"
    with big.open("wb") as handle:
        handle.truncate(LIMITS[kind] + 1)  # sparse: its size is known, its bytes never read
    with pytest.raises(InputError, match=f"more than the .* allowed for {kind}"):
        read_input_text(big, kind)


def test_members_of_a_gzip_file_are_read_in_turn() -> None:
    from radar_ekf.files.inputs import gunzip_bounded

    two = gzip.compress(b"ab", mtime=0) + gzip.compress(b"cd", mtime=0) + b"\x00" * 8
    assert gunzip_bounded(two, "f.gz", 100, "a recording") == b"abcd"


def test_a_small_gzip_that_expands_past_the_limit_is_one_line_not_an_allocation(tmp_path: Path) -> None:
    packer = zlib.compressobj(9, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    zeros = b"\0" * 2**24
    bomb = b"".join(packer.compress(zeros) for _ in range(LIMITS["a recording"] // len(zeros) + 2)) + packer.flush()
    assert len(bomb) < 1_000_000  # under a megabyte on disk, past the limit expanded
    file = tmp_path / "bomb.json.gz"
    file.write_bytes(bomb)
    result = limited_cli(["validate", str(scenario_of(tmp_path, file))])
    assert result.returncode == 2 and "expands past the 128 MiB allowed" in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def limited_cli(args: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """The CLI in a process of at most 3 GB of address space (as the issue's check)."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    command = [sys.executable, "-m", "radar_ekf", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, preexec_fn=limit, check=False)


# --------------------------------------------------------------------------- decoders


def gzipped(data: bytes) -> bytes:
    return gzip.compress(data, mtime=0)


GOOD = json.dumps(records(50)).encode()
BROKEN_GZIP = {
    "truncated": (gzipped(GOOD)[:-20], "truncated"),
    "bad_checksum": (gzipped(GOOD)[:-8] + b"\0\0\0\0" + gzipped(GOOD)[-4:], "incorrect data check"),
    "data_after_the_stream": (gzipped(GOOD) + b"not gzip", "data after the last gzip member"),
    "unknown_method": (b"\x1f\x8b\x09" + b"x" * 100, "not a readable gzip file"),
    "too_many_members": (gzip.compress(b"", mtime=0) * 200_000, "more than 100,000 gzip members"),
}


@pytest.mark.parametrize("case", list(BROKEN_GZIP))
def test_a_broken_gzip_is_one_line(tmp_path: Path, case: str) -> None:
    """(Each member was copied out of the rest of the file once: 4 MiB of empty members took
    17 s; now 0.5 s, and past 100 000 members the file is refused.)"""
    data, words = BROKEN_GZIP[case]
    assert_one_line(validate_recording(tmp_path, data, ".json.gz"), "recording.json.gz", words)


BAD_JSON = {
    "syntax": (b'[{"timestamp": 1,,}]', "not JSON (Expecting property name"),
    "nested_too_deeply": (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
    "integer_of_too_many_digits": (b'[{"timestamp": ' + b"9" * 5000 + b"}]", "integer string conversion"),
    "list_of_arrays": (json.dumps([[1, 2], [3, 4]]).encode(), "got a list of arrays (orient='values')"),
    "split_orientation": (json.dumps({"columns": ["a"], "index": [0], "data": [[1]]}).encode(), "orient='split'"),
    "index_orientation": (json.dumps({"0": {"timestamp": 1}, "1": {"timestamp": 2}}).encode(), "orient='index'"),
    "nested_value": (json.dumps([dict(r, track={"deg": 1}) for r in records(20)]).encode(),
                     "row 1, column 'track': expected a number, a string"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD_JSON))
def test_a_json_decoder_error_or_another_shape_is_one_line(tmp_path: Path, case: str) -> None:
    data, words = BAD_JSON[case]
    assert_one_line(validate_recording(tmp_path, data), "recording.json", words)


def test_the_columns_orientation_reads_as_the_records_one(tmp_path: Path) -> None:
    rows = records(80)
    columns = {key: {str(i): row.get(key) for i, row in enumerate(rows)} for key in rows[0]}
    (tmp_path / "records.json").write_text(json.dumps(rows))
    (tmp_path / "columns.json").write_text(json.dumps(columns))
    by_records, by_columns = read_flight(tmp_path / "records.json"), read_flight(tmp_path / "columns.json")
    assert (by_records.t == by_columns.t).all() and (by_records.lat_deg == by_columns.lat_deg).all()


NOT_FINITE = {
    "json_integer_past_a_float": (b'[{"timestamp": 1, "latitude": ' + b"9" * 400 + b"}]", "expected a finite number"),
    "json_overflowing_float": (b'[{"timestamp": 1, "latitude": 1e999}]', "expected a finite number, got inf"),
}


@pytest.mark.parametrize("case", list(NOT_FINITE))
def test_a_recorded_number_that_is_not_a_finite_float_is_one_line(tmp_path: Path, case: str) -> None:
    data, words = NOT_FINITE[case]
    rows = records(20)
    body = json.dumps(rows[1:]).encode()[1:]
    data = data[:-1] + b", " + body  # the bad row first, then good ones
    assert_one_line(validate_recording(tmp_path, data), "row 1, column 'latitude'", words)


@pytest.mark.parametrize(("value", "words"), [("9" * 5000, "integer string conversion"), ("1e999", "finite number"),
                                               ("9" * 400, "valid number")])  # fmt: skip
def test_a_scenario_number_that_is_not_a_finite_float_is_one_line(tmp_path: Path, value: str, words: str) -> None:
    file = tmp_path / "s2.yaml"
    file.write_text((SCENARIOS / "s2.yaml").read_text().replace("speed_mps: 400", f"speed_mps: {value}", 1))
    assert_one_line(invoke("validate", str(file)), str(file), words)


BAD_CSV = {
    "field_past_the_csv_limit": ('1,"' + "a" * 200_000 + '",52,4,3000\n', "row 2: not a CSV row (field larger"),
    "row_with_more_fields": ("1,abc,52,4,3000,9\n", "row 2: expected 5 fields as in the header, got 6"),
    "unclosed_quote": ('1,"abc,52,4,3000\n', "row 2: expected 5 fields"),
    "nul_byte": ("1,ab\0c,52,4,3000\n", "got a NUL byte"),
}


@pytest.mark.parametrize("case", list(BAD_CSV))
def test_a_csv_decoder_error_is_one_line_naming_the_row(tmp_path: Path, case: str) -> None:
    row, words = BAD_CSV[case]
    text = "time,icao24,lat,lon,baroaltitude\n" + row
    assert_one_line(validate_recording(tmp_path, text.encode(), ".csv"), "recording.csv", words)


def test_a_measurement_number_of_too_many_digits_is_one_line(tmp_path: Path) -> None:
    file = tmp_path / "meas.csv"
    file.write_text("t,range_m,bearing_deg,elevation_deg,obs_x_m,obs_y_m,obs_z_m\n" + "9" * 400 + ",1,2,3,0,0,0\n")
    with pytest.raises(InputError, match=r"row 2, column t: expected a finite number, got '9999.*\(402 characters\)"):
        read_measurements(file, None)


# --------------------------------------------------------------------------- BOM, CRLF, NUL paths


def opensky_text(rows: int = 120) -> str:
    header = "time,icao24,lat,lon,velocity,heading,vertrate,callsign,onground,baroaltitude,geoaltitude,lastposupdate\n"
    body = "".join(f"{1000 + i},abc123,{52 + i * 1e-3:.6f},{4.7 + i * 1e-3:.6f},200,45,0,KLM1,False,3000,3050,{i}\n"
                   for i in range(rows))  # fmt: skip
    return header + body


def test_a_byte_order_mark_and_crlf_lines_are_read_alike_by_every_reader(tmp_path: Path) -> None:
    plain = tmp_path / "plain.csv"
    plain.write_text(opensky_text())
    windows = tmp_path / "windows.csv"
    windows.write_bytes(b"\xef\xbb\xbf" + opensky_text().replace("\n", "\r\n").encode())
    assert (read_flight(plain).lat_deg == read_flight(windows).lat_deg).all()
    ours = "t_s,lat_deg,lon_deg,alt_m\n" + "".join(f"{i},52.{i:03d},4.7,900\n" for i in range(20))
    (tmp_path / "ours.csv").write_text(ours)
    (tmp_path / "ours_bom.csv").write_bytes(b"\xef\xbb\xbf" + ours.replace("\n", "\r\n").encode())
    assert (read_flight(tmp_path / "ours.csv").t == read_flight(tmp_path / "ours_bom.csv").t).all()
    measurements = "t,range_m,bearing_deg,elevation_deg,obs_x_m,obs_y_m,obs_z_m\n0,1000,1,1,0,0,0\n1,1001,1,1,0,0,0\n"
    (tmp_path / "m.csv").write_text(measurements)
    (tmp_path / "m_bom.csv").write_bytes(b"\xef\xbb\xbf" + measurements.replace("\n", "\r\n").encode())
    first, second = read_measurements(tmp_path / "m.csv", None), read_measurements(tmp_path / "m_bom.csv", None)
    assert (first.z == second.z).all()
    s2 = tmp_path / "s2.yaml"
    s2.write_bytes(b"\xef\xbb\xbf" + (SCENARIOS / "s2.yaml").read_bytes().replace(b"\n", b"\r\n"))
    assert invoke("validate", str(s2)).exit_code == 0


def test_a_path_with_a_nul_byte_is_one_line(tmp_path: Path) -> None:
    file = tmp_path / "nul.yaml"
    text = (SCENARIOS / "flight-belevingsvlucht.yaml").read_text()
    file.write_text(text.replace("file: ../data/flights/belevingsvlucht.json.gz", 'file: "flight\\0.json"'))
    assert_one_line(invoke("validate", str(file)), "expected a file path, got one with a NUL byte")
    with pytest.raises(InputError, match="NUL byte"):
        read_input_text(Path("scenario\0.yaml"), "a YAML file")


# --------------------------------------------------------------------------- open formats


def test_an_open_format_reads_past_columns_it_does_not_use_and_lists_them(tmp_path: Path) -> None:
    from radar_ekf.scenario.loading import load_scenario
    from radar_ekf.truth.recorded import recordings_read

    rows = [dict(r, selected_altitude=30000, bds50_roll_deg=1.5) for r in records()]
    file = tmp_path / "recording.json"
    file.write_text(json.dumps(rows))
    assert read_flight(file).columns_read_past[-2:] == ("selected_altitude", "bds50_roll_deg")
    scenario = load_scenario(scenario_of(tmp_path, file))
    listed = recordings_read(scenario.target)  # type: ignore[arg-type]
    assert listed[0]["format"] == "traffic-json"
    assert set(listed[0]["columns_read_past"]) >= {"selected_altitude", "bds50_roll_deg"}  # type: ignore[arg-type]
    (tmp_path / "opensky.csv").write_text(opensky_text().replace("lastposupdate", "serials_extra"))
    assert read_flight(tmp_path / "opensky.csv").columns_read_past == ("serials_extra",)


def test_our_own_csv_still_refuses_an_unknown_column(tmp_path: Path) -> None:
    file = tmp_path / "ours.csv"
    file.write_text("t_s,lat_deg,lon_deg,alt_m,lat_deg2\n" + "".join(f"{i},52,4,900,1\n" for i in range(8)))
    with pytest.raises(InputError, match="column 'lat_deg2': unknown column of a csv file"):
        read_flight(file)


# --------------------------------------------------------------------------- memory


@pytest.fixture
def eight_gib(monkeypatch: pytest.MonkeyPatch) -> None:
    """This process said to have 8 GiB to give, whatever the machine (the check's arithmetic)."""
    monkeypatch.setattr("radar_ekf.experiments.memory.memory_available", lambda: (8.0 * 2**30, "a test's limit"))


def test_a_chunk_past_the_memory_here_is_refused_before_any_run(tmp_path: Path, eight_gib: None) -> None:
    out = tmp_path / "out"
    result = invoke("run", str(SCENARIOS / "s2.yaml"), "--runs", "100000", "--chunk-runs", "100000", "--out", str(out))
    assert_one_line(result, "--chunk-runs: expected at most 12,", "100,000 runs of 801 scans hold about 38.2 GiB")
    assert not out.exists()


def test_clutter_whose_bound_would_not_fit_in_memory_is_refused_when_validated(tmp_path: Path, eight_gib: None) -> None:
    file = tmp_path / "dense.yaml"
    text = (SCENARIOS / "s2-clutter.yaml").read_text()
    file.write_text(text.replace("per_gate: 0.1", "per_gate: 1000\n    cell_sigmas: [2, 2, 2]"))
    assert "cell_sigmas: [2, 2, 2]" in file.read_text()
    assert_one_line(invoke("validate", str(file)), "radar.clutter: expected clutter whose bound fits in memory")


def test_a_single_run_past_the_memory_here_is_refused_when_validated(tmp_path: Path, eight_gib: None) -> None:
    file = tmp_path / "long.yaml"
    text = (SCENARIOS / "s2-clutter.yaml").read_text().replace("duration_s: 800", "duration_s: 999000")
    file.write_text(text.replace("per_gate: 0.1", "per_gate: 3"))
    assert_one_line(invoke("validate", str(file)), "radar.clutter: expected a run that fits in memory",
                    "one run of 999,001 scans")  # fmt: skip


# --------------------------------------------------------------------------- found by trying as a user


MEAS_HEADER = "t,range_m,bearing_deg,elevation_deg,obs_x_m,obs_y_m,obs_z_m\n"


def test_a_measurement_file_with_only_a_header_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "m.csv").write_text(MEAS_HEADER)
    with pytest.raises(InputError, match="row 2: expected rows of scans after the header"):
        read_measurements(tmp_path / "m.csv", None)


def test_a_measurement_time_past_the_models_range_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "m.csv").write_text(MEAS_HEADER + "0,1000,1,1,0,0,0\n1e300,1001,1,1,0,0,0\n")
    with pytest.raises(InputError, match=r"row 3, column t: expected a time within \+-1e\+10 s, got 1e\+300"):
        read_measurements(tmp_path / "m.csv", None)


def test_an_override_integer_of_too_many_digits_is_one_line(tmp_path: Path) -> None:
    result = invoke(
        "simulate", str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "m.csv"), "--set", f"seed={'9' * 5000}"
    )
    assert_one_line(result, "--set seed: cannot parse value")
    assert list(tmp_path.iterdir()) == []


def test_a_lone_surrogate_in_a_scenario_is_one_line_when_validated(tmp_path: Path) -> None:
    file = tmp_path / "s2.yaml"
    text = (SCENARIOS / "s2.yaml").read_text()
    file.write_text('description: "\\ud800"\n' + "".join(line + "\n" for line in text.splitlines()
                                                     if not line.startswith("description")))  # fmt: skip
    result = invoke("validate", str(file))
    assert_one_line(result, str(file))  # libyaml refuses the escape itself; the pure-Python parser reads it
    assert "invalid Unicode character escape" in result.stderr or "lone surrogate" in result.stderr


def test_a_yaml_file_of_too_many_values_is_refused_in_a_second(tmp_path: Path) -> None:
    file = tmp_path / "zeros.yaml"
    text = (SCENARIOS / "s2.yaml").read_text()
    file.write_text(text + "description_list: [" + ",".join(["0"] * 300_000) + "]\n")
    assert_one_line(invoke("validate", str(file)), "more than 100,000 values and collections")


def test_a_json_record_with_a_duplicate_key_is_one_line(tmp_path: Path) -> None:
    text = json.dumps(records(20))
    text = text.replace('"latitude":', '"latitude": 10.0, "latitude":', 1)
    assert_one_line(validate_recording(tmp_path, text.encode()), "duplicate key 'latitude'")


def test_a_record_of_many_unused_keys_is_read_past_in_seconds(tmp_path: Path) -> None:
    rows = records(50)
    rows[0].update({f"k{i}": 0 for i in range(200_000)})  # columns compared pairwise took minutes
    (tmp_path / "wide.json").write_text(json.dumps(rows))
    assert len(read_flight(tmp_path / "wide.json").columns_read_past) == 200_000


WHOLE = "expected 1 (the whole number), got "


@pytest.mark.parametrize(("written", "words"), [("true", WHOLE + "True"), ("1.0", WHOLE + "1.0"), ("13:20", None),
                                                ("!!float", None), ("!!timestamp x", None)])  # fmt: skip
def test_a_yaml_1_1_number_or_a_boolean_for_a_number_is_refused(
    tmp_path: Path, written: str, words: str | None
) -> None:
    file = tmp_path / "s2.yaml"
    text = (SCENARIOS / "s2.yaml").read_text()
    if words is not None:  # schema_version: true and 1.0 equal 1, and would pass a Literal
        file.write_text(text.replace("schema_version: 1", f"schema_version: {written}", 1))
        assert_one_line(invoke("validate", str(file)), "schema_version: " + words)
    elif written.startswith("!!"):  # PyYAML's constructors raised IndexError, AttributeError: tracebacks
        file.write_text(text.replace("duration_s: 800", f"duration_s: {written}", 1))
        assert_one_line(invoke("validate", str(file)), "YAML value that cannot be read")
        result = invoke("simulate", str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "m.csv"), "--set",
                        f"duration_s={written}")  # fmt: skip
        assert_one_line(result, "--set duration_s: cannot parse value")
    else:  # YAML 1.1 read 13:20 as 800 (base 60): YAML 1.2's core schema reads a string
        file.write_text(text.replace("duration_s: 800", f"duration_s: {written}", 1))
        assert_one_line(invoke("validate", str(file)), "duration_s: expected a valid number", repr(written))


def test_yaml_digit_separators_and_leading_zeros_read_as_a_person_means() -> None:
    from radar_ekf.scenario.yaml_safe import load_yaml_text

    read = load_yaml_text("a: 1_000\nb: 010\nc: 2_000.5\nd: 1e-3\ne: .5\nf: +3\ng: -.inf\nh: 0x10\ni: 0o17")
    assert read == {"a": 1000, "b": 10, "c": 2000.5, "d": 0.001, "e": 0.5, "f": 3, "g": float("-inf"), "h": 16,
                    "i": 15}  # fmt: skip


def test_validate_checks_a_study_file_as_tune_would(tmp_path: Path) -> None:
    study = ROOT / "studies" / "s2-imm-cv-ct.yaml"
    assert invoke("validate", str(study)).exit_code == 0  # once read as a scenario: 9 unknown keys
    bad = tmp_path / "study.yaml"
    text = study.read_text().replace("scenario: ../scenarios/", f"scenario: {SCENARIOS}/")
    assert f"scenario: {SCENARIOS}/" in text
    bad.write_text(text.replace("\ntrials: ", "\ntrials: -3 #", 1))
    assert_one_line(invoke("validate", str(bad)), f"{bad}: trials: expected >= 1, got -3")


def test_tuning_runs_past_the_memory_here_are_refused_before_any_trial(tmp_path: Path, eight_gib: None) -> None:
    study = ROOT / "studies" / "s2-imm-cv-ct.yaml"
    big = tmp_path / "big.yaml"
    text = study.read_text().replace("scenario: ../scenarios/", f"scenario: {SCENARIOS}/")
    big.write_text(text.replace("\nruns: ", "\nruns: 100000 #", 1))
    assert "\nruns: 100000 #" in big.read_text()
    assert_one_line(invoke("validate", str(big)), "runs: expected at most", "100,000 tuning runs of 801 scans")
    out = tmp_path / "out"
    result = invoke("tune", str(big), "--out", str(out), "--jobs", "2")
    assert_one_line(result, "runs: expected at most 25,134 runs kept here in each of 2 jobs")
    assert not out.exists()
