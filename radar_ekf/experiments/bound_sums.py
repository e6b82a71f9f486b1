"""The bounds of a Monte Carlo's runs (bounds.py, experiments/bounds.py): run 0's for a fixed
target, every run's own for a drawn one, gathered chunk by chunk and pooled as the RMSE is."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from radar_ekf.evaluation.bounds import Bound
from radar_ekf.evaluation.reduction import add_in_run_order
from radar_ekf.experiments.bounds import run_bounds, scenario_bounds
from radar_ekf.experiments.simulation import BatchSimulation, planned_targets, realised_scenario, simulate_batch
from radar_ekf.experiments.single import filter_setups
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.schema import Scenario


def first_run_bounds(scenario: Scenario, prefix: tuple[int, ...] = ()) -> list[Bound]:
    """experiments.bounds.scenario_bounds from run 0's start sample and P0 (its initialisation,
    which no filter choice changes), as run.json records them; along run 0's drawn target."""
    batch = simulate_batch(scenario, [0], prefix)
    setup = filter_setups(scenario, batch.t, batch.z, batch.observer_used, adapt=True)[0]
    return scenario_bounds(realised_scenario(scenario, batch.seeds[0]), batch.t, setup)


@dataclass
class BoundSums:
    """The bounds over a Monte Carlo's runs, chunk by chunk (:meth:`chunk`).

    A fixed target has one planned trajectory: its bounds are run 0's (:func:`first_run_bounds`),
    and every run's errors are set against them. A drawn target (random_fields.py): each run
    has its own bounds, along its own planned trajectory from its own filter start, and
    :meth:`bounds` pools them per step as the RMSE pools errors, sqrt of the mean over the runs
    of bound^2 (bounds.csv), with sums in run order."""

    scenario: Scenario
    t: FloatArray
    prefix: tuple[int, ...] = ()
    fixed: list[Bound] | None = field(init=False)
    totals: dict[str, tuple[FloatArray, FloatArray]] = field(init=False)
    counts: dict[str, np.ndarray] = field(init=False)

    @property
    def names(self) -> tuple[str, ...]:
        """The bounds made: ``cv`` and ``truth``, and ``clutter`` in a scenario with clutter."""
        return ("cv", "truth", "clutter") if self.scenario.radar.clutter is not None else ("cv", "truth")

    def __post_init__(self) -> None:
        self.fixed = None if self.scenario.is_random else first_run_bounds(self.scenario, self.prefix)
        self.totals = {name: (np.zeros(self.t.size), np.zeros(self.t.size)) for name in self.names}
        self.counts = {name: np.zeros(self.t.size, dtype=np.int64) for name in self.names}

    def chunk(self, batch: BatchSimulation) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Each bound's (position, velocity) per run and step of ``batch`` (runs, T), NaN where none."""
        shape = (batch.runs, self.t.size)
        if self.fixed is not None:
            return {b.name: tuple(np.broadcast_to(a, shape) for a in b.on(self.t)) for b in self.fixed}  # type: ignore[misc]
        setups = filter_setups(self.scenario, batch.t, batch.z, batch.observer_used, adapt=True)
        position, velocity = planned_targets(self.scenario, batch)
        bounds = run_bounds(self.scenario, batch.t, batch.observer_position, position, velocity,
                            batch.run_maneuvers, setups, batch.seen)  # fmt: skip
        for name, (pos, vel) in bounds.items():
            covered = np.isfinite(pos) & np.isfinite(vel)
            self.counts[name] += covered.sum(axis=0)
            for total, values in zip(self.totals[name], (pos, vel), strict=True):
                add_in_run_order(total, np.where(covered, values * values, 0.0))
        return bounds

    def bounds(self) -> list[Bound]:
        if self.fixed is not None:
            return self.fixed
        out = []
        for name in self.names:
            count = self.counts[name]
            has = count > 0
            position, velocity = (np.sqrt(total[has] / count[has]) for total in self.totals[name])
            out.append(Bound(name, self.t[has], position, velocity))
        return out
