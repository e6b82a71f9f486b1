"""compare.md's section on track loss and divergence, in every scenario: each filter's runs
lost (track_loss.py) and diverged (envelope.py), its RMSE over the runs it held, and that RMSE
against the bound (in clutter, the bound in clutter: clutter_bound.py)."""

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
    """The "Track loss and divergence" section: the clutter (if any), the loss and envelope
    definitions, and one row per filter."""
    radar = result.scenario.radar
    clutter = radar.clutter
    sigmas = radar_sigmas(radar)
    loss = result.scenario.track_loss
    bound = "clutter" if clutter is not None else "truth"
    # a drawn target's bound is each run's own: pooled over every run it is no yardstick for the
    # held runs alone, which may be the easier ones (compare.csv keeps the ratio)
    drawn = result.scenario.is_random
    phases = [p for p in PHASE_NAMES if not math.isnan(figure(table, names[0], "position_rmse", p))]
    lines = ["", "## Track loss and divergence", ""]
    if clutter is not None:
        lines += [
            f"In clutter: every scan holds a Poisson number of false alarms, {clutter.density(sigmas):.4g} per m x rad "
            f"x rad of (range, bearing, elevation): {clutter.expected_per_scan(sigmas):.4g} a scan on average over the "
            f"simulated region of {' x '.join(f'{2 * c:g}' for c in clutter.cell_sigmas)} sigmas of range, bearing "
            f"and elevation, and {clutter.density(sigmas) * _noise_gate_volume(sigmas):.3g} inside the radar's 99 % "
            "noise gate. A filter with an association picks its measurement from the scan; one without is given the "
            "target's own detection (the yardstick). The bound in clutter is `clutter` in bounds.csv: the `truth` "
            "bound with the information reduction factor of the density, P_D and P_G.",
            "",
        ]  # fmt: skip
    lines += [
        f"A track is lost from the first of {loss.scans} scans in a row at which the estimate's predicted "
        f"measurement lies more than {loss.sigmas:g} standard deviations of R from the truth's, and a run "
        f"diverges at the first scan at which its estimate is faster than {loss.max_speed_mps:g} m/s or farther "
        f"than {loss.max_range_m / 1000:g} km from the radar (`track_loss` in the scenario; docs/compare.md, "
        "'Track loss and divergence'). A diverged run is failed there: no figure of this report scores it after "
        "that scan. A failed filter is lost where it fails, and lost stays lost; 'regained' counts the lost runs "
        f"whose last estimate is back within {loss.sigmas:g} sigmas (a tracker that had kept the track going would "
        "have come back: a lag, not a wrong target). Without clutter only the scans at which the target was "
        "detected count towards a loss: a scan holds the target's detection or nothing, so a coverage hole is "
        "coasted, not lost. The held runs are the runs never lost; their RMSE pools them alone, and its ratio is to "
        "the bound pooled over every run"
        + (" (not shown: this target is drawn per run, and the held runs may be the easier ones)" if drawn else "")
        + f". Each filter filtered {result.runs} runs.",
        "",
        "| Filter | association | runs lost (regained) | runs diverged | lost at, s (p10 / median / p90) | "
        + f"position RMSE of the held runs {' / '.join(phases)} | velocity RMSE of the held runs {' / '.join(phases)} "
        + f"| position of the held runs / {bound} bound {' / '.join(phases)} | velocity of the held runs / {bound} "
        + f"bound {' / '.join(phases)} |",
        "|---|---|---|---|---|---|---|---|---|",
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
        ratios = [
            " / ".join(f"{figure(table, n, f'{q}_rmse_held_over_bound', p, bound):.2f}" for p in phases)
            if not drawn
            else "–"
            for q in ("position", "velocity")
        ]
        lost = fmt_pct(figure(table, n, "track_lost", "all", statistic="fraction"))
        lost += f" ({fmt_pct(figure(table, n, 'track_lost_regained', 'all', statistic='fraction'))})"
        exits = figure(table, n, "envelope_exits", "all", statistic="count")
        diverged = "–" if math.isnan(exits) else str(int(exits))
        lines.append(
            f"| `{n}` | {how} | {lost} | {diverged} | {when} | {held[0]} m | {held[1]} m/s | {ratios[0]} | "
            f"{ratios[1]} |".replace("nan", "–")
        )
    return lines


def _noise_gate_volume(sigmas: tuple[float, float, float]) -> float:
    """The radar's 99 % noise gate in m x rad x rad (scenario.clutter's ``per_gate`` gate)."""
    from radar_ekf.scenario.clutter import NOISE_GATE_PROBABILITY
    from radar_ekf.stats import chi2_quantile

    return float(4.0 / 3.0 * math.pi * chi2_quantile(NOISE_GATE_PROBABILITY, 3) ** 1.5 * math.prod(sigmas))
