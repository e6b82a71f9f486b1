"""Track logic: when a tentative track is confirmed and when a track is deleted, from what each
scan did to it (a detection assigned, or none). Knows no filter and no engine: the reference
and the fast engine make the same decisions from the same numbers, as they do from
filters/detector.py.

Two logics, as radar trackers have them (Blackman and Popoli, "Design and Analysis of Modern
Tracking Systems", Artech House 1999, ch. 6; MATLAB's ``trackHistoryLogic`` and
``trackScoreLogic`` are the same two):

**History (M of N).** A track's last N scans are kept as bits (1: a detection was assigned).
A tentative track is confirmed once at least M of its last N scans are hits (its first scan,
the detection that started it, counts), and deleted once that can no longer happen within its
first N scans (more than N - M misses among them). A confirmed track is deleted after K misses
in a row.

**Score (sequential probability ratio test).** The track's log-likelihood ratio of "a target"
against "false alarms" (Blackman 2004, "Multiple hypothesis tracking for multiple target
tracking", IEEE AES Magazine 19(1), eq. 2-4) starts at ``L(1) = ln(beta_NT / beta_FA)``, the
densities of new targets and of false alarms per unit of measurement space (m rad^2), and
moves each scan by

    a miss:       dL = ln(1 - P_D)
    a detection:  dL = ln(P_D / ((2 pi)^(M/2) beta_FA sqrt|S|)) - d^2 / 2

with d^2 the detection's normalised innovation squared and S its innovation covariance (M = 3).
Wald's test gives the thresholds from the probability of confirming a false track
(``P_FC``, alpha) and of deleting a true one (``P_TM``, beta): a tentative track is confirmed
at ``L >= ln((1 - beta) / alpha)`` and deleted at ``L <= ln(beta / (1 - alpha))``. A confirmed
track is deleted when its score has fallen by more than ``score_drop`` below the largest it
reached (Blackman and Popoli, sec. 6.2.4: the score of a track that lost its target falls
by about ``-ln(1 - P_D)`` a scan).

A track started by two-point initiation (tracking/initiation.py) has two detections and no
prediction for the second: its score is the first's ``L(1)`` plus the second's likelihood
ratio under a velocity uniform in the ball of the speed bound (Blackman and Popoli, sec. 6.2:
an unknown velocity as a uniform prior over the feasible ones),

    L(2) = ln(beta_NT / beta_FA) + ln(P_D / (beta_FA V)),   V = (4/3) pi (v_max dt)^3 / (r^2 cos e)

``V`` the ball's volume in measurement space (m rad^2; ``dV = r^2 cos e dr db de``) at the
second detection's range ``r`` and elevation ``e``. Wald's test applies to it as to any score:
confirmed at once past the upper threshold, no track at all at or below the lower one.

Either logic may also delete a track whose position has become too uncertain to be worth a
track: ``sqrt(trace P_pos)`` above a stated size (Blackman and Popoli, sec. 6.2.5), a track
coasted through misses being the usual case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TENTATIVE = 0
CONFIRMED = 1
DELETED = 2

HISTORY = "history"
SCORE = "score"
DIM_Z = 3  # range, bearing, elevation


LOGIC_CODES = {HISTORY: 0, SCORE: 1}  # how a compiled tracker is told which logic it runs


@dataclass(frozen=True)
class HistoryLogic:
    """M of N to confirm (``confirm_hits`` of ``confirm_scans``), K misses in a row to delete
    a confirmed track (``delete_misses``)."""

    confirm_hits: int = 3
    confirm_scans: int = 4
    delete_misses: int = 3

    def __post_init__(self) -> None:
        if not 1 <= self.confirm_hits <= self.confirm_scans <= 62:
            raise ValueError(f"expected 1 <= M <= N <= 62, got M={self.confirm_hits}, N={self.confirm_scans}")
        if self.delete_misses < 1:
            raise ValueError(f"expected K >= 1 misses to delete, got {self.delete_misses}")


@dataclass(frozen=True)
class ScoreLogic:
    """The sequential test's densities and error probabilities (module docstring)."""

    p_detect: float = 0.9
    false_alarm_density: float = 1e-6  # beta_FA, per m rad^2
    new_target_density: float = 1e-7  # beta_NT, per m rad^2
    false_confirmation: float = 1e-4  # P_FC, alpha
    true_deletion: float = 1e-3  # P_TM, beta
    score_drop: float = 10.0  # a confirmed track's largest fall below its best score

    def __post_init__(self) -> None:
        if not 0.0 < self.p_detect < 1.0:
            raise ValueError(f"expected 0 < P_D < 1 for a track score, got {self.p_detect}")
        for name in ("false_alarm_density", "new_target_density", "score_drop"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"expected {name} > 0, got {getattr(self, name)}")
        for name in ("false_confirmation", "true_deletion"):
            if not 0.0 < getattr(self, name) < 0.5:
                raise ValueError(f"expected 0 < {name} < 0.5, got {getattr(self, name)}")

    @property
    def initial_score(self) -> float:
        return math.log(self.new_target_density / self.false_alarm_density)

    @property
    def confirm_threshold(self) -> float:
        """Wald's upper threshold ``ln((1 - beta) / alpha)``."""
        return math.log((1.0 - self.true_deletion) / self.false_confirmation)

    @property
    def delete_threshold(self) -> float:
        """Wald's lower threshold ``ln(beta / (1 - alpha))``."""
        return math.log(self.true_deletion / (1.0 - self.false_confirmation))

    @property
    def miss_increment(self) -> float:
        return math.log(1.0 - self.p_detect)


def score_increment(nis: float, log_det_s: float, p_detect: float, false_alarm_density: float) -> float:
    """A detection's change of the track score (module docstring), from its NIS ``d^2`` and
    ``ln |S|``: plain arithmetic, so the fast engine compiles this very function."""
    return (
        math.log(p_detect / false_alarm_density) - 0.5 * DIM_Z * math.log(2.0 * math.pi) - 0.5 * log_det_s - 0.5 * nis
    )


def history_step(status: int, hits: int, scans: int, misses_in_row: int, hit: bool,
                 confirm_hits: int, confirm_scans: int, delete_misses: int) -> tuple[int, int, int, int]:  # fmt: skip
    """One scan of the M-of-N logic. ``hits`` is the bit history (bit 0 the newest scan),
    ``scans`` the scans the track has lived, ``misses_in_row`` the misses since its last hit.
    Returns the new ``(status, hits, scans, misses_in_row)``; plain integers, so the fast
    engine compiles this very function."""
    window = (1 << confirm_scans) - 1
    hits = ((hits << 1) | (1 if hit else 0)) & window
    scans += 1
    misses_in_row = 0 if hit else misses_in_row + 1
    count, bits = 0, hits  # the hits among the last N scans (bit_count, in a form numba compiles)
    while bits:
        bits &= bits - 1
        count += 1
    if status == TENTATIVE:
        if count >= confirm_hits:
            status = CONFIRMED
        elif scans >= confirm_scans or scans - count > confirm_scans - confirm_hits:
            status = DELETED  # M hits within the first N scans can no longer happen
    elif status == CONFIRMED and misses_in_row >= delete_misses:
        status = DELETED
    return status, hits, scans, misses_in_row


TWO_POINT_HITS = 0b11  # a track started by two-point initiation: its first two scans are hits
TWO_POINT_SCANS = 2


def start_two_point(confirm_hits: int) -> tuple[int, int, int, int]:
    """A track started from two detections of successive scans (tracking/initiation.py): both
    count as hits, so an M of N with M <= 2 confirms it at once."""
    return (CONFIRMED if confirm_hits <= TWO_POINT_SCANS else TENTATIVE), TWO_POINT_HITS, TWO_POINT_SCANS, 0


def start_history(confirm_hits: int) -> tuple[int, int, int, int]:
    """A track started on a detection: its first scan a hit, tentative (confirmed at once by a
    1-of-N logic)."""
    return (CONFIRMED if confirm_hits <= 1 else TENTATIVE), 1, 1, 0


def score_step(status: int, score: float, best: float, increment: float, confirm_threshold: float,
               delete_threshold: float, score_drop: float) -> tuple[int, float, float]:  # fmt: skip
    """One scan of the score logic: the score moved by ``increment`` (a miss's or a
    detection's), then the test. Returns the new ``(status, score, best)``."""
    score += increment
    if status == TENTATIVE:
        if score >= confirm_threshold:
            status, best = CONFIRMED, score
        elif score <= delete_threshold:
            status = DELETED
    elif status == CONFIRMED:
        best = max(best, score)
        if best - score > score_drop:
            status = DELETED
    return status, score, best


def two_point_score(initial_score: float, p_detect: float, false_alarm_density: float, max_speed: float, dt: float,
                    range_m: float, elevation_rad: float) -> float:  # fmt: skip
    """A two-point start's score ``L(2)`` (module docstring); plain arithmetic, so the fast
    engine compiles this very function."""
    reach = max_speed * dt
    volume = (4.0 / 3.0) * math.pi * reach * reach * reach / (range_m * range_m * math.cos(elevation_rad))
    return initial_score + math.log(p_detect / (false_alarm_density * volume))


def start_score(initial_score: float, confirm_threshold: float, delete_threshold: float) -> tuple[int, float, float]:
    """A two-point start's ``(status, score, best)`` from its score ``L(2)``: confirmed at once
    if it passes the upper threshold, deleted at once (the pair starts no track) at or below
    the lower one."""
    if initial_score >= confirm_threshold:
        return CONFIRMED, initial_score, initial_score
    if initial_score <= delete_threshold:
        return DELETED, initial_score, -math.inf
    return TENTATIVE, initial_score, -math.inf
