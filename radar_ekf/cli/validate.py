"""``radar-ekf validate`` (scenario, picture, sweep and study files checked without running them) and
``radar-ekf schema`` (the scenario JSON Schema)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from radar_ekf.cli.common import EXIT_BAD_INPUT, guarded
from radar_ekf.errors import InputError

MAX_SHOWN = 20  # problems listed per file


@click.command()
@click.argument("scenario_files", nargs=-1, required=True, metavar="FILE...")
@guarded
def validate(scenario_files: tuple[str, ...]) -> None:
    """Check scenario, sweep or study files without running them: one line per problem, exit 2 if any."""
    from radar_ekf.experiments.filter_choice import default_filters
    from radar_ekf.experiments.geometry_check import geometry_problems
    from radar_ekf.experiments.memory import kept_runs_problems, memory_problems
    from radar_ekf.experiments.picture_simulation import picture_file_problems
    from radar_ekf.experiments.picture_sweep import is_picture_base, load_picture_sweep
    from radar_ekf.experiments.sweep_plan import is_sweep_data, load_sweep
    from radar_ekf.scenario.loading import check_scenario_file
    from radar_ekf.scenario.picture import is_picture
    from radar_ekf.scenario.study_loading import is_study_data, load_study
    from radar_ekf.scenario.yaml_safe import read_yaml

    bad = 0
    for name in scenario_files:
        try:
            data = read_yaml(Path(name))
        except InputError as exc:
            data = None
            problems = [exc]
        else:
            problems = []
        if is_sweep_data(data):
            try:  # a sweep file: its grid, and every cell's resolved scenario (or picture)
                picture, base_data, base_path, spec = is_picture_base(Path(name))
                if picture:
                    load_picture_sweep(Path(name), spec, base_data, base_path, None)
                else:
                    load_sweep(Path(name))
            except InputError as exc:
                problems = [exc]
        elif is_study_data(data):
            try:  # a study file of tune: its space at its ends, and its scenario as tune checks it
                study, scenario, _ = load_study(Path(name), default_filters)
                found = (
                    geometry_problems(scenario) + memory_problems(scenario) + kept_runs_problems(scenario, study.runs)
                )
                problems = [InputError(name, where, message) for where, message in found]
            except InputError as exc:
                problems = [exc]
        elif is_picture(data):
            problems = picture_file_problems(name, data)
        elif not problems:
            problems = check_scenario_file(Path(name), lambda sc: geometry_problems(sc) + memory_problems(sc))
        for problem in problems[:MAX_SHOWN]:
            click.echo(f"error: {problem.line()}", err=True)
        if len(problems) > MAX_SHOWN:  # a file of thousands of bad entries: the first ones say it
            click.echo(f"error: {name}: and {len(problems) - MAX_SHOWN:,} more problems (the first "
                       f"{MAX_SHOWN} shown)", err=True)  # fmt: skip
        if problems:
            bad += 1
        else:
            click.echo(f"ok: {name}")
    if bad:
        sys.exit(EXIT_BAD_INPUT)


@click.command()
def schema() -> None:
    """Print the JSON Schema of scenario files (for editors and validators)."""
    from radar_ekf.scenario.schema import json_schema

    click.echo(json.dumps(json_schema(), indent=2))
