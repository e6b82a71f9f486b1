"""What a results folder holds: the command and the name its meta file (run.json,
compare.json, tune.json) says made it, read through the guarded way in; the CLI and the API
refuse to write over another's results with it."""

from __future__ import annotations

from pathlib import Path

from radar_ekf.errors import InputError
from radar_ekf.files.inputs import read_json_object

META_FILES = ("compare.json", "run.json", "tune.json")  # the file naming what made a results folder


def held_results(out: Path) -> tuple[str | None, str | None] | None:
    """(the command, the scenario, configuration, sweep or study) the results in ``out`` name in
    their meta file; None when the folder has none, (None, None) when it cannot be read."""
    meta_path = next((out / name for name in META_FILES if (out / name).is_file()), None)
    if meta_path is None:
        return None
    try:
        meta = read_json_object(meta_path)
        held = (meta.get("scenario") or meta.get("config") or meta.get("sweep") or meta.get("study") or {}).get("name")
        kind = meta.get("kind") or ("track" if "config" in meta else "sweep" if "sweep" in meta
                                    else "run" if "scenario" in meta else None)  # fmt: skip
    except (InputError, AttributeError):  # any decoder error, or a file of another shape
        return None, None
    return (kind, held) if isinstance(kind, str) and isinstance(held, str) else (None, None)


def held_results_line(held: tuple[str | None, str | None] | None, whose: str) -> str:
    """What a folder holds, for a refusal: "the run results of 's2'"."""
    kind, name = held if held is not None else (None, None)
    return f"the {kind} results of {name!r}" if name else f"files that are not radar-ekf results of {whose}"
