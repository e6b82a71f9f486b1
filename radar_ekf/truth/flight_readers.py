"""Recorded aircraft trajectories read into one :class:`Flight`, from three formats:

- ``traffic-json``: the ``traffic`` library's files (pandas JSON, "records" orientation, gzip or
  not): ``timestamp`` (epoch ms, or an ISO 8601 string), ``latitude``, ``longitude`` (deg),
  ``altitude`` (barometric, ft), ``geoaltitude`` (ft), ``groundspeed`` (kt), ``track`` (deg),
  ``vertical_rate`` (ft/min), ``icao24``, ``callsign`` and ADS-B's flags.
- ``opensky-csv``: the OpenSky Network's state vectors: ``time`` (epoch s), ``lat``, ``lon``
  (deg), ``baroaltitude``, ``geoaltitude`` (m), ``velocity`` (m/s), ``heading`` (deg),
  ``vertrate`` (m/s), ``icao24``, ``callsign`` and its bookkeeping columns.
- ``csv``: this project's own, units in the column names: ``t_s`` (s), ``lat_deg``,
  ``lon_deg``, ``alt_m`` (height above the ellipsoid), optional ``speed_mps``, ``track_deg``,
  ``vertical_rate_mps``, ``icao24``, ``callsign``.

The open formats are read as open: a column of theirs that the truth does not use (a Mode S
register, a selected altitude, a flag) is read past and listed in ``Flight.columns_read_past``,
never a reason to refuse the file; only our own ``csv``, whose columns we define, refuses an
unknown one. Every problem is an :class:`InputError` naming the file, the row (1-based as a spreadsheet
shows it, the header being row 1; a JSON file's records from 1) or the column, and what was
expected: an unknown column, a time that does not increase, a repeated time, a missing time,
a value that is not a finite number, an aircraft not in the file. A row without a position
or without the chosen altitude (ADS-B reports them in messages of their own) is a partial
report, not a point of the trajectory: it is left out."""

from __future__ import annotations

import collections
import csv
import difflib
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from radar_ekf.errors import InputError, shown
from radar_ekf.files.inputs import decode_json, read_input_text
from radar_ekf.geometry import FloatArray

FEET = 0.3048  # m
KNOT = 1852.0 / 3600.0  # m/s
FEET_PER_MINUTE = FEET / 60.0  # m/s

# Each format's columns: ours -> (its column, its unit's factor to SI); None = not in it.
COLUMNS: dict[str, dict[str, tuple[str, float] | None]] = {
    "traffic-json": {"t": ("timestamp", 1e-3), "lat": ("latitude", 1.0), "lon": ("longitude", 1.0),
                     "barometric": ("altitude", FEET), "geometric": ("geoaltitude", FEET),
                     "speed": ("groundspeed", KNOT), "track": ("track", 1.0),
                     "vertical_rate": ("vertical_rate", FEET_PER_MINUTE)},
    "opensky-csv": {"t": ("time", 1.0), "lat": ("lat", 1.0), "lon": ("lon", 1.0),
                    "barometric": ("baroaltitude", 1.0), "geometric": ("geoaltitude", 1.0),
                    "speed": ("velocity", 1.0), "track": ("heading", 1.0), "vertical_rate": ("vertrate", 1.0)},
    "csv": {"t": ("t_s", 1.0), "lat": ("lat_deg", 1.0), "lon": ("lon_deg", 1.0), "barometric": ("alt_m", 1.0),
            "geometric": ("alt_m", 1.0), "speed": ("speed_mps", 1.0), "track": ("track_deg", 1.0),
            "vertical_rate": ("vertical_rate_mps", 1.0)},
}  # fmt: skip
# Columns a format may hold that the truth does not use (ADS-B's flags and bookkeeping).
OTHER_COLUMNS = {
    "traffic-json": ("icao24", "callsign", "squawk", "alert", "spi", "onground", "hour", "last_position",
                     "position", "registration", "typecode", "origin", "destination", "flight_id"),
    "opensky-csv": ("icao24", "callsign", "onground", "alert", "spi", "squawk", "lastposupdate", "lastcontact",
                    "serials", "hour"),
    "csv": ("icao24", "callsign"),
}  # fmt: skip
REQUIRED = ("t", "lat", "lon")
RANGES = {"lat": (-90.0, 90.0), "lon": (-180.0, 360.0), "barometric": (-2_000.0, 30_000.0),
          "geometric": (-2_000.0, 30_000.0)}  # fmt: skip


@dataclass(frozen=True)
class Flight:
    """One aircraft's recorded points, in time order: ``t`` s from the first point (``epoch_s``
    is its time since 1970), WGS-84 position, the chosen altitude in m, and what it reported
    of its velocity (ground speed m/s, track deg, vertical rate m/s; NaN where absent)."""

    source: str
    epoch_s: float
    t: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_m: FloatArray
    speed_mps: FloatArray
    track_deg: FloatArray
    vertical_rate_mps: FloatArray
    columns_read_past: tuple[str, ...] = ()  # an open format's columns the truth does not use
    format_read: str = "csv"  # the format the file was read as (``auto`` resolved)


def read_text(path: Path) -> str:
    """The file's text through the guarded way in (a regular file within the recordings' size
    limit, gunzipped up to it, a byte-order mark dropped); every failure is one line."""
    return read_input_text(path, "a recording", missing="no such file (target.recording.file)")


def detect_format(text: str, fmt: str) -> str:
    """The named format, or for ``auto`` the one the text looks like (JSON; OpenSky's header; ours)."""
    if fmt != "auto":
        return fmt
    if text.lstrip()[:1] in ("[", "{"):
        return "traffic-json"
    header = text.split("\n", 1)[0]
    return "opensky-csv" if "baroaltitude" in header or "vertrate" in header else "csv"


def _records(path: Path, text: str, fmt: str) -> tuple[list[str], list[dict[str, Any]]]:
    """The file's column names and its rows as dicts (JSON scalars, or CSV strings)."""
    if fmt == "traffic-json":
        return _json_records(str(path), text)
    return _csv_records(str(path), text)


def _json_records(source: str, text: str) -> tuple[list[str], list[dict[str, Any]]]:
    """A pandas JSON table in the "records" or the "columns" orientation, one level of
    records of scalars; any other shape, and every decoder error, is one line."""
    data = decode_json(text, source)
    if isinstance(data, dict):
        data = _from_columns(source, data)
    if not isinstance(data, list) or not all(isinstance(r, dict) for r in data):
        got = "a list of arrays (orient='values')" if isinstance(data, list) else f"a JSON {type(data).__name__}"
        raise InputError(source, "", f"expected a JSON list of records (pandas orient='records'), got {got}")
    for number, record in enumerate(data, start=1):
        for key, value in record.items():
            if isinstance(value, dict | list):
                raise InputError(source, f"row {number}, column {shown(key)}", "expected a number, a string, "
                                 "true/false or null, got a JSON object or array (nested deeper than a "
                                 "record)")  # fmt: skip
    columns = list(dict.fromkeys(k for r in data for k in r))
    return columns, data


def _from_columns(source: str, data: dict[str, Any]) -> list[dict[str, Any]]:
    """Records of a JSON object in pandas' "columns" orientation ({column: {row: value}});
    the other orientations of an object ("split", "index", "table") are refused by name."""
    if not data or not all(isinstance(v, dict) for v in data.values()):
        named = "orient='split' or 'table'" if {"data", "columns", "schema"} & set(data) else "not a table"
        raise InputError(source, "", f"expected a JSON list of records (pandas orient='records') or an object of "
                         f"columns (orient='columns'), got an object that is {named}")  # fmt: skip
    if all(k.isascii() and k.isdecimal() for k in data):
        raise InputError(source, "", "expected a JSON list of records (pandas orient='records') or an object of "
                         "columns (orient='columns'), got an object of rows (orient='index')")  # fmt: skip
    keys = list(data)
    labels = {i for column in data.values() for i in column}
    index = sorted(labels, key=lambda i: (0, int(i), "") if i.isascii() and i.isdecimal() else (1, 0, i))
    return [{k: data[k].get(i) for k in keys} for i in index]


def _csv_records(source: str, text: str) -> tuple[list[str], list[dict[str, Any]]]:
    """A CSV table's header and rows (CRLF lines read as LF ones); a row whose field count is
    not the header's, and every error of the CSV decoder, is one line naming the row."""
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        if header is None:
            raise InputError(source, "", "empty file: expected a header row")
        columns = [c.strip() for c in header]
        rows: list[dict[str, Any]] = []
        for fields in reader:
            if not fields or all(not f.strip() for f in fields):
                continue  # a blank line
            if len(fields) != len(columns):
                raise InputError(source, f"row {reader.line_num}",
                                 f"expected {len(columns)} fields as in the header, got {len(fields)}")  # fmt: skip
            rows.append(dict(zip(columns, fields, strict=True)))
    except csv.Error as exc:
        raise InputError(source, f"row {reader.line_num}", f"not a CSV row ({exc})") from None
    return columns, rows


def _check_columns(source: str, columns: list[str], fmt: str) -> tuple[str, ...]:
    """The columns the reader does not use, read past in the open formats (``traffic-json``,
    ``opensky-csv``: whatever their source decoded); in ours (``csv``) an unknown column is
    refused, with the closest known name."""
    used = [c[0] for c in COLUMNS[fmt].values() if c is not None]
    known = used + list(OTHER_COLUMNS[fmt])
    counts = collections.Counter(columns)  # not columns.count: a header of 10^5 names is quadratic
    duplicated = sorted(c for c, n in counts.items() if n > 1)
    if duplicated:
        raise InputError(source, f"column {shown(duplicated[0])}", "appears twice in the header: expected one column")
    unused = tuple(c for c in columns if c not in known)
    if fmt == "csv" and unused:
        column = unused[0]
        close = difflib.get_close_matches(column, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else f" (expected among {', '.join(dict.fromkeys(known))})"
        raise InputError(source, f"column {shown(column)}", f"unknown column of a {fmt} file{hint}")
    for key in REQUIRED:
        entry = COLUMNS[fmt][key]
        assert entry is not None
        if entry[0] not in columns:
            close = difflib.get_close_matches(entry[0], unused, n=1)
            hint = f" (is {close[0]!r} it?)" if close else ""
            raise InputError(source, f"column {entry[0]!r}", f"required column is missing (a {fmt} file){hint}")
    return unused


def cell_number(value: Any, source: str, row: int, column: str, required: bool,
                time_unit: float | None = None) -> float:  # fmt: skip
    """A cell as a float: NaN when empty and not ``required``. A time column (``time_unit``: its
    unit in seconds) may hold an ISO 8601 time instead, returned in that unit."""
    if isinstance(value, str):
        text = value.strip()
        if text == "" or text.lower() in ("nan", "null", "none"):
            value = None
        else:
            try:
                value = float(text)
            except ValueError:
                seconds = _iso_time(text) if time_unit is not None else None
                if seconds is None:
                    raise InputError(
                        source, f"row {row}, column {shown(column)}", f"expected a number, got {shown(text)}"
                    ) from None
                assert time_unit is not None
                value = seconds / time_unit
    if value is None or (isinstance(value, float) and math.isnan(value)):
        if required:
            raise InputError(source, f"row {row}, column {shown(column)}", "expected a value, got none (empty or NaN)")
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(source, f"row {row}, column {shown(column)}", f"expected a number, got {shown(value)}")
    try:
        number = float(value)
    except OverflowError:  # a JSON integer of hundreds of digits
        number = math.inf
    if not math.isfinite(number):
        raise InputError(source, f"row {row}, column {shown(column)}", f"expected a finite number, got {shown(value)}")
    return number


def _iso_time(text: str) -> float | None:
    """Seconds since 1970 of an ISO 8601 time (UTC when it names no zone), else None."""
    from datetime import UTC, datetime

    try:
        moment = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        return None
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=UTC)
    return moment.timestamp()


def _pick(
    source: str, rows: list[tuple[int, dict[str, Any]]], key: str, wanted: str | None
) -> list[tuple[int, dict[str, Any]]]:
    """The rows of one aircraft (``wanted``, case-insensitive), or all when it is None; an
    aircraft not in the file is an error listing those that are."""
    if wanted is None:
        return rows
    chosen = [(n, r) for n, r in rows if str(r.get(key) or "").strip().lower() == wanted.strip().lower()]
    if not chosen:
        present = sorted({str(r.get(key) or "").strip() for _, r in rows} - {""})
        listed = ", ".join(present[:8]) + (" ..." if len(present) > 8 else "")
        raise InputError(
            source, f"target.recording.{key}", f"{shown(wanted)} is not in the file (it has {listed or 'none'})"
        )
    return chosen


Rows = list[tuple[int, dict[str, Any]]]


def read_table(path: Path, fmt: str = "auto") -> tuple[str, list[str], Rows, tuple[str, ...]]:
    """A recording's format (``auto`` resolved), its columns, its rows numbered as a message
    names them (a JSON file's records from 1, a CSV's data rows from 2) and the columns read past."""
    text = read_text(path)
    fmt = detect_format(text, fmt)
    columns, records = _records(path, text, fmt)
    read_past = _check_columns(str(path), columns, fmt)
    first_row = 1 if fmt == "traffic-json" else 2
    return fmt, columns, list(enumerate(records, start=first_row)), read_past


def read_flight(path: Path, fmt: str = "auto", icao24: str | None = None, callsign: str | None = None,
                altitude: str = "barometric") -> Flight:  # fmt: skip
    """One aircraft's points from ``path`` (module docstring); ``icao24``/``callsign`` narrow a
    file of several aircraft, which is an error without them."""
    source = str(path)
    fmt, columns, rows, read_past = read_table(path, fmt)
    spec = COLUMNS[fmt]
    rows = _pick(source, rows, "icao24", icao24)
    rows = _pick(source, rows, "callsign", callsign)
    aircraft = {str(r.get("icao24") or "").strip().lower() for _, r in rows} - {""}
    if len(aircraft) > 1:
        raise InputError(
            source,
            "target.recording.icao24",
            f"the file holds {len(aircraft)} aircraft: name one ({', '.join(sorted(aircraft)[:8])})",
        )
    alt_entry = spec[altitude]
    assert alt_entry is not None
    if alt_entry[0] not in columns:
        raise InputError(
            source, f"column {alt_entry[0]!r}", f"required for target.recording.altitude: {altitude} (a {fmt} file)"
        )
    values: dict[str, FloatArray] = {}
    for key in ("t", "lat", "lon", altitude, "speed", "track", "vertical_rate"):
        entry = spec[key]
        assert entry is not None
        name, factor = entry
        required = key == "t"  # a missing position or altitude is a partial report (below)
        present = name in columns
        time_unit = factor if key == "t" else None
        column = [cell_number(r.get(name), source, n, name, required, time_unit) if present else math.nan
                  for n, r in rows]  # fmt: skip
        values[key] = np.asarray(column, dtype=float) * factor
    # ADS-B sends position and altitude in messages of their own: a report without both (an
    # OpenSky state vector with no position yet, a traffic row before the altitude was decoded)
    # is no point of the trajectory, and is left out.
    whole = np.isfinite(values["lat"]) & np.isfinite(values["lon"]) & np.isfinite(values[altitude])
    rows = [row for row, keep in zip(rows, whole, strict=True) if keep]
    values = {key: column[whole] for key, column in values.items()}
    if len(rows) < 4:
        raise InputError(source, "", f"expected at least 4 points with a position and an altitude, got {len(rows)}")
    for key in ("lat", "lon", altitude):
        entry = spec[key]
        assert entry is not None
        name = entry[0]
        low_high = RANGES.get(key)
        if low_high is not None:
            bad = np.flatnonzero((values[key] < low_high[0]) | (values[key] > low_high[1]))
            if bad.size:
                n = rows[int(bad[0])][0]
                unit = "deg" if key in ("lat", "lon") else "m (converted from the file's unit)"
                raise InputError(
                    source,
                    f"row {n}, column {name!r}",
                    f"expected {low_high[0]:g} to {low_high[1]:g} {unit}, got {values[key][bad[0]]:g}",
                )
    t = values["t"]
    step = np.diff(t)
    if (step <= 0.0).any():
        k = int(np.flatnonzero(step <= 0.0)[0]) + 1
        what = "a repeated time (a duplicate point)" if step[k - 1] == 0.0 else "time going back"
        raise InputError(
            source,
            f"row {rows[k][0]}, column {spec['t'][0]!r}",  # type: ignore[index]
            f"expected times strictly increasing, got {what}",
        )
    return Flight(source, float(t[0]), t - t[0], values["lat"], values["lon"], values[altitude],
                  values["speed"], values["track"], values["vertical_rate"], read_past, fmt)  # fmt: skip


def file_stamp(path: str) -> tuple[float, int]:
    """A file's mtime and size, in a cache's key so that a file changed on disk is read again."""
    try:
        info = Path(path).stat()
    except (OSError, ValueError):  # ValueError: a NUL byte in the path
        return (0.0, 0)  # read_flight says what is wrong with it
    return (info.st_mtime, info.st_size)
