"""The metrics of an air picture: which confirmed track holds which true target at each scan,
and, per target, how soon it was held, for how much of its time, with how many breaks and
identity swaps; and the confirmed tracks that held no target at all.

Every figure comes from one track-to-truth assignment per scan, the GOSPA assignment of
evaluation/gospa.py with its cutoff c: a truth and a track are paired when the optimal
assignment of ``min(d, c)^p`` pairs them and they are closer than c (3-D position). Defined,
for a truth seen by the radar over the scans ``covered`` (the scans it is alive and in
coverage):

- **time to first track**: from its first covered scan to the first scan a confirmed track is
  paired with it (NaN if none ever is);
- **completeness**: the share of its covered scans at which a confirmed track is paired with it;
- **breaks**: the times it is held, then not, then held again (by any track): its held stretches
  less one, counted over its covered scans;
- **identity swaps**: the times the track paired with it differs from the one paired at its
  previous held scan (a gap between them does not forgive a change of track);
- **false tracks**: confirmed tracks (by id) paired with no truth at any scan of their life;
  per hour of radar time, their count over the run's duration.

The same definitions are MATLAB's ``trackAssignmentMetrics`` in spirit (its "breaks" and
"swaps"); the single assignment shared by every figure is what GOSPA already computes."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radar_ekf.evaluation.gospa import assigned_pairs
from radar_ekf.geometry import FloatArray

NO_TRACK = -1
SCORE_BLOCK = 1024  # scans whose distances scan_scores holds at once


def scan_scores(truths: FloatArray, tracks: FloatArray, track_ids: np.ndarray, cutoff: float,
                order: float = 2.0) -> tuple[FloatArray, np.ndarray]:  # fmt: skip
    """Each scan's ``[gospa, localisation, missed, false]`` (T, 4) and the id of the confirmed
    track paired with each truth (T, N; -1 for none), both from one GOSPA assignment a scan:
    gospa.gospa_scan's, with the distances of a block of scans computed at once and a scan whose
    pairs closer than c are disjoint (each truth near one track at most, each track near one
    truth at most) paired without the assignment, which can only pair them so (every other
    pair costs c^p, as leaving both alone does): the same pairs and the same sums, in the same
    order (tests/unit/evaluation/test_gospa.py checks it against gospa_scan).

    ``truths`` (T, N, 3) are NaN where a target is not seen; ``tracks`` (T, M, 3) the confirmed
    tracks' positions, NaN in slots holding none; ``track_ids`` (T, M) their ids."""
    if not cutoff > 0.0 or not order >= 1.0:
        raise ValueError(f"GOSPA needs a cutoff c > 0 and an order p >= 1, got c={cutoff!r}, p={order!r}")
    steps, count = truths.shape[0], truths.shape[1]
    table = np.empty((steps, 4))
    held = np.full((steps, count), NO_TRACK, dtype=np.int64)
    truth_real = np.asarray(np.isfinite(truths).all(axis=-1))
    track_real = np.asarray(np.isfinite(tracks).all(axis=-1))
    half = cutoff**order / 2.0
    for k in range(steps):
        if k % SCORE_BLOCK == 0:  # the distances a block of scans at a time: (block, N, M) in memory
            with np.errstate(invalid="ignore", over="ignore"):  # NaN where either is missing; inf past 1e154 m
                block = distances_by_scan(truths[k : k + SCORE_BLOCK], tracks[k : k + SCORE_BLOCK])
            near_block = np.asarray(block < cutoff)
        distance, near_all = block[k % SCORE_BLOCK], near_block[k % SCORE_BLOCK]
        real_truths = np.flatnonzero(truth_real[k])
        real_tracks = np.flatnonzero(track_real[k])
        near = near_all[real_truths][:, real_tracks]
        if near.sum(axis=0).max(initial=0) <= 1 and near.sum(axis=1).max(initial=0) <= 1:
            rows, cols = np.nonzero(near)  # in order of truth, as the assignment's
        else:
            rows, cols = assigned_pairs(distance[real_truths][:, real_tracks], cutoff, order)
        paired = distance[real_truths[rows], real_tracks[cols]]
        localisation = float(np.sum(paired**order))
        missed = half * (real_truths.size - rows.size)
        false = half * (real_tracks.size - cols.size)
        table[k] = (localisation + missed + false) ** (1.0 / order), localisation, missed, false
        held[k, real_truths[rows]] = track_ids[k, real_tracks[cols]]
    return table, held


def distances_by_scan(truths: FloatArray, tracks: FloatArray) -> FloatArray:
    """gospa.distances of every scan at once: (T, N, 3) and (T, M, 3) to (T, N, M)."""
    difference = truths[:, :, None, :] - tracks[:, None, :, :]
    return np.asarray(np.sqrt(np.sum(difference * difference, axis=-1)), dtype=float)


def held_by(truths: FloatArray, tracks: FloatArray, track_ids: np.ndarray, cutoff: float,
            order: float = 2.0) -> np.ndarray:  # fmt: skip
    """The id of the confirmed track paired with each truth at each scan, (T, N), -1 for none
    (:func:`scan_scores`)."""
    return scan_scores(truths, tracks, track_ids, cutoff, order)[1]


@dataclass(frozen=True)
class TruthRecord:
    """One true target's figures over a run (module docstring)."""

    time_to_first_track_s: float
    completeness: float
    breaks: int
    swaps: int
    covered_scans: int


def truth_records(t: FloatArray, held: np.ndarray, covered: np.ndarray) -> list[TruthRecord]:
    """Each truth's :class:`TruthRecord` from ``held`` (T, N, :func:`held_by`) and ``covered``
    (T, N): where it is alive and in the radar's coverage."""
    records = []
    for n in range(held.shape[1]):
        seen = np.flatnonzero(covered[:, n])
        ids = held[seen, n]
        holding = ids != NO_TRACK
        first = np.flatnonzero(holding)
        time_to_first = float(t[seen[first[0]]] - t[seen[0]]) if first.size else math.nan
        starts = int(np.count_nonzero(holding[1:] & ~holding[:-1])) + int(holding[:1].sum())
        held_ids = ids[holding]
        records.append(TruthRecord(
            time_to_first,
            float(holding.mean()) if seen.size else math.nan,
            max(starts - 1, 0),
            int(np.count_nonzero(held_ids[1:] != held_ids[:-1])),
            int(seen.size),
        ))  # fmt: skip
    return records


def false_track_ids(held: np.ndarray, track_ids: np.ndarray) -> np.ndarray:
    """The ids of the confirmed tracks (``track_ids`` (T, M), -1 for an empty slot) that were
    paired with no truth at any scan: sorted."""
    confirmed = np.unique(track_ids[track_ids != NO_TRACK])
    paired = np.unique(held[held != NO_TRACK])
    return np.setdiff1d(confirmed, paired)


def false_tracks_per_hour(false_count: int, duration_s: float) -> float:
    """False confirmed tracks per hour of radar time."""
    return false_count * 3600.0 / duration_s if duration_s > 0.0 else math.nan
