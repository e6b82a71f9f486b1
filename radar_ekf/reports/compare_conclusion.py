"""The conclusion of compare.md: sentences drawn from the comparison's own numbers, each
conditional on them (which tracker is best in which phase, whether it is consistent, what
the detector trade-off says)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from radar_ekf.experiments.compare import CompareResult
from radar_ekf.experiments.filter_choice import ResolvedFilter, engine_for
from radar_ekf.experiments.scoring import figure
from radar_ekf.filters.models import DIM_X
from radar_ekf.reports.common import fmt_num, fmt_pct


def conclusion(result: CompareResult, table: pd.DataFrame) -> list[str]:
    """Sentences that follow from the table: the paper's claim (its chi-square window EKF
    against the fixed-Q EKF of the same sigma_w), the best filter during and after the turn,
    equal-level comparisons of the IMM, the UKF against its EKF twin, and consistency."""
    names = list(result.filters)
    res = result.resolved
    lines: list[str] = []

    def after_rmse(n: str) -> float:
        return figure(table, n, "position_rmse", "after")

    def solution(n: str) -> float:
        return figure(table, n, "convergence_time", "after_maneuver", "solution", "median")

    sc = result.scenario
    base_sigma = sc.filter.sigma_w_mps2
    fixed = next(
        (n for n in names if res[n].kind == "ekf" and res[n].q_policy == "fixed" and res[n].sigma_w == base_sigma), None
    )
    paper = next(
        (
            n
            for n in names
            if res[n].kind == "ekf"
            and res[n].q_policy == "chi2_window"
            and res[n].sigma_w == base_sigma
            and (res[n].detector.window, res[n].detector.alpha, res[n].detector.q_factor)
            == (sc.detector.window, sc.detector.alpha, sc.detector.q_factor)
        ),
        None,
    )
    if not result.maneuvering:
        lines.append("The scenario has no manoeuvre: only the before-turn figures and false-alarm rates apply.")
    if fixed and paper and result.maneuvering:
        a, b = after_rmse(paper), after_rmse(fixed)
        sa, sb = solution(paper), solution(fixed)
        better = a < b
        faster = (math.isfinite(sa) and not math.isfinite(sb)) or (math.isfinite(sa) and math.isfinite(sb) and sa < sb)
        verdict = "holds" if better and faster else ("holds in part" if (better or faster) else "does not hold")
        lines.append(
            f"**The paper's claim {verdict} here.** Its chi-square window EKF (`{paper}`) against the fixed-Q EKF "
            f"with the same sigma_w (`{fixed}`): position RMSE after the turn {fmt_num(a)} m against {fmt_num(b)} m; "
            f"median solution convergence after the turn {'never' if not math.isfinite(sa) else fmt_num(sa) + ' s'} "
            f"against {'never' if not math.isfinite(sb) else fmt_num(sb) + ' s'}."
        )
    if result.maneuvering and len(names) > 1:
        during = {n: v for n in names if math.isfinite(v := figure(table, n, "position_rmse", "during"))}
        after = {n: v for n in names if math.isfinite(v := after_rmse(n))}
        if during and after:
            best_during = min(during, key=during.__getitem__)
            best_after = min(after, key=after.__getitem__)
            lines.append(
                f"**Smallest position RMSE during the turn: `{best_during}`** ({fmt_num(during[best_during])} m); "
                f"**after it: `{best_after}`** ({fmt_num(after[best_after])} m)"
                + (
                    f", against {fmt_num(after[paper])} m for the paper's `{paper}`."
                    if paper in after and best_after != paper
                    else "."
                )
            )
            before = {n: figure(table, n, "position_rmse", "before") for n in names}
            if fixed and best_after != fixed and before[best_after] > before[fixed]:
                lines.append(
                    f"The price before the turn: `{best_after}` has {fmt_num(before[best_after])} m position RMSE "
                    f"on the straight leg against {fmt_num(before[fixed])} m for `{fixed}`."
                )
    lines += _bound_sentences(result, table)
    for n in names:
        imm = res[n].imm
        if imm is None or imm.state_dim != DIM_X or not result.maneuvering:  # CV models only: an EKF twin exists
            continue
        twin = next(
            (
                m
                for m in names
                if res[m].kind == "ekf"
                and res[m].q_policy != "fixed"
                and math.isclose(res[m].sigma_w, min(imm.sigma_w))
                and math.isclose(res[m].sigma_w * math.sqrt(res[m].detector.q_factor), max(imm.sigma_w), rel_tol=1e-6)
            ),
            None,
        )
        if twin is None:
            continue
        fa_imm, fa_twin = (
            figure(table, n, "false_alarm_rate", "before"),
            figure(table, twin, "false_alarm_rate", "before"),
        )
        lines.append(
            f"Between the same two noise levels ({min(imm.sigma_w):g} and {max(imm.sigma_w):g} m/s^2): position RMSE "
            f"during the turn {fmt_num(figure(table, n, 'position_rmse', 'during'))} m for the IMM `{n}` against "
            f"{fmt_num(figure(table, twin, 'position_rmse', 'during'))} m for the switched EKF `{twin}`, after it "
            f"{fmt_num(after_rmse(n))} m against {fmt_num(after_rmse(twin))} m; on the straight leg the IMM's "
            f"high-noise model is above probability {imm.flag_probability:g} on {fmt_pct(fa_imm)} of the steps where "
            f"the detector flags {fmt_pct(fa_twin)}."
        )
    for n in names:
        if res[n].kind != "ukf":
            continue
        twin = next(
            (
                m
                for m in names
                if res[m].kind == "ekf" and res[m].q_policy == res[n].q_policy and res[m].detector == res[n].detector
                and res[m].sigma_w == res[n].sigma_w
            ),
            None,
        )  # fmt: skip
        if twin is None:
            continue
        rel = max(
            (
                abs(figure(table, n, q, p) - figure(table, twin, q, p)) / figure(table, twin, q, p)
                for q in ("position_rmse", "velocity_rmse")
                for p in ("before", "during", "after")
                if math.isfinite(figure(table, twin, q, p)) and figure(table, twin, q, p) > 0
            ),
            default=math.nan,
        )
        if not math.isfinite(rel):
            continue
        cost = (
            f"The UKF costs {fmt_num(figure(table, n, 'cpu_per_step', 'all'))} µs per run-step "
            f"({engine_for(res[n], result.engine)} engine)."
        )
        if rel < UKF_SAME:
            limit = ", the motion model's mismatch in the turn is" if result.maneuvering else ""
            lines.append(
                f"The UKF `{n}` and the EKF `{twin}` (same policy) differ by at most {100 * rel:.2g} % in any RMSE "
                f"figure: the measurement's nonlinearity is not what limits this problem{limit}. {cost}"
            )
        else:
            lines.append(
                f"The UKF `{n}` and the EKF `{twin}` (same policy) differ by up to {100 * rel:.2g} % in an RMSE "
                f"figure: here the measurement's nonlinearity over the filter's uncertainty matters. {cost}"
            )
    if result.tradeoff is not None and not result.tradeoff.empty:
        lines += _tradeoff_sentences(result.tradeoff)
    lines += _consistency_sentences(result, table)
    return lines


UKF_SAME = 0.01  # RMSEs within 1 %: the UKF and the EKF are the same tracker here
BELOW_BOUND = 0.8  # a ratio under this is no rounding or sampling error: the bound or the tracker is wrong


def _held_or_restarted(resolved: ResolvedFilter) -> bool:
    """Whether a filter holds its climb rate to a bound or restarts after gaps: information, or a
    start afresh, that the truth bound does not have."""
    return math.isfinite(resolved.max_climb_rate) or math.isfinite(resolved.restart_after)


def _bound_sentences(result: CompareResult, table: pd.DataFrame) -> list[str]:
    """The tracker closest to the truth bound in each phase, and any that falls well below it."""
    names = list(result.filters)
    ratios = {
        p: {n: v for n in names if math.isfinite(v := figure(table, n, "position_rmse_over_bound", p))}
        for p in ("before", "during", "after")
    }
    ratios = {p: r for p, r in ratios.items() if r}
    if not ratios:
        return []
    best = {p: min(r, key=r.__getitem__) for p, r in ratios.items()}
    parts = [f"{PHASE_WORDS[p]} `{best[p]}` at {ratios[p][best[p]]:.2f} x the bound" for p in ratios]
    lines = ["**Closest to the position bound:** " + "; ".join(parts) + "."]
    low = [(p, n, v) for p, r in ratios.items() for n, v in r.items() if v < BELOW_BOUND]
    if low:
        cases = ", ".join(f"`{n}` {PHASE_WORDS[p]} ({v:.2f})" for p, n, v in low)
        bounded = sorted({n for _, n, _ in low if _held_or_restarted(result.resolved[n])})
        held = (
            f" {', '.join(f'`{n}`' for n in bounded)} {'holds its' if len(bounded) == 1 else 'hold their'} "
            "estimate to bounds or restart it after gaps (max_climb_rate_mps, restart_after_s), which the bound "
            'does not (docs/model.md, "Restart after a gap", "The bound knows neither").'
            if bounded
            else ""
        )
        lines.append(
            f"Below the bound by more than {100 * (1 - BELOW_BOUND):.0f} %: {cases}. A lower bound cannot be beaten "
            "by that much: either the tracker's figures or the bound's assumptions are wrong here (docs/model.md, "
            f'"Bounds": the bound draws the sense of the turn anew at each step).{held}'
        )
    else:
        lowest = min((v, p, n) for p, r in ratios.items() for n, v in r.items())
        lines.append(
            f"No filter is below the bound (lowest: `{lowest[2]}` {PHASE_WORDS[lowest[1]]}, {lowest[0]:.2f})."
            if lowest[0] >= 1.0
            else f"None is more than {100 * (1 - BELOW_BOUND):.0f} % below it (lowest: `{lowest[2]}` "
            f"{PHASE_WORDS[lowest[1]]}, {lowest[0]:.2f})."
        )
    return lines


PHASE_WORDS = {"before": "before the turn", "during": "during the turn", "after": "after the turn"}


def _consistency_sentences(result: CompareResult, table: pd.DataFrame) -> list[str]:
    """Where the ANEES lies against its 95 % band, phase by phase: the side (below, inside,
    above) on which most of each filter's steps fall, and the range of that share."""
    names = list(result.filters)
    inside = {n: figure(table, n, "anees_inside_95", "all", statistic="fraction") for n in names}
    finite = {n: v for n, v in inside.items() if math.isfinite(v)}
    if not finite:
        return []
    best = max(finite, key=finite.__getitem__)
    parts = []
    for phase, words in PHASE_WORDS.items():
        shares = {
            n: {side: figure(table, n, "anees_band", phase, statistic=side) for side in ("below", "inside", "above")}
            for n in names
        }
        shares = {n: v for n, v in shares.items() if all(math.isfinite(x) for x in v.values())}
        if not shares:
            continue
        sides = {n: max(v, key=v.__getitem__) for n, v in shares.items()}
        if len(set(sides.values())) == 1:
            side = next(iter(sides.values()))
            values = [shares[n][side] for n in shares]
            low, high = fmt_pct(min(values)), fmt_pct(max(values))
            span = low if min(values) == max(values) else f"{low} to {high}"
            who = "every filter's" if len(shares) > 1 else "the"
            text = f"{words}, {who} ANEES is {side} its band on {span} of the steps"
            process = result.scenario.target.process_noise_mps2
            if phase == "before" and side == "below":
                lowest = min(result.resolved[n].sigma_w for n in shares)
                if process < lowest:
                    text += (
                        f" (pessimistic: the truth's process noise is {process:g} m/s^2, the filters assume "
                        f"{lowest:g} or more)"
                    )
            parts.append(text)
        else:
            counts = ", ".join(
                f"{sum(1 for s in sides.values() if s == side)} mostly {side}" for side in ("below", "inside", "above")
            )
            parts.append(f"{words}: {counts}")
    head = (
        f"Consistency: the ANEES is inside its 95 % band on at most {fmt_pct(finite[best])} of the steps (`{best}`)"
        if finite[best] < 0.5
        else f"Consistency: the ANEES is inside its 95 % band on up to {fmt_pct(finite[best])} of the steps (`{best}`)"
    )
    return [head + ("; " + "; ".join(parts) if parts else "") + "."]


def _tradeoff_sentences(tr: pd.DataFrame) -> list[str]:
    """What alpha and L buy: per window, the mean delay and false-alarm rate at the grid's
    smallest and largest alpha; the spread of delays across windows at equal alpha; and how
    the measured false-alarm rates compare with alpha. Windows never decided are named."""
    window = tr[tr["detector"] == "chi2_window"]
    if window.empty:
        return []
    low, high = window["alpha"].min(), window["alpha"].max()
    parts, silent = [], []
    for w, rows in window.groupby("window", sort=True):
        a = rows[rows["alpha"] == low].iloc[0]
        b = rows[rows["alpha"] == high].iloc[0]
        if not (math.isfinite(a["delay_mean_s"]) and math.isfinite(b["delay_mean_s"])):
            silent.append(str(w))
            continue
        parts.append(
            f"L = {w}: {a['delay_mean_s']:.2g} s and {fmt_pct(float(a['false_alarm_rate']))} at alpha {low:g}, "
            f"{b['delay_mean_s']:.2g} s and {fmt_pct(float(b['false_alarm_rate']))} at alpha {high:g}"
        )
    lines = []
    if parts:
        decided = window[np.isfinite(window["delay_mean_s"].to_numpy(dtype=float))]
        spread = decided.groupby("alpha")["delay_mean_s"].agg(lambda v: float(v.max() - v.min())).max()
        ratio = (decided["false_alarm_rate"] / decided["alpha"]).to_numpy(dtype=float)
        ratio = ratio[np.isfinite(ratio)]
        text = (
            "Detector settings (trade-off grid, Q unchanged; mean detection delay and false-alarm rate): "
            + "; ".join(parts)
            + f". At equal alpha the window length moves the mean delay by at most {spread:.2g} s."
        )
        if ratio.size:
            text += f" Measured false-alarm rates are {ratio.min():.2g} to {ratio.max():.2g} times alpha."
        lines.append(text)
    if silent:
        lines.append(f"Windows never filled or never flagging the turn in the trade-off: L = {', '.join(silent)}.")
    return lines
