"""The fast engine's GNN tracker (or its JPDA) against Stone Soup's on the same scans of
scenarios/crossing.yaml (issue 32's and issue 33's targets: at least 100 times as fast), side by
side in one run.

    pip install -e ".[benchmark]"          # Stone Soup, for this benchmark only
    python benchmarks/stonesoup_gnn.py [--runs 5] [--association jpda]

With ``--association jpda`` ours is crossing.yaml's ``jpda`` tracker and Stone Soup's its
``MultiTargetMixtureTracker`` with ``JPDA`` over a ``PDAHypothesiser`` given our clutter
density, P_D and gate probability, its initiation and deletion as below.

Stone Soup's tracker is its ``MultiTargetTracker`` with ``GNNWith2DAssignment`` over a
``DistanceHypothesiser`` (Mahalanobis distance, the missed distance at our gate's square root),
``MultiMeasurementInitiator`` (three detections to confirm, as 3 of 4 does here) and an
``UpdateTimeStepsDeleter`` of three scans, an extended Kalman filter with a constant-velocity
model of the same sigma_w (Stone Soup's continuous white-noise acceleration) and its
``CartesianToElevationBearingRange`` measurement model with the radar's noise. It is the same
kind of tracker, not the same algorithm (its costs, its initiation and its Q differ from
tracking/'s), so its tracks are scored with the same GOSPA to show that the two do comparable
work; the time is what the comparison is about. Times are wall-clock per run, measured in this
process: ours after the kernel is compiled (its first run left out), Stone Soup's over every run.
"""

from __future__ import annotations

import argparse
import datetime
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.evaluation.picture import scan_scores  # noqa: E402
from radar_ekf.experiments.picture_compare import tracker_settings  # noqa: E402
from radar_ekf.experiments.picture_simulation import checked_truth, simulate_picture  # noqa: E402
from radar_ekf.filters.fast.gnn_tracker import track_picture_fast  # noqa: E402
from radar_ekf.scenario.picture import load_picture  # noqa: E402
from radar_ekf.tracking.logic import CONFIRMED  # noqa: E402

EPOCH = datetime.datetime(2026, 1, 1)


def stone_soup_tracker(settings, scans, association="gnn"):  # type: ignore[no-untyped-def]
    """Stone Soup's GNN (or JPDA) tracker (module docstring) over ``scans``: a list of (time,
    detections)."""
    from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
    from stonesoup.deleter.time import UpdateTimeStepsDeleter
    from stonesoup.hypothesiser.distance import DistanceHypothesiser
    from stonesoup.initiator.simple import MultiMeasurementInitiator
    from stonesoup.measures import Mahalanobis
    from stonesoup.models.transition.linear import CombinedLinearGaussianTransitionModel, ConstantVelocity
    from stonesoup.predictor.kalman import ExtendedKalmanPredictor
    from stonesoup.tracker.simple import MultiTargetTracker
    from stonesoup.types.state import GaussianState
    from stonesoup.updater.kalman import ExtendedKalmanUpdater

    q = settings.sigma_w_mps2**2
    transition = CombinedLinearGaussianTransitionModel([ConstantVelocity(q)] * 3)
    predictor = ExtendedKalmanPredictor(transition)
    updater = ExtendedKalmanUpdater(measurement_model=None)
    hypothesiser = DistanceHypothesiser(predictor, updater, measure=Mahalanobis(),
                                        missed_distance=math.sqrt(settings.gate))  # fmt: skip
    associator = GNNWith2DAssignment(hypothesiser)
    deleter = UpdateTimeStepsDeleter(time_steps_since_update=3)
    speed = settings.max_speed_mps
    prior = GaussianState(np.zeros((6, 1)), np.diag([1.0, speed**2, 1.0, speed**2, 1.0, speed**2]))
    initiator = MultiMeasurementInitiator(prior, deleter=UpdateTimeStepsDeleter(time_steps_since_update=1),
                                          data_associator=GNNWith2DAssignment(hypothesiser), updater=updater,
                                          measurement_model=None, min_points=3)  # fmt: skip
    if association == "jpda":
        from stonesoup.dataassociator.probability import JPDA
        from stonesoup.hypothesiser.probability import PDAHypothesiser
        from stonesoup.tracker.simple import MultiTargetMixtureTracker

        pda = PDAHypothesiser(predictor, updater, clutter_spatial_density=settings.false_alarm_density,
                              prob_detect=settings.p_detect, prob_gate=settings.gate_probability)  # fmt: skip
        return MultiTargetMixtureTracker(initiator=initiator, deleter=deleter, detector=scans,
                                         data_associator=JPDA(pda), updater=updater)  # fmt: skip
    return MultiTargetTracker(initiator=initiator, deleter=deleter, detector=scans, data_associator=associator,
                              updater=updater)  # fmt: skip


def stone_soup_scans(t, scan, count, observer, R):  # type: ignore[no-untyped-def]
    """One run's scans as Stone Soup detections: (elevation, bearing from the x axis, range)."""
    from stonesoup.models.measurement.nonlinear import CartesianToElevationBearingRange
    from stonesoup.types.detection import Detection

    noise = np.diag([R[2, 2], R[1, 1], R[0, 0]])
    out = []
    for k in range(t.size):
        model = CartesianToElevationBearingRange(ndim_state=6, mapping=(0, 2, 4), noise_covar=noise,
                                                 translation_offset=observer[k].reshape(3, 1))  # fmt: skip
        when = EPOCH + datetime.timedelta(seconds=float(t[k]))
        detections = set()
        for r, b, e in scan[k, : int(count[k])]:
            phi = math.atan2(math.cos(b), math.sin(b))  # pi/2 - b, wrapped: Stone Soup's bearing
            detections.add(Detection(np.array([[e], [phi], [r]]), timestamp=when, measurement_model=model))
        out.append((when, detections))
    return out


def stone_soup_positions(tracker, t):  # type: ignore[no-untyped-def]
    """Every confirmed track's position at every scan: (T, K, 3) and ids (T, K)."""
    rows: list[list[tuple[int, np.ndarray]]] = [[] for _ in range(t.size)]
    names: dict[str, int] = {}
    for k, (_, tracks) in enumerate(tracker):
        for track in tracks:
            ident = names.setdefault(track.id, len(names))
            rows[k].append((ident, np.asarray(track.state_vector, dtype=float)[[0, 2, 4], 0]))
    width = max((len(r) for r in rows), default=0)
    positions = np.full((t.size, width, 3), np.nan)
    ids = np.full((t.size, width), -1, dtype=np.int64)
    for k, row in enumerate(rows):
        for slot, (ident, p) in enumerate(row):
            positions[k, slot], ids[k, slot] = p, ident
    return positions, ids


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--association", choices=("gnn", "jpda"), default="gnn")
    args = parser.parse_args()
    picture = load_picture(ROOT / "scenarios" / "crossing.yaml")
    truth = checked_truth(picture, "crossing.yaml")
    entry = next(e for e in picture.trackers if e.name == args.association)
    settings = tracker_settings(picture.radar, entry)
    batch = simulate_picture(picture, truth, range(args.runs + 1))
    truths = np.where(truth.seen[..., None], truth.target_position, np.nan)
    cutoff, order = picture.compare.cutoff_m, picture.compare.order
    ours, theirs, our_gospa, their_gospa = [], [], [], []
    for r in range(args.runs + 1):
        run = (truth.t, batch.scans[r], batch.counts[r], batch.observer_used[r])
        started = time.perf_counter()
        ids, status, state, _, _, _ = track_picture_fast(*run, settings)
        ours.append(time.perf_counter() - started)
        if r == 0:
            continue  # the compile
        positions = np.where((status == CONFIRMED)[..., None], state[..., 3:] + batch.observer_used[r][:, None], np.nan)
        our_gospa.append(scan_scores(truths, positions, ids, cutoff, order)[0][:, 0].mean())
        scans = stone_soup_scans(*run, settings.R)
        started = time.perf_counter()
        positions, ids = stone_soup_positions(stone_soup_tracker(settings, scans, args.association), truth.t)
        theirs.append(time.perf_counter() - started)
        their_gospa.append(scan_scores(truths, positions, ids, cutoff, order)[0][:, 0].mean())
    ours_s, theirs_s = float(np.median(ours[1:])), float(np.median(theirs))
    import stonesoup

    print(f"crossing.yaml, runs 1 to {args.runs}: {truth.t.size} scans of "
          f"{batch.counts[1:].mean():.1f} detections on average")  # fmt: skip
    theirs_name = ("MultiTargetMixtureTracker + JPDA" if args.association == "jpda" else
                   "MultiTargetTracker + GNNWith2DAssignment")  # fmt: skip
    print(f"radar-ekf fast engine ({entry.name}): {ours_s * 1e3:.2f} ms a run (median), mean GOSPA "
          f"{np.mean(our_gospa):.0f} m")  # fmt: skip
    print(f"Stone Soup {stonesoup.__version__} {theirs_name}: {theirs_s * 1e3:.0f} ms a run (median), mean GOSPA "
          f"{np.mean(their_gospa):.0f} m")  # fmt: skip
    print(f"ratio: {theirs_s / ours_s:.0f} times")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
