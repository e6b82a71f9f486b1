"""A study's folder is the study's (``radar-ekf tune``): --resume goes on only with the study that
made the folder, its name and its digest; a study.db that is not that study's storage, another
command's results and another study's finished results are refused, each with one line, exit
code 2 and nothing in the folder created, changed or removed; --force replaces the folder whole,
and one it cannot replace is one line too. Every refusal here comes before any trial."""

from __future__ import annotations

import os
import shutil
import sqlite3
import stat
from contextlib import closing
from pathlib import Path
from typing import Any

import pytest
import yaml
from click.testing import CliRunner, Result

from radar_ekf.cli import main
from tests.conftest import ROOT

SCENARIO = ROOT / "scenarios" / "s2-compare.yaml"
REPLACE = "use another --out, or --force to replace the folder"


def invoke(*args: str | Path) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def study_file(folder: Path, name: str = "alpha", **changes: object) -> Path:
    """The smallest study of test_tune.py's kind: the chi-square EKF of s2-compare, one trial on
    4 runs, validated on 4."""
    data = {
        "name": name,
        "scenario": str(SCENARIO),
        "filter": "ekf-chi2",
        "space": {"sigma_w_mps2": {"log_uniform": [0.03, 3]}, "q_factor": {"log_uniform": [2, 1000]}},
        "trials": 1,
        "runs": 4,
        "validation_runs": 4,
        "seed": 3,
        **changes,
    }
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}{'-changed' if changes else ''}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def digest_of(path: Path) -> str:
    from radar_ekf.experiments.filter_choice import default_filters
    from radar_ekf.experiments.tuning_study import definition
    from radar_ekf.scenario.study_loading import load_study

    return definition(*load_study(path, default_filters))


def optuna_storage(path: Path, name: str, digest: str | None = None) -> None:
    """An Optuna storage holding an empty study ``name`` (with the digest ``digest``)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    made = optuna.create_study(study_name=name, storage=f"sqlite:///{path}")
    if digest is not None:
        made.set_user_attr("definition", digest)


def snapshot(root: Path) -> dict[str, tuple[int, int, bytes | None]]:
    """Every entry under ``root``: its type, mtime and (a regular file's) bytes."""
    seen = {}
    for path in sorted(root.rglob("*")):
        st = path.lstat()
        content = path.read_bytes() if stat.S_ISREG(st.st_mode) else None
        seen[str(path.relative_to(root))] = (stat.S_IFMT(st.st_mode), st.st_mtime_ns, content)
    return seen


def refused(args: list[str | Path], root: Path, *needles: str) -> str:
    """``tune args`` is one line on stderr, exit code 2, no traceback, and nothing under ``root``
    (the folder, its parent and the study file) created, changed or removed."""
    before = snapshot(root)
    result = invoke("tune", *args)
    assert result.exit_code == 2, (result.output, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output and result.stdout == ""
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert snapshot(root) == before, "a refusal touched the folder"
    return lines[0]


def tables(path: Path) -> list[str]:
    with closing(sqlite3.connect(f"{path.absolute().as_uri()}?mode=ro", uri=True)) as connection:
        return sorted(row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'"))


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The finished study 'alpha' (one trial): its study.db, tune.json, results and figures."""
    root = tmp_path_factory.mktemp("finished")
    out = root / "alpha"
    assert invoke("tune", study_file(root), "--out", out, "-q").exit_code == 0
    assert {"study.db", "tune.md", "trials.csv", "best.yaml", "history.png"} <= {p.name for p in out.iterdir()}
    return out


def alpha_folder(finished: Path, tmp_path: Path) -> Path:
    out = tmp_path / "alpha"
    shutil.copytree(finished, out)
    return out


# ----------------------------------------------------------------------------- a study.db that is no study's


def test_resume_refuses_an_empty_study_db_and_touches_nothing(tmp_path: Path) -> None:
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "study.db").touch()
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "study.db: cannot open it as a study",
            "empty (0 bytes)", REPLACE)  # fmt: skip


def test_resume_refuses_a_foreign_sqlite_database_and_touches_nothing(tmp_path: Path) -> None:
    """Optuna would make its tables in it and run on: the file is read first, read-only."""
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    storage = tmp_path / "out" / "study.db"
    with closing(sqlite3.connect(storage)) as connection:
        connection.execute("CREATE TABLE notes (line TEXT)")
        connection.execute("INSERT INTO notes VALUES ('precious')")
        connection.commit()
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "not an Optuna storage (its tables: notes)")
    assert tables(storage) == ["notes"]


@pytest.mark.parametrize("content", [os.urandom(4096), b"my own notes, not a database\n"], ids=["bytes", "text"])
def test_resume_refuses_another_programs_file_named_study_db_and_touches_nothing(
    tmp_path: Path, content: bytes
) -> None:
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "study.db").write_bytes(b"x" + content)  # (never SQLite's header by chance)
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "cannot open it as a study",
            "not an SQLite database")  # fmt: skip


@pytest.mark.parametrize("kind", ["folder", "fifo"])
def test_resume_refuses_a_study_db_that_is_not_a_regular_file_and_touches_nothing(tmp_path: Path, kind: str) -> None:
    """A FIFO is never opened (a read would wait for a writer forever)."""
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    storage = tmp_path / "out" / "study.db"
    if kind == "folder":
        storage.mkdir()
        (storage / "inside.txt").write_text("kept", encoding="utf-8")
    else:
        os.mkfifo(storage)
    what = "a folder" if kind == "folder" else "a FIFO"
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, f"it is {what}, not Optuna's SQLite storage")


def test_resume_refuses_an_sqlite_database_in_wal_mode_and_leaves_no_wal_files(tmp_path: Path) -> None:
    """A read-only connection to a database in write-ahead-log mode would leave -wal and -shm
    files beside it: the header says so first."""
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    connection = sqlite3.connect(tmp_path / "out" / "study.db")
    connection.execute("PRAGMA journal_mode=wal")
    connection.execute("CREATE TABLE studies (study_id INTEGER)")
    connection.commit()
    connection.close()
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["study.db"]
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "write-ahead-log mode")


@pytest.mark.parametrize("change", ["an extra table", "a table missing", "another schema version"])
def test_resume_refuses_an_optuna_storage_optuna_would_migrate_and_touches_nothing(tmp_path: Path, change: str) -> None:
    """A table missing (Optuna would make it), a table more (another program's) or another
    schema version (Optuna would stamp or refuse it): not the storage this Optuna made."""
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    storage = tmp_path / "out" / "study.db"
    optuna_storage(storage, "alpha", digest_of(path))
    statement = {
        "an extra table": "CREATE TABLE notes (line TEXT)",
        "a table missing": "DROP TABLE trial_heartbeats",
        "another schema version": "UPDATE version_info SET schema_version = 11",
    }[change]
    with closing(sqlite3.connect(storage)) as connection:
        connection.execute(statement)
        connection.commit()
    needle = {"an extra table": "with notes", "a table missing": "without trial_heartbeats",
              "another schema version": "schema version 11"}[change]  # fmt: skip
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "cannot open it as a study", needle)


def test_resume_refuses_an_optuna_storage_of_another_study_name_and_touches_nothing(tmp_path: Path) -> None:
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    optuna_storage(tmp_path / "out" / "study.db", "beta", "0" * 16)
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "holds the study 'beta', not 'alpha'", REPLACE)


def test_resume_refuses_an_optuna_storage_of_another_definition_and_touches_nothing(tmp_path: Path) -> None:
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    optuna_storage(tmp_path / "out" / "study.db", "alpha", digest_of(study_file(tmp_path, seed=4)))
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "holds a study of another definition",
            "use --force to start again")  # fmt: skip


def test_resume_refuses_a_folder_without_a_study(tmp_path: Path) -> None:
    path = study_file(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "notes.txt").write_text("precious", encoding="utf-8")
    refused([path, "--out", tmp_path / "out", "--resume"], tmp_path, "holds no study to resume (study.db)")


def test_resume_and_force_together_are_refused(tmp_path: Path) -> None:
    refused([study_file(tmp_path), "--out", tmp_path / "out", "--resume", "--force"], tmp_path, "--force: ",
            "not both")  # fmt: skip


# ----------------------------------------------------------------------------- results that are not this study's


@pytest.mark.parametrize(("folder", "held"), [("s2", "the run results of 's2'"),
                                              ("s2-compare", "the compare results of 's2-compare'"),
                                              ("s2-noise-sweep", "the sweep results of 's2-noise-sweep'")])  # fmt: skip
def test_tune_refuses_a_folder_of_another_commands_results_and_touches_nothing(
    tmp_path: Path, folder: str, held: str
) -> None:
    out = tmp_path / "out"
    shutil.copytree(ROOT / "results" / folder, out)
    path = study_file(tmp_path)
    refused([path, "--out", out], tmp_path, f"holds {held}; use --force to replace the folder")
    refused([path, "--out", out, "--resume"], tmp_path, f"holds {held}")


def test_force_replaces_a_folder_of_another_commands_results_whole(tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(ROOT / "results" / "s2", out)
    assert invoke("tune", study_file(tmp_path), "--out", out, "--force", "-q").exit_code == 0
    held = {p.name for p in out.iterdir()}
    assert "run.json" not in held and {"study.db", "tune.json", "tune.md", "trials.csv"} <= held
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "no staging folder is left behind"


@pytest.mark.parametrize(("resume", "storage"), [(True, "its own"), (True, "deleted"), (True, "replaced"),
                                                 (False, "deleted")])  # fmt: skip
def test_tune_refuses_a_folder_of_another_studys_results_and_touches_nothing(
    finished: Path, tmp_path: Path, resume: bool, storage: str
) -> None:
    """The bug: beta resumed in alpha's folder made itself a study in alpha's study.db and wrote
    over alpha's tune.md, trials.csv, best.yaml and figures without a word. Refused, whatever
    study.db holds: alpha's, none, or one of beta's own put in its place."""
    out = alpha_folder(finished, tmp_path)
    beta = study_file(tmp_path, "beta", seed=4)
    if storage != "its own":
        (out / "study.db").unlink()
    if storage == "replaced":
        optuna_storage(out / "study.db", "beta", digest_of(beta))
    refused([beta, "--out", out, *(["--resume"] if resume else [])], tmp_path,
            "holds the results of the study 'alpha' (tune.json), not 'beta'", REPLACE)  # fmt: skip


def test_tune_refuses_the_results_of_a_study_of_its_name_and_another_definition(finished: Path, tmp_path: Path) -> None:
    """The same name, another seed: another study (its digest differs), with study.db or not."""
    out = alpha_folder(finished, tmp_path)
    changed = study_file(tmp_path, seed=4)
    refused([changed, "--out", out, "--resume"], tmp_path, "holds the results of a study 'alpha' of another "
            "definition (tune.json")  # fmt: skip
    (out / "study.db").unlink()
    refused([changed, "--out", out], tmp_path, "of another definition (tune.json")


def test_tune_refuses_committed_results_of_another_study_without_tune_json(tmp_path: Path) -> None:
    """Results written before tune.json (a committed study, its tune.json taken away): tune.md
    and best.yaml name their study."""
    out = tmp_path / "out"
    shutil.copytree(ROOT / "results" / "s2-imm-cv-ct", out)
    (out / "tune.json").unlink()
    assert not (out / "study.db").exists()
    refused([study_file(tmp_path), "--out", out], tmp_path, "holds the results of the study 's2-imm-cv-ct' "
            "(tune.md), not 'alpha'")  # fmt: skip


@pytest.mark.parametrize("planted", ["trials.csv", "tune.md"])
def test_tune_refuses_a_results_file_no_study_names(tmp_path: Path, planted: str) -> None:
    """A trials.csv without a tune.json, tune.md or best.yaml beside it, or a tune.md that is
    not one tune wrote: another program's files under tune's names."""
    out = tmp_path / "out"
    out.mkdir()
    (out / planted).write_text("my own table\n", encoding="utf-8")
    needle = "no tune.json, tune.md or best.yaml naming its study" if planted == "trials.csv" else (
        "holds tune.md, which radar-ekf tune did not write")  # fmt: skip
    refused([study_file(tmp_path), "--out", out], tmp_path, needle, REPLACE)


def test_own_results_without_tune_json_are_run_again(finished: Path, tmp_path: Path) -> None:
    """The study's own results from before tune.json (named by tune.md and best.yaml): run again
    into the folder, which it then names."""
    out = alpha_folder(finished, tmp_path)
    (out / "tune.json").unlink()
    (out / "study.db").unlink()
    assert invoke("tune", study_file(tmp_path), "--out", out, "-q").exit_code == 0
    assert (out / "tune.json").read_text(encoding="utf-8") == (finished / "tune.json").read_text(encoding="utf-8")


def test_run_refuses_a_tune_folder_naming_its_study(finished: Path, tmp_path: Path) -> None:
    out = alpha_folder(finished, tmp_path)
    before = snapshot(tmp_path)
    result = invoke("run", ROOT / "scenarios" / "s2.yaml", "--out", out)
    assert result.exit_code == 2 and "holds the tune results of 'alpha'; use --force" in result.stderr, result.stderr
    assert snapshot(tmp_path) == before


# ----------------------------------------------------------------------------- --force on a folder it cannot clear


@pytest.mark.parametrize("obstacle", ["a read-only parent", "a file in place of the folder", "a file above it"])
def test_force_on_a_folder_it_cannot_clear_is_one_line_and_touches_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, obstacle: str
) -> None:
    path = study_file(tmp_path)
    parent = tmp_path / "parent"
    parent.mkdir()
    out = parent / "out"
    if obstacle != "a read-only parent":
        out.write_text("not a folder", encoding="utf-8")
        if obstacle == "a file in place of the folder":
            refused([path, "--out", out, "--force"], tmp_path, f"'--out': Directory '{out}' is a file")
        else:
            refused([path, "--out", out / "inner", "--force"], tmp_path, f"{out} is not a folder")
        return
    shutil.copytree(ROOT / "results" / "s2", out)
    parent.chmod(0o555)
    try:
        if os.geteuid() == 0:  # root writes anywhere: the kernel's refusal, as any other user gets it
            import radar_ekf.files.atomic

            def denied(*args: Any, **kwargs: Any) -> str:
                raise PermissionError(13, "Permission denied")

            monkeypatch.setattr(radar_ekf.files.atomic.tempfile, "mkdtemp", denied)
        refused([path, "--out", out, "--force"], tmp_path, "cannot replace the results folder (Permission denied)")
    finally:
        parent.chmod(0o755)


def test_a_study_killed_mid_write_is_checked_through_a_rolled_back_copy(tmp_path: Path) -> None:
    """SIGKILL while writing leaves study.db-journal, which a read-only connection cannot roll
    back: the check reads a copy rolled back apart, touching neither file; Optuna rolls the
    real one back when the study goes on."""
    import subprocess
    import sys

    from radar_ekf.experiments.study_storage import check_storage

    path = study_file(tmp_path)
    storage = tmp_path / "out" / "study.db"
    storage.parent.mkdir()
    optuna_storage(storage, "alpha", digest_of(path))
    killed = ("import os, sqlite3, sys; c = sqlite3.connect(sys.argv[1], isolation_level=None); "
              "c.execute('PRAGMA cache_size=1'); c.execute('BEGIN IMMEDIATE'); "
              "c.executemany('INSERT INTO studies (study_name) VALUES (?)', [(str(i) * 200,) for i in range(2000)]); "
              "os._exit(9)")  # fmt: skip
    subprocess.run([sys.executable, "-c", killed, str(storage)], check=False)
    journal = storage.with_name("study.db-journal")
    assert journal.stat().st_size > 0, "the killed writer left a journal"
    read_only = sqlite3.connect(f"{storage.absolute().as_uri()}?mode=ro", uri=True)
    with pytest.raises(sqlite3.OperationalError), closing(read_only):  # what a read-only check met before
        read_only.execute("SELECT count(*) FROM studies").fetchone()
    before = snapshot(tmp_path / "out")
    check_storage(storage, "alpha", digest_of(path))  # no InputError: the study is alpha's
    assert snapshot(tmp_path / "out") == before
