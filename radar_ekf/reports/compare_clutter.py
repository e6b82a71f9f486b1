"""compare.md's section on clutter: each tracker's track loss (track_loss.py), its RMSE over
the runs it held, and its RMSE against the bound in clutter (clutter_bound.py)."""

from __future__ import annotations

import math

import pandas as pd

from radar_ekf.evaluation.phases import PHASE_NAMES
from radar_ekf.experiments.compare import CompareResult
from radar_ekf.experiments.filter_choice import describe_association
from radar_ekf.experiments.scoring import figure
from radar_ekf.reports.common import fmt_num, fmt_pct
from radar_ekf.scenario.schema import radar_sigmas


def _seconds(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:.0f}"


def track_loss_lines(result: CompareResult, table: pd.DataFrame, names: list[str]) -> list[str]:
    """The "In clutter" section: the clutter, the loss definition, and one row per filter."""
    radar = result.scenario.radar
    clutter = radar.clutter
    assert clutter is not None
    sigmas = radar_sigmas(radar)
    loss = result.scenario.track_loss
    phases = [p for p in PHASE_NAMES if not math.isnan(figure(table, names[0], "position_rmse", p))]
    lines = [
        "",
        "## In clutter",
        "",
        f"Every scan holds a Poisson number of false alarms, {clutter.density(sigmas):.4g} per m x rad x rad of "
        f"(range, bearing, elevation): {clutter.expected_per_scan(sigmas):.4g} a scan on average over the simulated "
        f"region of {' x '.join(f'{2 * c:g}' for c in clutter.cell_sigmas)} sigmas of range, bearing and elevation, "
        "and "
        f"{clutter.density(sigmas) * _noise_gate_volume(sigmas):.3g} inside the radar's 99 % noise gate. A filter with "
        "an association picks its measurement from the scan; one without is given the target's own detection "
        "(the yardstick). A track is lost from the first of "
        f"{loss.scans} scans in a row at which the estimate's predicted measurement lies more than {loss.sigmas:g} "
        "standard deviations of R from the truth's (docs/clutter.md, \"Track loss\"); a failed filter is lost "
        "where it fails, and lost stays lost; \"regained\" counts the lost runs whose last estimate is back within "
        f"{loss.sigmas:g} sigmas (a tracker that had kept the track going would have come back: a lag, not a wrong "
        "target). The bound in clutter is `clutter` in bounds.csv: the `truth` bound with the information "
        "reduction factor of the density, P_D and P_G.",
        "",
        "| Filter | association | runs lost (regained) | lost at, s (p10 / median / p90) | "
        + f"position RMSE of the held runs {' / '.join(phases)} | velocity RMSE of the held runs {' / '.join(phases)} "
        + f"| position of the held runs / clutter bound {' / '.join(phases)} | position of all runs / clutter bound "
        + f"{' / '.join(phases)} |",
        "|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for n in names:
        association = result.resolved[n].association
        how = "the target's own detection" if association is None else describe_association(association)
        when = " / ".join(
            _seconds(figure(table, n, "track_loss_time", "all", statistic=s)) for s in ("p10", "median", "p90")
        )
        held = [
            " / ".join(fmt_num(figure(table, n, f"{q}_rmse_held", p)) for p in phases) for q in ("position", "velocity")
        ]
        ratio = " / ".join(f"{figure(table, n, 'position_rmse_held_over_bound', p, 'clutter'):.2f}" for p in phases)
        ratio += " | " + " / ".join(f"{figure(table, n, 'position_rmse_over_bound', p, 'clutter'):.2f}" for p in phases)
        lost = fmt_pct(figure(table, n, "track_lost", "all", statistic="fraction"))
        lost += f" ({fmt_pct(figure(table, n, 'track_lost_regained', 'all', statistic='fraction'))})"
        lines.append(f"| `{n}` | {how} | {lost} | {when} | {held[0]} m | {held[1]} m/s | {ratio} |".replace("nan", "–"))
    return lines


def _noise_gate_volume(sigmas: tuple[float, float, float]) -> float:
    """The radar's 99 % noise gate in m x rad x rad (scenario.clutter's ``per_gate`` gate)."""
    from radar_ekf.scenario.clutter import NOISE_GATE_PROBABILITY
    from radar_ekf.stats import chi2_quantile

    return float(4.0 / 3.0 * math.pi * chi2_quantile(NOISE_GATE_PROBABILITY, 3) ** 1.5 * math.prod(sigmas))
