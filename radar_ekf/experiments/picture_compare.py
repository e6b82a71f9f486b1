"""The trackers of a picture on the same seeded runs, scored as a picture: GOSPA and its parts
per scan (evaluation/gospa.py), and per target the time to its first confirmed track,
completeness, breaks and swaps, with the false confirmed tracks (evaluation/picture.py), and
its position and velocity RMSE over the scans a confirmed track holds it, beside its own bound
there (experiments/picture_bounds.py).

Runs go ``chunk_runs`` at a time: each chunk is simulated once (experiments/picture_simulation.py)
and every tracker tracks the same scans; what survives a chunk is per-scan sums over runs (in
run order) and a few numbers a run and target, never the runs' scans or tracks (but run 0's,
kept for the map). The trackers:

- ``gnn``, ``jpda``: global nearest neighbour or JPDA on the scans without their labels
  (filters/*/gnn_tracker.py, in the engine asked for);
- ``mht``: the track-oriented MHT (filters/mht_tracker.py over the engine's leaf steps,
  filters/*/mht_leaves.py);
- ``truth``: the yardstick, the same tracker handed each target's own detections alone (no
  false alarm, no other target): the difference is what association itself costs."""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass, field

import numpy as np

from radar_ekf.evaluation.picture import false_track_ids, scan_scores, truth_records
from radar_ekf.experiments.filter_choice import imm_settings, turn_model
from radar_ekf.experiments.picture_bounds import target_bounds
from radar_ekf.experiments.picture_simulation import PictureBatch, PictureTruth, simulate_picture
from radar_ekf.filters.detector import DetectorSettings
from radar_ekf.filters.gnn_settings import GNN, JPDA, MHT, GnnTracker, Tracks
from radar_ekf.filters.mht_tracker import LeafSteps
from radar_ekf.filters.models import measurement_noise
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.picture import PictureScenario
from radar_ekf.scenario.picture_trackers import PictureRadar, TrackerEntry, false_alarm_density
from radar_ekf.stats import chi2_quantile
from radar_ekf.tracking.logic import CONFIRMED, HistoryLogic, ScoreLogic

MAX_CHUNK_RUNS = 50
CHUNK_BYTES = 100e6  # what a chunk's scans may hold, as a single target's Monte Carlo (about 100 MB)
BYTES_PER_DETECTION = 4 * 8  # range, bearing, elevation and the label
MAX_P_DETECT = 1.0 - 1e-6  # a miss's cost is -ln(1 - P_D): finite even where the radar never misses
TRACK_ID_STRIDE = 1_000_000  # the yardstick's track ids: target n's tracks from n * stride
Progress = typing.Callable[[int, int], None]


def tracker_settings(radar: PictureRadar, entry: TrackerEntry) -> GnnTracker:
    """What the tracker is given: its entry's filter, gate and logic, and the radar's noise,
    detection probability and false-alarm density over its surveillance region."""
    density = false_alarm_density(radar)
    R = measurement_noise(radar.sigma_range_m, math.radians(radar.sigma_bearing_deg),
                          math.radians(radar.sigma_elevation_deg))  # fmt: skip
    p_detect = min(radar.p_detect, MAX_P_DETECT)
    logic: HistoryLogic | ScoreLogic = HistoryLogic(entry.confirm.hits, entry.confirm.scans, entry.delete_misses)
    if entry.logic == "score":
        score = entry.score
        logic = ScoreLogic(p_detect, density, score.new_target_density, score.false_confirmation,
                           score.true_deletion, score.score_drop)  # fmt: skip
    delete_sigma = math.inf if entry.delete_sigma_m is None else entry.delete_sigma_m
    detector = None
    if entry.q_policy == "chi2_window":
        detector = DetectorSettings.sliding(entry.window, entry.alpha, entry.q_factor, adapt=True)
    elif entry.q_policy == "fading_memory":
        detector = DetectorSettings.fading(entry.rho, entry.alpha, entry.q_factor, adapt=True)
    imm = None if entry.imm is None else imm_settings(entry.imm.models, entry.imm.transition,
                                                      entry.imm.initial_probabilities, bounded=False)  # fmt: skip
    association = {"jpda": JPDA, "mht": MHT}.get(entry.association, GNN)
    mht = entry.mht
    turn = turn_model(entry, entry.motion, bounded=False)
    return GnnTracker(entry.sigma_w_mps2, R, chi2_quantile(entry.gate_probability, 3), p_detect, density, logic,
                      entry.max_speed_mps, entry.max_tracks, delete_sigma, detector, turn,
                      imm, association, entry.gate_probability, entry.hit_threshold, entry.max_joint_events,
                      k_best_events=entry.k_best_events, n_scan=mht.n_scan, max_branches=mht.max_branches,
                      k_best=mht.k_best, max_search_nodes=mht.max_search_nodes,
                      death_probability=mht.death_probability)  # fmt: skip


@dataclass
class TrackerSummary:
    """One tracker's figures over the runs (module docstring)."""

    name: str
    association: str
    steps: int
    targets: int
    gospa_sum: FloatArray = field(init=False)  # (T, 4): gospa, localisation, missed, false, summed over runs
    gospa_squares: FloatArray = field(init=False)  # (T,): gospa^2 summed
    confirmed_sum: FloatArray = field(init=False)  # (T,): confirmed tracks
    time_to_first: list[FloatArray] = field(default_factory=list)  # a (targets,) row a run
    completeness: list[FloatArray] = field(default_factory=list)
    breaks: list[np.ndarray] = field(default_factory=list)
    swaps: list[np.ndarray] = field(default_factory=list)
    false_tracks: int = 0
    capped: int = 0
    approximated: int = 0  # JPDA's track-scans whose cluster passed its cap (its most probable event alone)
    runs: int = 0
    first_run: tuple[np.ndarray, np.ndarray, FloatArray] | None = None  # run 0's ids, statuses, positions
    held_scans: np.ndarray = field(init=False)  # (T, targets): the runs whose confirmed track holds it, scan by scan
    position_squares: FloatArray = field(init=False)  # (targets,): squared errors summed where held and bounded
    velocity_squares: FloatArray = field(init=False)
    position_bound_squares: FloatArray = field(init=False)  # (targets,): the bound's squares over the same scans
    velocity_bound_squares: FloatArray = field(init=False)
    seen_sum: FloatArray = field(init=False)  # (T,): the targets in coverage, summed over runs

    def __post_init__(self) -> None:
        self.gospa_sum = np.zeros((self.steps, 4))
        self.gospa_squares = np.zeros(self.steps)
        self.confirmed_sum = np.zeros(self.steps)
        self.held_scans = np.zeros((self.steps, self.targets), dtype=np.int64)
        self.position_squares = np.zeros(self.targets)
        self.velocity_squares = np.zeros(self.targets)
        self.position_bound_squares = np.zeros(self.targets)
        self.velocity_bound_squares = np.zeros(self.targets)
        self.seen_sum = np.zeros(self.steps)


@dataclass(frozen=True)
class PictureComparison:
    picture: PictureScenario
    truth: PictureTruth  # run 0's (the map's; the scan times every run shares)
    runs: int
    engine: str
    trackers: dict[str, TrackerSummary]
    seconds: dict[str, float]


Tracker = typing.Callable[[FloatArray, FloatArray, np.ndarray, FloatArray, GnnTracker], Tracks]


def leaf_steps(engine: str, settings: GnnTracker) -> LeafSteps:
    """The engine's filter steps of the MHT's leaves: an EKF per hypothesis, or an IMM."""
    if engine == "fast":
        from radar_ekf.filters.fast.mht_leaves import FastImmLeaves, FastLeaves

        if settings.imm is not None:
            return FastImmLeaves(settings.imm, settings.R)
        return FastLeaves(settings.sigma_w_mps2, settings.R, settings.turn)
    from radar_ekf.filters.reference.mht_leaves import ReferenceImmLeaves, ReferenceLeaves

    if settings.imm is not None:
        return ReferenceImmLeaves(settings.imm, settings.R)
    return ReferenceLeaves(settings.sigma_w_mps2, settings.R, settings.turn)


def engine_tracker(engine: str, association: str = GNN) -> Tracker:
    """The engine's tracker of one run: (ids, statuses, states, sigmas, capped, JPDA's or the
    MHT's approximated) as the fast one returns them."""
    if association == MHT:
        from radar_ekf.filters.mht_tracker import track_picture_mht

        def mht(t: FloatArray, scans: FloatArray, counts: np.ndarray, observer: FloatArray,
                settings: GnnTracker) -> Tracks:  # fmt: skip
            return track_picture_mht(t, scans, counts, observer, settings, leaf_steps(engine, settings))

        return mht
    if engine == "fast":
        from radar_ekf.filters.fast.gnn_tracker import track_picture_fast

        return track_picture_fast
    from radar_ekf.filters.reference.gnn_tracker import track_picture

    def reference(t: FloatArray, scans: FloatArray, counts: np.ndarray, observer: FloatArray,
                  settings: GnnTracker) -> Tracks:  # fmt: skip
        tracks = track_picture(t, scans, counts, observer, settings)
        return tracks.track_id, tracks.status, tracks.state, tracks.sigma, tracks.capped, tracks.approximated

    return reference


def own_scans(batch: PictureBatch, r: int, n: int) -> tuple[FloatArray, np.ndarray]:
    """Target n's detections of run r alone, as scans (T, 1, 3) and counts."""
    mine = batch.labels[r] == n
    counts = mine.sum(axis=1).astype(np.int64)
    scans = np.full((mine.shape[0], 1, 3), np.nan)
    for k in np.flatnonzero(counts):
        scans[k, 0] = batch.scans[r, k][mine[k]][0]
    return scans, counts


def _run_tracks(entry: TrackerEntry, track: Tracker, batch: PictureBatch, r: int,
                settings: GnnTracker) -> tuple[np.ndarray, np.ndarray, FloatArray, int, int]:  # fmt: skip
    """One run's tracks: ids (T, K), statuses and absolute states ``[v, p]`` (T, K, 6), and
    the two counts (pairs capped, JPDA's track-scans past its cap)."""
    t, observer = batch.truth.t, batch.observer_used[r]
    if entry.association != "truth":
        parts = [track(t, batch.scans[r], batch.counts[r], observer, settings)]
    else:
        parts = []
        for n in range(batch.truth.alive.shape[1]):
            ids, status, state, sigma, capped, approximated = track(t, *own_scans(batch, r, n), observer, settings)
            parts.append((np.where(ids >= 0, ids + n * TRACK_ID_STRIDE, ids), status, state, sigma, capped,
                          approximated))  # fmt: skip
    ids = np.concatenate([p[0] for p in parts], axis=1)
    status = np.concatenate([p[1] for p in parts], axis=1)
    states = np.concatenate([p[2] for p in parts], axis=1)
    states[..., 3:] += observer[:, None, :]
    return ids, status, states, sum(p[4] for p in parts), sum(p[5] for p in parts)


def score_run(summary: TrackerSummary, truth: PictureTruth, ids: np.ndarray, status: np.ndarray, states: FloatArray,
              cutoff: float, order: float, bounds: tuple[FloatArray, FloatArray]) -> None:  # fmt: skip
    """One run's figures added to ``summary``; ``states`` (T, K, 6) absolute ``[v, p]``,
    ``bounds`` the run's position and velocity bounds (T, targets; NaN: none)."""
    confirmed = status == CONFIRMED
    held_positions = np.where(confirmed[..., None], states[..., 3:], np.nan)
    held_ids = np.where(confirmed, ids, -1)
    truths = np.where(truth.seen[..., None], truth.target_position, np.nan)
    table, held = scan_scores(truths, held_positions, held_ids, cutoff, order)
    summary.gospa_sum += table
    summary.gospa_squares += table[:, 0] ** 2
    summary.confirmed_sum += confirmed.sum(axis=1)
    records = truth_records(truth.t, held, truth.seen)
    summary.time_to_first.append(np.array([r.time_to_first_track_s for r in records]))
    summary.completeness.append(np.array([r.completeness for r in records]))
    summary.breaks.append(np.array([r.breaks for r in records]))
    summary.swaps.append(np.array([r.swaps for r in records]))
    summary.false_tracks += int(false_track_ids(held, held_ids).size)
    summary.seen_sum += truth.seen.sum(axis=1)
    summary.runs += 1
    if ids.shape[1] == 0:
        return
    holding = (held_ids[:, None, :] == held[:, :, None]) & (held[:, :, None] != -1)  # (T, targets, K)
    where = holding.any(axis=-1) & np.isfinite(bounds[0])
    estimate = states[np.arange(ids.shape[0])[:, None], holding.argmax(axis=-1)]  # (T, targets, 6)
    position_error = np.sum((estimate[..., 3:] - truth.target_position) ** 2, axis=-1)
    velocity_error = np.sum((estimate[..., :3] - truth.target_velocity) ** 2, axis=-1)
    summary.position_squares += np.where(where, position_error, 0.0).sum(axis=0)
    summary.velocity_squares += np.where(where, velocity_error, 0.0).sum(axis=0)
    summary.position_bound_squares += np.where(where, bounds[0] ** 2, 0.0).sum(axis=0)
    summary.velocity_bound_squares += np.where(where, bounds[1] ** 2, 0.0).sum(axis=0)
    summary.held_scans += where


def default_chunk_runs(picture: PictureScenario, truth: PictureTruth) -> int:
    """Runs a chunk holds: as many as fit their padded scans in :data:`CHUNK_BYTES` (the widest
    scan taken as the targets plus four times the mean false alarms), at most
    :data:`MAX_CHUNK_RUNS`."""
    clutter = picture.radar.clutter
    widest = len(picture.targets) + 4.0 * (clutter.per_scan if clutter is not None else 0.0) + 1.0
    per_run = truth.t.size * widest * BYTES_PER_DETECTION
    return max(1, min(MAX_CHUNK_RUNS, int(CHUNK_BYTES // per_run)))


def run_picture_compare(
    picture: PictureScenario, truth: PictureTruth, runs: int | None = None, engine: str = "fast",
    chunk_runs: int | None = None, progress: Progress | None = None,
) -> PictureComparison:  # fmt: skip
    """Every tracker of the picture on its first ``runs`` runs (default ``compare.runs``)."""
    import time

    total = runs if runs is not None else picture.compare.runs
    chunk = chunk_runs or default_chunk_runs(picture, truth)
    settings = {e.name: tracker_settings(picture.radar, e) for e in picture.trackers}
    summaries = {e.name: TrackerSummary(e.name, e.association, truth.t.size, truth.alive.shape[1])
                 for e in picture.trackers}  # fmt: skip
    fixed_bounds = {} if picture.random_fields else run_bounds(picture, truth, settings)
    seconds = dict.fromkeys(summaries, 0.0)
    first_truth = truth
    trackers = {e.name: engine_tracker(engine, settings[e.name].association) for e in picture.trackers}
    for start in range(0, total, chunk):
        batch = simulate_picture(picture, truth, range(start, min(start + chunk, total)))
        bounds = [fixed_bounds or run_bounds(picture, batch.run_truth(r), settings) for r in range(len(batch.seeds))]
        if start == 0 and batch.seeds:
            first_truth = batch.run_truth(0)
        for entry in picture.trackers:
            summary = summaries[entry.name]
            for r in range(len(batch.seeds)):
                began = time.process_time()
                ids, status, states, capped, approximated = _run_tracks(entry, trackers[entry.name], batch, r,
                                                                          settings[entry.name])  # fmt: skip
                seconds[entry.name] += time.process_time() - began
                summary.capped += capped
                summary.approximated += approximated
                if start == 0 and r == 0:
                    summary.first_run = (ids, status, states[..., 3:])
                score_run(summary, batch.run_truth(r), ids, status, states, picture.compare.cutoff_m,
                          picture.compare.order, bounds[r][entry.name])  # fmt: skip
        if progress is not None:
            progress(min(start + chunk, total), total)
    return PictureComparison(picture, first_truth, total, engine, summaries, seconds)


def run_bounds(picture: PictureScenario, truth: PictureTruth,
               settings: dict[str, GnnTracker]) -> dict[str, tuple[FloatArray, FloatArray]]:  # fmt: skip
    """Each tracker's position and velocity bounds (T, targets) along ``truth``: one recursion
    per gate probability, which with the radar is all a bound reads of a tracker."""
    made: dict[float, tuple[FloatArray, FloatArray]] = {}
    out = {}
    for entry in picture.trackers:
        if entry.gate_probability not in made:
            made[entry.gate_probability] = target_bounds(truth, settings[entry.name], entry.gate_probability)
        out[entry.name] = made[entry.gate_probability]
    return out
