"""Errors run by run, and grouped by what the runs drew: which tracker holds up on which turns.

``run_errors.csv`` holds each run's phase RMSEs per filter (from
:func:`radar_ekf.evaluation.reduction.run_phase_sums`). For a random scenario, ``by_draw.csv`` pools them
over groups of runs, field by drawn field: one group per option of a ``choice``, else up to
:data:`MAX_GROUPS` groups of nearly equal size, ordered by the drawn value (at least
:data:`MIN_RUNS_PER_GROUP` runs each). A group's RMSE is pooled as compare.csv's is,
``sqrt(sum of squared errors / steps)`` over its runs' steps in the phase, so the groups of one
field pool back to compare.csv's figure; its standard error takes the runs as independent
draws (the ratio estimator's delta method, :func:`pooled_with_influence`), and a filter leads
a group clearly when it is ahead of the next by more than :data:`CLEAR_LEAD` standard errors
of their difference on the same runs.
"""

from __future__ import annotations

import math
import typing
from pathlib import Path

import numpy as np
import pandas as pd

from radar_ekf.evaluation.phases import PHASE_NAMES
from radar_ekf.experiments.compare import CompareResult
from radar_ekf.reports.common import fmt_num
from radar_ekf.scenario.random_fields import RandomField, flight_of

MAX_GROUPS = 5
MIN_RUNS_PER_GROUP = 20  # fewer and a group's RMSE is mostly one or two runs' luck
BY_DRAW_PHASES = ("during", "after")  # where the drawn turn matters (before it, every run is alike)


def _rmse(total: np.ndarray | float, steps: np.ndarray | float) -> np.ndarray:
    """sqrt(total / steps), NaN where no step holds an estimate."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.asarray(steps) > 0, np.sqrt(np.asarray(total) / np.asarray(steps)), np.nan)


RUN_BLOCK = 50_000  # runs per block of run_errors.csv written at a time (~20 MB of frame per filter)


def _run_errors_frame(name: str, sums: np.ndarray, first_run: int) -> pd.DataFrame:
    """Rows of run_errors.csv for one filter's runs ``first_run ...`` (``sums``: their
    run_phase_sums rows)."""
    runs = sums.shape[0]
    return pd.DataFrame(
        {
            "filter": name,
            "run": np.repeat(np.arange(first_run, first_run + runs), len(PHASE_NAMES)),
            "phase": np.tile(np.array(PHASE_NAMES), runs),
            "steps": sums[:, :, 2].reshape(-1).astype(np.int64),
            "position_rmse_m": _rmse(sums[:, :, 0], sums[:, :, 2]).reshape(-1),
            "velocity_rmse_mps": _rmse(sums[:, :, 1], sums[:, :, 2]).reshape(-1),
        }
    )


def run_errors_table(result: CompareResult) -> pd.DataFrame:
    """run_errors.csv: per filter, run and phase, the steps with an estimate in the phase and
    the run's position and velocity RMSE over them (NaN: none, e.g. after a divergence)."""
    return pd.concat([_run_errors_frame(n, fb.run_phases, 0) for n, fb in result.filters.items()],
                     ignore_index=True)  # fmt: skip


def write_run_errors(result: CompareResult, path: Path) -> None:
    """Write :func:`run_errors_table` to ``path`` a block of :data:`RUN_BLOCK` runs at a time, so
    the table (as a frame about 150 bytes a row in memory, three rows a run and filter) is never
    whole in memory."""
    with path.open("w", encoding="utf-8", newline="") as handle:
        header = True
        for name, fb in result.filters.items():
            for first in range(0, fb.run_phases.shape[0], RUN_BLOCK):
                block = _run_errors_frame(name, fb.run_phases[first : first + RUN_BLOCK], first)
                block.to_csv(handle, index=False, header=header, float_format="%.7g")
                header = False


def draw_groups(field: RandomField, values: pd.Series) -> list[tuple[str, float, float, np.ndarray]]:
    """Runs grouped by what they drew for ``field``: (label, lowest value, highest value, run
    indices), in order. A choice: one group per option drawn, in the file's order (lowest and
    highest NaN for names). Otherwise the runs that use their draw (not NaN) sorted by value
    (stably, so ties keep run order) and split into ``min(MAX_GROUPS, runs // MIN_RUNS_PER_GROUP)``
    groups, at least one."""
    drawn = values.to_numpy()
    if field.distribution == "choice":
        groups = []
        for option in dict.fromkeys(field.values):  # an option written twice is one group
            members = np.flatnonzero(drawn == option)
            if members.size:
                number = math.nan if isinstance(option, str) else float(option)
                groups.append((str(option) if isinstance(option, str) else f"{number:.15g}", number, number, members))
        return groups
    numbers = drawn.astype(float)
    used = np.flatnonzero(np.isfinite(numbers))  # NaN: a draw the run does not use (another flight's)
    count = max(1, min(MAX_GROUPS, used.size // MIN_RUNS_PER_GROUP))
    groups = []
    if used.size == 0:
        return groups
    for members in np.array_split(used[np.argsort(numbers[used], kind="stable")], count):
        low, high = float(numbers[members].min()), float(numbers[members].max())
        groups.append((f"{fmt_num(low)} to {fmt_num(high)}", low, high, np.sort(members)))
    return groups


def pooled_with_influence(sums: np.ndarray, column: int) -> tuple[float, np.ndarray]:
    """A group's pooled RMSE ``sqrt(S / N)`` (S the sum of column ``column`` of ``sums``, the
    runs' (squared errors, steps) rows, N their steps) and each run's influence on it: the
    linearisation ``u_i = (s_i - R n_i) / (2 sqrt(R) N / m)``, ``R = S / N``, of the ratio
    estimator (Cochran, Sampling Techniques, 3rd ed., sec. 6.3). The runs being independent
    draws, ``sqrt(sum u_i^2 / (m (m - 1)))`` is the RMSE's standard error, and the same of
    ``u_a - u_b`` that of two filters' difference on the same runs."""
    squared, steps = sums[:, column], sums[:, 2]
    total = float(steps.sum())
    if total <= 0.0:
        return math.nan, np.full(sums.shape[0], np.nan)
    ratio = float(squared.sum()) / total
    rmse = math.sqrt(ratio)
    if rmse == 0.0:
        return rmse, np.zeros(sums.shape[0])
    return rmse, (squared - ratio * steps) / (2.0 * rmse * total / sums.shape[0])


def standard_error(influence: np.ndarray) -> float:
    """sqrt(sum u^2 / (m (m - 1))): NaN with fewer than two runs."""
    m = influence.size
    return math.sqrt(float(np.sum(influence**2)) / (m * (m - 1))) if m > 1 else math.nan


CLEAR_LEAD = 2.0  # standard errors of the paired difference by which a group's lowest RMSE must lead


def by_draw_table(result: CompareResult, draws: pd.DataFrame) -> pd.DataFrame:
    """by_draw.csv: per drawn field, group of runs (:func:`draw_groups`), filter and phase
    (:data:`BY_DRAW_PHASES`), the pooled position and velocity RMSE of the group's runs with
    their standard errors (:func:`pooled_with_influence`), how many runs and steps it pools,
    how many of them the filter diverged on (their steps after it drop out), and
    ``clear_lead``: the group's lowest position RMSE in the phase, lower than the next
    filter's by more than :data:`CLEAR_LEAD` standard errors of their difference on the same
    runs, with no diverged run (a filter that fails on a group's hardest runs could look best
    on the rest); True on that filter's row only; empty for a fixed scenario."""
    rows: list[dict[str, typing.Any]] = []
    for field in result.scenario.random_fields:
        for index, (label, low, high, members) in enumerate(draw_groups(field, draws[field.dotted])):
            for phase in BY_DRAW_PHASES:
                j = PHASE_NAMES.index(phase)
                influences = {}
                for name, fb in result.filters.items():
                    sums = fb.run_phases[members, j, :]
                    position, influences[name] = pooled_with_influence(sums, 0)
                    velocity, velocity_influence = pooled_with_influence(sums, 1)
                    rows.append(
                        {
                            "field": field.dotted,
                            "group": index,
                            "drawn": label,
                            "value_low": low,
                            "value_high": high,
                            "runs": int(members.size),
                            "filter": name,
                            "phase": phase,
                            "steps": int(sums[:, 2].sum()),
                            "diverged_runs": int(np.count_nonzero(fb.failed_at[members] >= 0)),
                            "position_rmse_m": position,
                            "position_rmse_se_m": standard_error(influences[name]),
                            "velocity_rmse_mps": velocity,
                            "velocity_rmse_se_mps": standard_error(velocity_influence),
                            "clear_lead": False,
                        }
                    )
                _mark_clear_lead(rows[-len(influences) :], influences)
    return pd.DataFrame(rows)


def _mark_clear_lead(rows: list[dict[str, typing.Any]], influences: dict[str, np.ndarray]) -> None:
    ranked = sorted((r for r in rows if math.isfinite(r["position_rmse_m"])), key=lambda r: r["position_rmse_m"])
    if len(ranked) < 2:
        return
    best, runner_up = ranked[0], ranked[1]
    spread = standard_error(influences[best["filter"]] - influences[runner_up["filter"]])
    lead = runner_up["position_rmse_m"] - best["position_rmse_m"]
    best["clear_lead"] = bool(math.isfinite(spread) and lead > CLEAR_LEAD * spread and not best["diverged_runs"])


def by_draw_lines(by_draw: pd.DataFrame, names: list[str], found: bool = False) -> list[str]:
    """compare.md's "By draw" section: per drawn field, the filters' position RMSE during and
    after the turn in each group of runs (empty for a fixed scenario)."""
    if by_draw.empty:
        return []
    lines = [
        "",
        "## By draw",
        "",
        f"Position RMSE during / after {'the manoeuvres found' if found else 'the turn'} (m), pooled over the "
        "runs of each group: the runs split by what "
        "they drew, one field at a time (a choice: by option; a range: into groups of nearly equal size by value). "
        "± one standard error (the runs taken as independent draws; delta method, which reads low when a few runs "
        "are far worse than the rest). **Bold**: the group's lowest, "
        f"ahead of the next filter by more than {CLEAR_LEAD:g} standard errors of their difference on the same runs, "
        "with no run diverged. "
        "Each field's groups mix whatever the other fields drew. `by_draw.csv` has the velocity RMSE too, "
        "`run_errors.csv` each run's own; `by_draw.png` draws this.",
    ]
    for field, part in by_draw.groupby("field", sort=False):
        groups = part.drop_duplicates("group")[["group", "drawn", "runs"]].to_numpy().tolist()
        flight = flight_of(str(field).split("."))  # a flight's own field: used by the runs that fly it
        flown = f" (the {sum(g[2] for g in groups)} runs that fly {flight})" if flight else ""
        lines += [
            "",
            f"`{field}`{flown}:",
            "",
            "| Filter | " + " | ".join(f"{drawn} ({runs} runs)" for _, drawn, runs in groups) + " |",
            "|---|" + "---|" * len(groups),
        ]
        rows = {(r["filter"], r["group"], r["phase"]): r for r in part.to_dict("records")}
        for name in names:
            cells = [" / ".join(_cell(rows[(name, group, p)]) for p in BY_DRAW_PHASES) for group, _, _ in groups]
            lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return lines


def _cell(row: typing.Mapping[typing.Hashable, typing.Any]) -> str:
    """``5,779 ±365``, bold where the filter leads its group clearly."""
    text = f"{fmt_num(float(row['position_rmse_m']))} ±{fmt_two_digits(float(row['position_rmse_se_m']))}"
    text = f"**{text}**" if bool(row["clear_lead"]) else text
    return text + (f" ({row['diverged_runs']} diverged)" if row["diverged_runs"] else "")


def fmt_two_digits(x: float) -> str:
    """A standard error to two significant digits, without an exponent: 9.3, 19, 320, 1,400."""
    if not math.isfinite(x):
        return "–"
    if x == 0.0:
        return "0"
    rounded = round(x, 1 - math.floor(math.log10(abs(x))))
    return f"{rounded:,.0f}" if abs(rounded) >= 10 else f"{rounded:.2g}"
