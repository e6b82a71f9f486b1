"""The one guarded way in for every file a user hands the program: a regular file (never a
FIFO, a device, a socket or a directory, refused before it is opened for reading), no larger
than its kind's limit (checked from its size before reading, and again while reading), a gzip
stream decompressed only up to that limit, and UTF-8 text with an optional byte-order mark.
Every failure is an :class:`~radar_ekf.errors.InputError` naming the file: one line.

The limits (:data:`LIMITS`) are what the readers can hold in memory many times over within a
3 GB address space: a JSON recording of the limit's size parses to about six times its size
in Python objects (365 MB for the 65 MB air picture of ``shared/air-pictures``)."""

from __future__ import annotations

import json
import os
import stat
import zlib
from pathlib import Path
from typing import Any

from radar_ekf.errors import InputError

MIB = 1 << 20

# Each kind of input file, the most bytes of text it may hold (after decompression).
LIMITS: dict[str, int] = {
    "a YAML file": 1 * MIB,  # scenario, sweep, study, track config: hand-written, a few kB
    "a CSV file": 64 * MIB,  # a measurement file: about 800 000 rows
    "a recording": 128 * MIB,  # an aircraft recording or an air picture: twice the Paris picture
    "a JSON file": 16 * MIB,  # a results folder's own JSON (run.json, compare.json, a sweep's cell)
}

GZIP_MAGIC = b"\x1f\x8b"
GZIP_BLOCK = 4096  # compressed bytes fed to the decompressor at a time
GZIP_MEMBERS = 100_000  # concatenated gzip streams in one file (bgzip writes one per 64 kB)
_KINDS = {stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device", stat.S_IFBLK: "a block device",
          stat.S_IFSOCK: "a socket", stat.S_IFDIR: "a directory"}  # fmt: skip


def size_text(n_bytes: int) -> str:
    """``n_bytes`` as a person reads it: 64 MiB, 1.5 kB."""
    if n_bytes >= MIB:
        return f"{n_bytes / MIB:.3g} MiB"
    return f"{n_bytes / 1024:.3g} kB" if n_bytes >= 1024 else f"{n_bytes} bytes"


def _kind_of(mode: int) -> str:
    return _KINDS.get(stat.S_IFMT(mode), "not a regular file")


def check_path_text(path: Path | str, source: str | None = None, field: str = "") -> None:
    """A path with a NUL byte (which no file system holds) is one line, not a ValueError."""
    if "\x00" in str(path):
        raise InputError(source or repr(str(path)), field, "expected a file path, got one with a NUL byte (\\x00)")


def read_input_bytes(path: Path, what: str, missing: str = "no such file") -> bytes:
    """The bytes of the regular file ``path`` of kind ``what`` (a key of :data:`LIMITS`),
    gunzipped when they start with gzip's magic, never more than the kind's limit."""
    check_path_text(path)
    source = str(path)
    limit = LIMITS[what]
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputError(source, "", missing) from None
    except OSError as exc:
        raise InputError(source, "", f"cannot read file ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputError(source, "", f"is {_kind_of(info.st_mode)}, expected {what} (a regular file)")
    if info.st_size > limit:
        raise InputError(source, "", f"is {size_text(info.st_size)}, more than the {size_text(limit)} allowed "
                         f"for {what}")  # fmt: skip
    try:
        # O_NONBLOCK: a file swapped for a FIFO between the stat and the open cannot hang us.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise InputError(source, "", f"cannot read file ({exc.strerror})") from None
    try:
        opened = os.fstat(fd)
        if not stat.S_ISREG(opened.st_mode):
            raise InputError(source, "", f"is {_kind_of(opened.st_mode)}, expected {what} (a regular file)")
        with os.fdopen(fd, "rb", closefd=False) as handle:
            raw = handle.read(limit + 1)
    except OSError as exc:
        raise InputError(source, "", f"cannot read file ({exc.strerror})") from None
    finally:
        os.close(fd)
    if len(raw) > limit:  # grown since the stat
        raise InputError(source, "", f"is more than the {size_text(limit)} allowed for {what}")
    if raw[:2] == GZIP_MAGIC:
        return gunzip_bounded(raw, source, limit, what)
    return raw


def gunzip_bounded(raw: bytes, source: str, limit: int, what: str) -> bytes:
    """Every gzip member of ``raw`` decompressed, stopping as soon as the output passes
    ``limit`` bytes (a small file that expands past it is refused, never allocated). The input
    is fed in blocks from one view, so a file of many members costs time in proportion to it."""
    out = bytearray()
    view = memoryview(raw)
    at = members = 0
    while at < len(raw):
        members += 1
        if members > GZIP_MEMBERS:  # each costs ~2 us even empty: a file of millions, seconds
            raise InputError(source, "", f"not a gzip file radar-ekf reads: more than {GZIP_MEMBERS:,} gzip members")
        if raw[at : at + 2] != GZIP_MAGIC:
            if raw[at:].strip(b"\x00"):  # gzip pads with zeros; anything else is not gzip
                raise InputError(source, "", "not a readable gzip file (data after the last gzip member)")
            break
        stream = zlib.decompressobj(wbits=16 + zlib.MAX_WBITS)
        try:
            while not stream.eof:
                if at >= len(raw):
                    raise InputError(source, "", "not a readable gzip file (it ends before the end of its stream: "
                                     "truncated)")  # fmt: skip
                block = view[at : at + GZIP_BLOCK]
                out += stream.decompress(block)  # a block expands 1032-fold at most: 4 MiB
                if len(out) > limit:
                    raise InputError(source, "", f"expands past the {size_text(limit)} allowed for {what} "
                                     "when decompressed")  # fmt: skip
                at += len(block) - len(stream.unused_data)
        except zlib.error as exc:
            raise InputError(source, "", f"not a readable gzip file ({exc})") from None
    return bytes(out)


def read_input_text(path: Path, what: str, missing: str = "no such file") -> str:
    """The UTF-8 text of the file ``path`` (:func:`read_input_bytes`), its byte-order mark
    dropped, as spreadsheets write one; a file that is not UTF-8 is one line."""
    raw = read_input_bytes(path, what, missing)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(str(path), "", f"not UTF-8 text (bad byte at offset {exc.start})") from None
    nul = text.find("\x00")
    if nul >= 0:  # no text format holds one; a binary file or a corrupt copy does
        line = text.count("\n", 0, nul) + 1
        raise InputError(str(path), f"line {line}", "expected text, got a NUL byte (\\x00): a binary file?")
    return text


class _DuplicateKeyError(Exception):
    """A JSON object that names a key twice (json keeps the last value without a word)."""


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    data = dict(pairs)
    if len(data) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise _DuplicateKeyError(key)
            seen.add(key)
    return data


def decode_json(text: str, source: str) -> Any:
    """``json.loads(text)``, every decoder error (a syntax error, nesting too deep, an integer
    of more digits than Python converts) one line naming ``source``."""
    try:
        return json.loads(text, object_pairs_hook=_unique_keys)
    except _DuplicateKeyError as exc:
        raise InputError(source, "", f"not a table of records: duplicate key {exc.args[0]!r} in a JSON object "
                         "(which value is meant?)") from None  # fmt: skip
    except json.JSONDecodeError as exc:
        raise InputError(source, "", f"not JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise InputError(source, "", "not JSON that can be read (nested too deeply)") from None
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        raise InputError(source, "", f"not JSON that can be read ({str(exc).split(':')[0]})") from None


def read_json_object(path: Path, what: str = "a JSON file") -> dict[str, Any]:
    """A JSON object read through :func:`read_input_text` and :func:`decode_json`; another
    top-level value is one line too."""
    data = decode_json(read_input_text(path, what), str(path))
    if not isinstance(data, dict):
        raise InputError(str(path), "", f"expected a JSON object, got a JSON {type(data).__name__}")
    return data
