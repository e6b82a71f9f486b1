"""A plot file tracked: ``radar-ekf track`` of a picture's unlabelled scans (sensor/plot_files.py)
with one of the config's trackers, in either engine, and, given the picture's truth file, its
tracks scored as ``compare`` scores a run: GOSPA per scan and the per-target figures, from the
same one assignment a scan (evaluation/picture.py).

The tracker is handed the scans and the observer and nothing else: a plot file's ``truth``
column is never read, and the truth file comes in only after the tracks are made."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radar_ekf.errors import InputError
from radar_ekf.evaluation.picture import TruthRecord, false_track_ids, scan_scores, truth_records
from radar_ekf.experiments.picture_compare import engine_tracker, tracker_settings
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.picture import PlotTrackConfig
from radar_ekf.scenario.picture_trackers import TrackerEntry
from radar_ekf.sensor.plot_files import Plots, PlotTruth
from radar_ekf.tracking.logic import CONFIRMED


@dataclass(frozen=True)
class TrackedPlots:
    """One plot file's tracks, scan by scan: (T, K) ids and statuses (-1: an empty slot),
    (T, K, 6) absolute states ``[v, p]`` (p = the tracker's relative position plus the
    observer) and their sigmas (the covariance diagonal's square roots)."""

    config: PlotTrackConfig
    tracker: TrackerEntry
    engine: str
    plots: Plots
    track_id: np.ndarray
    status: np.ndarray
    state: FloatArray
    sigma: FloatArray
    capped: int

    def confirmed_positions(self) -> FloatArray:
        """(T, K, 3) positions of the confirmed tracks, NaN elsewhere."""
        return np.where((self.status == CONFIRMED)[..., None], self.state[..., 3:], np.nan)


@dataclass(frozen=True)
class PlotScore:
    """The tracks against the truth: each scan's ``[gospa, localisation, missed, false]``
    (T, 4), the confirmed track holding each truth (T, n; -1 none), each truth's record, and
    the ids of the confirmed tracks that held no truth."""

    truth: PlotTruth
    table: FloatArray
    held: np.ndarray
    records: list[TruthRecord]
    false_tracks: np.ndarray


def chosen_tracker(config: PlotTrackConfig, name: str | None, source: str) -> TrackerEntry:
    """The tracker ``--tracker`` names, else the config's first that associates (``gnn``);
    the yardstick ``truth`` needs labels a plot file does not give the tracker."""
    if name is not None:
        entry = next((e for e in config.trackers if e.name == name), None)
        if entry is None:
            raise InputError(source, "trackers", f"expected a tracker named {name!r} (--tracker); the config has "
                             f"{', '.join(e.name for e in config.trackers)}")  # fmt: skip
    else:
        entry = next((e for e in config.trackers if e.association != "truth"), None)
        if entry is None:
            raise InputError(source, "trackers", "expected a tracker with association: gnn, jpda or mht; a plot file "
                             "gives the tracker no labels")  # fmt: skip
    if entry.association == "truth":
        i = config.trackers.index(entry)
        raise InputError(source, f"trackers[{i}].association", "expected gnn, jpda or mht: the yardstick is handed "
                         "each target's own detections, and a plot file tells the tracker none")  # fmt: skip
    return entry


def track_plots(config: PlotTrackConfig, plots: Plots, tracker: TrackerEntry, engine: str = "fast") -> TrackedPlots:
    """The plot file's scans tracked by ``tracker`` in ``engine`` (module docstring)."""
    settings = tracker_settings(config.radar, tracker)
    track = engine_tracker(engine, settings.association)
    ids, status, state, sigma, capped, _ = track(plots.t, plots.scans, plots.counts, plots.observer,
                                              settings)  # fmt: skip
    absolute = state.copy()
    absolute[..., 3:] += plots.observer[:, None, :]
    return TrackedPlots(config, tracker, engine, plots, ids, status, absolute, sigma, capped)


def score_plots(tracked: TrackedPlots, truth: PlotTruth) -> PlotScore:
    """The tracks scored against ``truth`` with the config's GOSPA cutoff and order."""
    compare = tracked.config.compare
    ids = np.where(tracked.status == CONFIRMED, tracked.track_id, -1)
    truths = np.where(truth.seen[..., None], truth.position, np.nan)
    table, held = scan_scores(truths, tracked.confirmed_positions(), ids, compare.cutoff_m, compare.order)
    records = truth_records(tracked.plots.t, held, truth.seen)
    return PlotScore(truth, table, held, records, false_track_ids(held, ids))


def track_lives(tracked: TrackedPlots) -> dict[int, tuple[int, int, int]]:
    """Each track's (first scan, scan it was confirmed or -1, last scan), by id."""
    k, slot = np.nonzero(tracked.track_id >= 0)
    ids = tracked.track_id[k, slot]
    order = np.lexsort((k, ids))  # by id, then by scan
    ids, scans = ids[order], k[order]
    confirmed = (tracked.status[k, slot] == CONFIRMED)[order]
    unique, first = np.unique(ids, return_index=True)
    if unique.size == 0:
        return {}
    last = np.r_[first[1:], ids.size] - 1
    never = tracked.track_id.shape[0]
    confirmed_at = np.minimum.reduceat(np.where(confirmed, scans, never), first)
    return {int(i): (int(scans[a]), int(c) if c < never else -1, int(scans[b]))
            for i, a, c, b in zip(unique, first, confirmed_at, last, strict=True)}  # fmt: skip
