"""The study file of ``radar-ekf tune``: which scenario, which of its ``filters:`` entries, the
search space (dotted paths into that entry with ranges or choices), the objective and the
numbers of trials, tuning runs and validation runs. Data only: experiments/tuning.py runs it.

    scenario: ../scenarios/s2-compare.yaml      # relative to the study file
    filter: imm-cv-ct                           # a filters: entry of that scenario
    space:
      models[1].sigma_w_mps2: {log_uniform: [0.3, 30]}
      models[1].turn_rate_noise_dps2: {log_uniform: [0.01, 3]}
      transition[0][1]: {uniform: [0.001, 0.2]}  # its row's other entry becomes 1 - p
    objective: worst_ratio                      # or a list of objectives: a Pareto front
    trials: 100
    runs: 100
    validation_runs: 200
    seed: 1
"""

from __future__ import annotations

import re
from typing import Literal

from pydantic import Field, model_validator

from radar_ekf.scenario.fields import SchemaVersion, StrictModel

PATH_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")
# A space path under one of these sets the scenario's own section (the filter's side: what the
# entry inherits, its initialisation and P0), never what is simulated: the runs stay common.
SCENARIO_SECTIONS = ("scenario.filter.", "scenario.detector.")


class SearchParameter(StrictModel):
    """One parameter's range: ``uniform: [lo, hi]``, ``log_uniform: [lo, hi]`` (lo > 0; the
    sampler works on its logarithm), ``integer: [lo, hi]`` or ``choice: [a, b, ...]``."""

    uniform: list[float] | None = Field(default=None, min_length=2, max_length=2)
    log_uniform: list[float] | None = Field(default=None, min_length=2, max_length=2)
    integer: list[int] | None = Field(default=None, min_length=2, max_length=2)
    choice: list[float | str] | None = Field(default=None, min_length=1, max_length=100)

    @model_validator(mode="after")
    def _one_kind(self) -> SearchParameter:
        given = [k for k in ("uniform", "log_uniform", "integer", "choice") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("expected one of uniform, log_uniform, integer or choice")
        pair = self.uniform or self.log_uniform or self.integer
        if pair is not None and not pair[0] < pair[1]:
            raise ValueError(f"expected [lo, hi] with lo < hi, got [{pair[0]:g}, {pair[1]:g}]")
        if self.log_uniform is not None and not self.log_uniform[0] > 0.0:
            raise ValueError(f"expected log_uniform: [lo, hi] with lo > 0, got lo = {self.log_uniform[0]:g}")
        return self

    @property
    def kind(self) -> str:
        return next(k for k in ("uniform", "log_uniform", "integer", "choice") if getattr(self, k) is not None)

    def typed(self, value: object) -> float | int | str:
        """``value`` (a trials.csv cell, say) as this parameter's kind gives it to a trial."""
        if self.choice is not None:
            return value if isinstance(value, str) else float(value)  # type: ignore[arg-type]
        if self.integer is not None:
            return int(value)  # type: ignore[call-overload,no-any-return]
        return float(value)  # type: ignore[arg-type]

    def ends(self) -> list[float | int | str]:
        """The values that bound the range (every option of a choice)."""
        if self.choice is not None:
            return list(self.choice)
        pair = self.uniform or self.log_uniform or self.integer
        assert pair is not None
        return [pair[0], pair[1]]


class QuantityObjective(StrictModel):
    """One figure of compare.csv in one phase: ``position_rmse`` or ``velocity_rmse``, or their
    ratio to the ``truth`` bound (``position_rmse_over_bound``, ``velocity_rmse_over_bound``)."""

    quantity: Literal["position_rmse", "velocity_rmse", "position_rmse_over_bound", "velocity_rmse_over_bound"]
    phase: Literal["before", "during", "after"]


NamedObjective = Literal["worst_ratio", "anees", "reference"]
Objective = NamedObjective | QuantityObjective
OBJECTIVE_HELP = (
    "worst_ratio: the largest RMSE over the truth bound over the phases, position and velocity; "
    "anees: |ANEES / 6 - 1| over the settled steps (Chen et al., Fusion 2018); reference: the RMS "
    "log ratio of the median convergence times to the scenario's reference: table (the paper's "
    "Table 2); or {quantity, phase}; a list of two to four of these: a Pareto front"
)


class Study(StrictModel):
    """A tuning study (module docstring)."""

    schema_version: SchemaVersion = 1
    name: str = Field(default="", pattern=r"^$|^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$",
                      description="results go to results/<name>/; defaults to the file's stem")  # fmt: skip
    description: str = ""
    scenario: str = Field(min_length=1, description="the scenario file, relative to the study file")
    filter: str = Field(min_length=1, description="the filters: entry tuned (by name)")
    space: dict[str, SearchParameter] = Field(min_length=1, max_length=50)
    objective: Objective | list[Objective] = Field(default="worst_ratio", description=OBJECTIVE_HELP)
    trials: int = Field(default=100, ge=1, le=100_000)
    runs: int = Field(default=100, ge=2, le=100_000, description="tuning runs, simulated once, used by every trial")
    validation_runs: int = Field(default=200, ge=2, le=1_000_000, description="runs the search never sees")
    seed: int = Field(default=0, ge=0, lt=2**63, description="the sampler's seed")

    @model_validator(mode="after")
    def _objectives(self) -> Study:
        if isinstance(self.objective, list):
            if not 2 <= len(self.objective) <= 4:
                raise ValueError(f"expected one objective or a list of 2 to 4, got {len(self.objective)}")
            if len({objective_label(o) for o in self.objective}) < len(self.objective):
                raise ValueError("expected different objectives, got one twice")
        return self

    @property
    def objectives(self) -> tuple[Objective, ...]:
        """The objectives, minimised; more than one: a Pareto front (no pruning)."""
        return tuple(self.objective) if isinstance(self.objective, list) else (self.objective,)


def objective_label(objective: Objective) -> str:
    """``worst_ratio``, ``position_rmse during``: the objective's name in tables and figures."""
    return objective if isinstance(objective, str) else f"{objective.quantity} {objective.phase}"


def path_parts(dotted: str) -> list[str | int] | None:
    """``models[1].sigma_w_mps2`` as ``['models', 1, 'sigma_w_mps2']``; None if malformed."""
    parts: list[str | int] = []
    for piece in dotted.split("."):
        match = PATH_PART.fullmatch(piece)
        if match is None:
            return None
        parts.append(match.group(1))
        parts += [int(i) for i in re.findall(r"\[(\d+)\]", match.group(2))]
    return parts
