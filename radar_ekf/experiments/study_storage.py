"""A study's folder is the study's: who made what a results folder of ``radar-ekf tune`` holds,
found without writing a byte, and the study's storage opened only once it is known to be its.

A folder of ``tune`` holds ``study.db`` (Optuna's SQLite storage: the study's name, and the
digest of what its trials depend on as the user attribute ``definition``), ``tune.json``
(written when the study takes the folder: the study's name and digest, so its results stay
its own once study.db is gone) and the results (tune.md and best.yaml name the study too).

Optuna (SQLAlchemy) creates its tables in any SQLite file it is given and stamps its schema
version there, so a file is read here first, read-only, with Python's sqlite3: a regular file,
SQLite's header, no write-ahead log (a read-only connection would leave -wal and -shm files),
exactly Optuna's tables at this Optuna's schema version, then the study's name and digest.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import sqlite3
import stat
import tempfile
import typing
from pathlib import Path

from radar_ekf.errors import InputError

STUDY_FILE = "study.db"
META_FILE = "tune.json"
RESULT_FILES = ("trials.csv", "validation.csv", "best.yaml", "tune.md", "history.png", "pareto.png",
                "importances.png", "parameters.png")  # fmt: skip
SQLITE_MAGIC = b"SQLite format 3\x00"
WAL = 2  # the header's read and write versions (bytes 18, 19) in write-ahead-log mode
ALEMBIC = "alembic_version"  # Optuna's migrations' own table, beside those of its models
REPLACE = "use another --out, or --force to replace the folder"
CHANGED = "its scenario, filter, space, objectives, runs or seed changed"
# The first lines of tune.md and best.yaml (reports/tune.py) name the study.
NAMED_BY = {"tune.md": re.compile(r"# Tuning study: (\S+)"), "best.yaml": re.compile(r"# radar-ekf tune (\S+): ")}


def check_storage(storage: Path, name: str, definition: str) -> None:
    """Refuse ``storage`` unless it is an Optuna storage holding the study ``name`` of the
    digest ``definition`` (or of none recorded, when it has no trials yet); reads it only."""
    held = held_studies(storage)
    if name not in held:
        names = ", ".join(repr(n) for n in held)
        what = f"the study {names}" if len(held) == 1 else (f"the studies {names}" if held else "no study")
        raise InputError(str(storage), "", f"holds {what}, not {name!r}; {REPLACE}")
    recorded, trials = held[name]
    if recorded is None and trials:
        raise InputError(str(storage), "", f"holds the study {name!r} with {trials} trials and no record of its "
                         f"definition; {REPLACE}")  # fmt: skip
    if recorded is not None and recorded != definition:
        raise InputError(str(storage), "", f"holds a study of another definition ({CHANGED}); use --force to "
                         "start again")  # fmt: skip


def held_studies(storage: Path) -> dict[str, tuple[str | None, int]]:
    """The studies in the Optuna storage ``storage``: name -> (its digest or None, its trials).
    Anything else (not a regular file, empty, not SQLite, another program's database, another
    schema) is one :class:`InputError`; the file is read, never written."""
    source = str(storage)

    def refuse(what: str) -> typing.NoReturn:
        raise InputError(source, "", f"cannot open it as a study: {what}; {REPLACE}")

    try:
        mode = os.stat(storage).st_mode  # (a FIFO is never opened: a read would wait for a writer)
        if not stat.S_ISREG(mode):
            refuse(f"it is {_file_kind(mode)}, not Optuna's SQLite storage")
        with open(storage, "rb") as handle:
            header = handle.read(100)
    except OSError as exc:
        raise InputError(source, "", f"cannot read it ({exc.strerror or exc})") from None
    if not header:
        refuse("it is empty (0 bytes)")
    if not header.startswith(SQLITE_MAGIC) or len(header) < 100:
        refuse("it is not an SQLite database (another program's file?)")
    if WAL in header[18:20]:
        refuse("it is an SQLite database in write-ahead-log mode, which no study of radar-ekf tune is")
    connection = None
    journal = storage.with_name(storage.name + "-journal")
    scratch = None
    try:
        if journal.is_file() and journal.stat().st_size > 0:
            # A run killed mid-write left a journal to roll back, which a read-only connection
            # cannot: check a copy rolled back in a scratch folder (Optuna rolls the real one back).
            scratch = tempfile.TemporaryDirectory(prefix="radar-ekf-study-")
            copy = Path(scratch.name) / storage.name
            shutil.copyfile(storage, copy)
            shutil.copyfile(journal, copy.with_name(journal.name))
            connection = sqlite3.connect(str(copy))
        else:
            connection = sqlite3.connect(f"{storage.absolute().as_uri()}?mode=ro", uri=True)
        tables = {row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        _check_tables(tables, refuse)
        versions = [row[0] for row in connection.execute("SELECT schema_version FROM version_info")]
        from optuna.storages._rdb.models import SCHEMA_VERSION

        if versions != [SCHEMA_VERSION]:
            found = _cut(", ".join(str(v) for v in versions) or "none")
            refuse(f"it is an Optuna storage of schema version {found}, this Optuna's is {SCHEMA_VERSION}")
        held: dict[str, tuple[str | None, int]] = {}
        for study_id, study_name in connection.execute("SELECT study_id, study_name FROM studies").fetchall():
            attr = connection.execute("SELECT value_json FROM study_user_attributes WHERE study_id = ? AND key = "
                                      "'definition'", (study_id,)).fetchone()  # fmt: skip
            (trials,) = connection.execute("SELECT count(*) FROM trials WHERE study_id = ?", (study_id,)).fetchone()
            recorded = json.loads(attr[0]) if attr is not None else None
            held[str(study_name)] = (recorded if isinstance(recorded, str) else None, int(trials))
        return held
    except (sqlite3.Error, ValueError, RecursionError) as exc:  # a damaged or locked file, a digest not JSON
        refuse(f"it cannot be read as an SQLite database ({type(exc).__name__}: {_cut(str(exc))})")
    except OSError as exc:  # the journal's copy
        raise InputError(source, "", f"cannot read it ({exc.strerror or exc})") from None
    finally:
        if connection is not None:
            connection.close()
        if scratch is not None:
            scratch.cleanup()


def _cut(text: str, width: int = 80) -> str:
    """``text`` cut to ``width`` characters: a hostile file's table names stay one short line."""
    return text if len(text) <= width else f"{text[: width - 3]}..."


def _file_kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a regular file"


def _check_tables(tables: set[str], refuse: typing.Callable[[str], typing.NoReturn]) -> None:
    """Exactly the tables Optuna makes (its models' and alembic's): a table missing would be
    created by Optuna, a table more is another program's."""
    from optuna.storages._rdb.models import BaseModel

    expected = {*BaseModel.metadata.tables, ALEMBIC}
    tables = {t for t in tables if not t.startswith("sqlite_")}
    if not tables & expected:
        listed = ", ".join(sorted(tables)) or "none"
        refuse(f"it is an SQLite database that is not an Optuna storage (its tables: {_cut(listed)})")
    missing, more = sorted(expected - tables), sorted(tables - expected)
    if missing or more:
        parts = ([f"without {', '.join(missing)}"] if missing else []) + ([f"with {', '.join(more)}"] if more else [])
        refuse(f"it is not an Optuna storage as this Optuna makes it ({_cut('; '.join(parts))})")


def check_results(folder: Path, name: str, definition: str) -> None:
    """Refuse a folder holding results of ``tune`` that are not the study ``name``'s of the
    digest ``definition``: tune.json, tune.md and best.yaml, each where present, must name it
    (tune.json's digest too); trials.csv, validation.csv or a figure must have one of them
    beside it. Reads only the first bytes of each."""
    claims: list[tuple[str, str | None, str]] = []  # (the study named, its digest, by which file)
    for file in (META_FILE, *NAMED_BY):
        path = folder / file
        if not os.path.lexists(path):
            continue
        claim = _claim(path)
        if claim is None:
            raise InputError(str(folder), "", f"holds {file}, which radar-ekf tune did not write; {REPLACE}")
        claims.append((*claim, file))
    for held, digest, file in claims:
        if held != name:
            raise InputError(str(folder), "", f"holds the results of the study {held!r} ({file}), not {name!r}; "
                             f"{REPLACE}")  # fmt: skip
        if digest is not None and digest != definition:
            raise InputError(str(folder), "", f"holds the results of a study {name!r} of another definition ({file}: "
                             f"{CHANGED}); {REPLACE}")  # fmt: skip
    unnamed = [f for f in RESULT_FILES if os.path.lexists(folder / f)]
    if unnamed and not claims:
        raise InputError(str(folder), "", f"holds {unnamed[0]} but no tune.json, tune.md or best.yaml naming its "
                         f"study; {REPLACE}")  # fmt: skip


def _claim(path: Path) -> tuple[str, str | None] | None:
    """The study (and digest) a tune.json, tune.md or best.yaml names, None if it names none."""
    if not path.is_file():  # a folder, a FIFO: not written by tune
        return None
    try:
        with open(path, "rb") as handle:
            head = handle.read(1 << 16 if path.name == META_FILE else 512)
    except OSError:
        return None
    text = head.decode("utf-8", errors="replace")
    if path.name != META_FILE:
        match = NAMED_BY[path.name].match(text)
        return None if match is None else (match.group(1), None)
    try:
        meta = json.loads(text)
        if meta.get("kind") != "tune":
            return None
        held, digest = meta["study"]["name"], meta["study"]["definition"]
    except (ValueError, TypeError, KeyError, AttributeError, RecursionError):
        return None
    return (held, digest) if isinstance(held, str) and isinstance(digest, str) else None


def meta_text(name: str, definition: str) -> str:
    """tune.json: the study that took the folder (check_results reads it back)."""
    return json.dumps({"kind": "tune", "study": {"name": name, "definition": definition}}, indent=2) + "\n"


def open_storage(storage: Path, name: str, directions: list[typing.Any], resume: bool) -> typing.Any:
    """The study in ``storage`` (SQLite), made if new; an unreadable file is one InputError.
    An existing file is checked to be the study's (:func:`check_storage`) by the caller first."""
    import optuna

    try:
        durable = optuna.create_study(study_name=name, storage=f"sqlite:///{storage}", directions=directions,
                                      load_if_exists=resume)  # fmt: skip
    except (optuna.exceptions.DuplicatedStudyError, optuna.exceptions.StorageInternalError, RuntimeError,
            ValueError) as exc:  # fmt: skip
        raise InputError(str(storage), "", f"cannot use it as a study ({type(exc).__name__}: {exc}); use --force "
                         "to start again") from None  # fmt: skip
    except Exception as exc:  # SQLAlchemy's: not an SQLite file, locked, another schema
        raise InputError(str(storage), "", f"cannot open it as a study ({type(exc).__name__}); use --force to "
                         "start again") from None  # fmt: skip
    if len(durable.directions) != len(directions):
        raise InputError(str(storage), "", f"holds a study of {len(durable.directions)} objective(s), the file "
                         f"asks for {len(directions)}; use --force to start again")  # fmt: skip
    return durable


def finished_trials(storage: Path, name: str) -> tuple[int, float]:
    """How many trials of the study ``name`` in ``storage`` are finished (complete or pruned),
    and the best first objective among the complete ones (inf if none)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        found = optuna.load_study(study_name=name, storage=f"sqlite:///{storage}")
    except KeyError:
        return 0, math.inf
    except Exception as exc:  # SQLAlchemy's or Optuna's: not a study file
        raise InputError(str(storage), "", f"cannot open it as a study ({type(exc).__name__}); use --force to "
                         "start again") from None  # fmt: skip
    states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    done = found.get_trials(deepcopy=False, states=states)
    values = [t.values[0] for t in done if t.state == optuna.trial.TrialState.COMPLETE and t.values]
    return len(done), min(values, default=math.inf)
