"""The geometry check made before any run: a scenario whose truth passes through the observer
(range 0) or directly over or under it (horizontal range 0: the bearing is undefined and H
divides by it) is refused with one line, for a random target at the ends of its ranges and
at the draws made to check the file. Each run's own draw is checked again as it is simulated
(simulation.simulate_batch)."""

from __future__ import annotations

from radar_ekf.errors import InputError
from radar_ekf.experiments.simulation import in_coverage, jittered_times, noise_free_truth
from radar_ekf.geometry import FloatArray, separation_problem
from radar_ekf.scenario.loading import with_values
from radar_ekf.scenario.random_fields import Path, Value, check_assignments, describe_assignment
from radar_ekf.scenario.schema import Scenario
from radar_ekf.truth.planned import observer_path, observer_start, target_segments, trajectory
from radar_ekf.truth.scan_times import sample_times

GEOMETRY_CACHE_SIZE = 256  # scenarios whose geometry verdict is kept (a sweep's cells share one)
_geometry_verdicts: dict[str, list[tuple[str, str]]] = {}


def geometry_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """Geometry the measurement model cannot serve, found on the sampled truth: the target
    passing through the observer (range 0) or directly over or under it (horizontal range 0,
    bearing undefined; H divides by it). Process noise is left out: it is not known here. A
    random target is checked at the ends of its ranges and at the draws made to check the file
    (random_fields.check_assignments); simulate_batch checks each run's own.

    The verdict depends on the target, the observer, the drawn fields, the seed and the sample
    times only, and is kept by those: a sweep whose cells change the radar's noise checks its
    (random) target once, not once per cell (about 0.2 s each for s2-random-turn)."""
    key = scenario.model_dump_json(include={"target", "observer", "random_fields", "seed", "duration_s"})
    key += f"|dt={scenario.radar.dt_s!r}|jitter={scenario.radar.time_jitter_s!r}|{scenario.radar.coverage!r}"
    if key not in _geometry_verdicts:
        if len(_geometry_verdicts) >= GEOMETRY_CACHE_SIZE:
            _geometry_verdicts.clear()
        _geometry_verdicts[key] = _geometry_problems(scenario)
    return list(_geometry_verdicts[key])


def _geometry_problems(scenario: Scenario) -> list[tuple[str, str]]:
    if scenario.is_recorded:
        return _recorded_problems(scenario)
    t = sample_times(scenario.duration_s, scenario.radar.dt_s)
    origin = observer_start(scenario.observer)
    observer = observer_path(scenario.observer, t)
    checks: list[dict[Path, Value]] = [{}]
    if scenario.is_random:
        checks += check_assignments(scenario.random_fields, scenario.seed)
    for values in checks:
        target, _ = trajectory(target_segments(with_values(scenario, values).target if values else scenario.target,
                                               origin), t)  # fmt: skip
        problem = separation_problem(t, target - observer)
        if problem is not None:
            drawn = f" (when {describe_assignment(values)})" if values else ""
            return [("target", problem + drawn)]
        if not values:  # the nominal target, where the radar's coverage is checked
            covered = coverage_problem(scenario, t, target - observer, observer)
            if covered:
                return covered
    return []


def coverage_problem(scenario: Scenario, t: FloatArray, relative: FloatArray,
                     observer: FloatArray) -> list[tuple[str, str]]:  # fmt: skip
    """A target the radar sees at fewer than two scans (the filters cannot start)."""
    seen = in_coverage(scenario, relative, observer)
    if seen.sum() >= 2:
        return []
    where = "move observer.site, or widen the coverage" if scenario.observer.site else "widen the coverage"
    return [("radar.coverage", f"expected the target in the radar's coverage at two scans at least, "
             f"got {int(seen.sum())} of {t.size} ({where})")]  # fmt: skip


def _recorded_problems(scenario: Scenario) -> list[tuple[str, str]]:
    """A recorded target's truth (its files read here, so a bad file is refused before any
    work), through or over the radar, or never in the radar's coverage; with drawn flights or
    windows, at the ends of their ranges and at the draws made to check the file."""
    t = jittered_times(scenario)
    checks: list[dict[Path, Value]] = [{}]
    if scenario.is_random:
        checks += check_assignments(scenario.random_fields, scenario.seed)
    for values in checks:
        realised = with_values(scenario, values) if values else scenario
        drawn = f" (when {describe_assignment(values)})" if values else ""
        try:
            target, _, observer = noise_free_truth(realised, t)
        except InputError as error:  # a drawn window outside its flight: say which draw
            if not values:
                raise
            return [(error.path, error.message + drawn)]
        problem = separation_problem(t, target - observer)
        if problem is not None:
            return [(realised.target.where, problem + drawn)]  # type: ignore[union-attr]
        covered = coverage_problem(realised, t, target - observer, observer)
        if covered:
            return [(where, message + drawn) for where, message in covered]
    return []
