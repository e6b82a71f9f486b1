"""The recorded-trajectory readers: three formats give one flight, and every bad file is one
InputError naming the file, the row or column and what was expected."""

from __future__ import annotations

import csv
import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from radar_ekf.errors import InputError
from radar_ekf.truth.flight_readers import FEET, FEET_PER_MINUTE, KNOT, read_flight

FLIGHTS = Path(__file__).resolve().parents[3] / "data" / "flights"
EPOCH_MS = 1_497_597_530_000  # 2017-06-16 07:18:50 UTC


def traffic_records(count: int = 8, icao24: str = "39b415", callsign: str = "CALIBRA") -> list[dict]:
    return [{"timestamp": EPOCH_MS + 5000 * i, "icao24": icao24, "callsign": callsign,
             "latitude": 43.6 + 0.001 * i, "longitude": 1.37 + 0.0005 * i, "altitude": 3000 + 25 * i,
             "groundspeed": 150 + i, "track": 20.0 + i, "vertical_rate": 300}
            for i in range(count)]  # fmt: skip


def write_json(path: Path, records: list[dict], zipped: bool = False) -> Path:
    text = json.dumps(records)
    if zipped:
        path.write_bytes(gzip.compress(text.encode()))
    else:
        path.write_text(text, encoding="utf-8")
    return path


def write_csv(path: Path, rows: list[dict]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def opensky_rows(records: list[dict]) -> list[dict]:
    """The same points as OpenSky state vectors, written by hand: SI units, epoch seconds."""
    return [{"time": r["timestamp"] / 1000, "icao24": r["icao24"], "lat": r["latitude"], "lon": r["longitude"],
             "velocity": r["groundspeed"] * KNOT, "heading": r["track"],
             "vertrate": r["vertical_rate"] * FEET_PER_MINUTE,
             "callsign": r["callsign"], "onground": "False", "alert": "False", "spi": "False", "squawk": "7000",
             "baroaltitude": r["altitude"] * FEET, "geoaltitude": "", "lastposupdate": r["timestamp"] / 1000,
             "lastcontact": r["timestamp"] / 1000}
            for r in records]  # fmt: skip


def test_the_three_formats_give_the_same_flight(tmp_path: Path) -> None:
    """Floating point only: feet and knots to SI once in one format, written in SI in the other."""
    records = traffic_records()
    own = [{"t_s": (r["timestamp"] - EPOCH_MS) / 1000, "lat_deg": r["latitude"], "lon_deg": r["longitude"],
            "alt_m": r["altitude"] * FEET, "speed_mps": r["groundspeed"] * KNOT} for r in records]  # fmt: skip
    flights = [
        read_flight(write_json(tmp_path / "f.json.gz", records, zipped=True)),
        read_flight(write_json(tmp_path / "f.json", records)),
        read_flight(write_csv(tmp_path / "opensky.csv", opensky_rows(records))),
        read_flight(write_csv(tmp_path / "own.csv", own)),
    ]
    for flight in flights[1:]:
        for name in ("t", "lat_deg", "lon_deg", "alt_m", "speed_mps"):
            np.testing.assert_allclose(getattr(flight, name), getattr(flights[0], name), rtol=1e-12, atol=1e-9)
    assert flights[0].t[1] == 5.0 and flights[0].alt_m[0] == pytest.approx(3000 * FEET)
    assert flights[2].epoch_s == pytest.approx(EPOCH_MS / 1000)


def test_iso_times_are_read_in_either_format(tmp_path: Path) -> None:
    """An ISO 8601 time in place of epoch milliseconds (traffic) or epoch seconds (OpenSky):
    the same flight, to floating point."""
    from datetime import UTC, datetime

    records = traffic_records()
    reference = read_flight(write_json(tmp_path / "ms.json", records))
    stamped = [r | {"timestamp": datetime.fromtimestamp(r["timestamp"] / 1000, UTC).isoformat()} for r in records]
    rows = [r | {"time": datetime.fromtimestamp(r["time"], UTC).isoformat()} for r in opensky_rows(records)]
    for flight in (
        read_flight(write_json(tmp_path / "iso.json", stamped)),
        read_flight(write_csv(tmp_path / "iso.csv", rows)),
    ):
        np.testing.assert_allclose(flight.t, reference.t, rtol=0, atol=1e-6)
        assert flight.epoch_s == pytest.approx(reference.epoch_s)


def test_the_bundled_flights_read(tmp_path: Path) -> None:
    sizes = {"toulouse": 2492, "vienna": 2738, "belevingsvlucht": 16005, "rega_sg": 1080}
    for name, size in sizes.items():
        flight = read_flight(FLIGHTS / f"{name}.json.gz")
        assert flight.t.size == size and np.all(np.diff(flight.t) > 0)
    helicopter = read_flight(FLIGHTS / "rega_sg.json.gz", icao24="4B43AC", callsign="rega1")  # case-insensitive
    assert helicopter.t.size == 1080
    geometric = read_flight(FLIGHTS / "rega_sg.json.gz", altitude="geometric")  # null in 15 of its rows
    assert geometric.t.size == 1080 - 15 and np.isfinite(geometric.alt_m).all()


def test_several_aircraft_are_narrowed_by_icao24_or_callsign(tmp_path: Path) -> None:
    mixed = traffic_records(6) + traffic_records(6, icao24="abc123", callsign="OTHER")
    mixed.sort(key=lambda r: r["timestamp"])
    path = write_json(tmp_path / "two.json", mixed)
    assert read_flight(path, icao24="abc123").t.size == 6
    assert read_flight(path, callsign="CALIBRA").t.size == 6
    with pytest.raises(InputError, match=r"holds 2 aircraft: name one"):
        read_flight(path)
    with pytest.raises(
        InputError, match=r"target.recording.icao24: 'ffffff' is not in the file \(it has 39b415, abc123\)"
    ):
        read_flight(path, icao24="ffffff")


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda r: r[3].update(timestamp=r[2]["timestamp"]), r"row 4, column 'timestamp': .*a repeated time"),
        (lambda r: r[3].update(timestamp=r[1]["timestamp"]), r"row 4, column 'timestamp': .*time going back"),
        (lambda r: r[3].update(timestamp=None), r"row 4, column 'timestamp': expected a value, got none"),
        (lambda r: r[2].update(longitude="east"), r"row 3, column 'longitude': expected a number, got 'east'"),
        (lambda r: r[5].update(latitude=95.0), r"row 6, column 'latitude': expected -90 to 90 deg, got 95"),
        (
            lambda r: [x.update(lattitude=x.pop("latitude")) for x in r],
            r"column 'latitude': required column is missing .*is 'lattitude' it",
        ),
        (lambda r: [x.pop("longitude") for x in r], r"column 'longitude': required column is missing"),
    ],
)
def test_a_bad_file_is_one_line_naming_row_or_column(tmp_path: Path, change, expected: str) -> None:
    records = traffic_records()
    change(records)
    path = write_json(tmp_path / "bad.json", records)
    with pytest.raises(InputError, match=expected) as caught:
        read_flight(path)
    assert caught.value.source == str(path) and "\n" not in caught.value.line()


def test_a_row_without_position_or_altitude_is_left_out(tmp_path: Path) -> None:
    records = traffic_records()
    records[2]["latitude"] = None
    records[4]["altitude"] = float("nan")  # as pandas writes a missing value: null, or NaN
    flight = read_flight(write_json(tmp_path / "partial.json", records))
    np.testing.assert_array_equal(flight.t, [0.0, 5.0, 15.0, 25.0, 30.0, 35.0])
    rows = opensky_rows(traffic_records())
    rows[1]["lat"] = rows[1]["lon"] = ""  # a state vector before the first position
    assert read_flight(write_csv(tmp_path / "partial.csv", rows)).t.size == 7


def test_an_unreadable_file_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        read_flight(tmp_path / "missing.json")
    (tmp_path / "broken.json.gz").write_bytes(b"\x1f\x8b\x08\x00garbage")
    with pytest.raises(InputError, match="not a readable gzip file"):
        read_flight(tmp_path / "broken.json.gz")
    (tmp_path / "few.json").write_text(json.dumps(traffic_records(3)), encoding="utf-8")
    with pytest.raises(InputError, match="at least 4 points"):
        read_flight(tmp_path / "few.json")
