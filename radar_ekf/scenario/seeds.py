"""A run's seed and its streams. Run ``i`` of a scenario draws from
``SeedSequence(root_seed, spawn_key=(*prefix, i))`` (a sweep's cell index is the prefix), and
each kind of draw from a child of its own, so a run's numbers never depend on how many runs
there are, which others are made with it, or in which order:

=====  =============================================================
child  draws
=====  =============================================================
0      the target's process-noise walk (truth/planned.py)
1      the measurement noise (sensor/measure.py)
2      the missed detections
3      the GPS error of the observer position the filter is given
4      the random fields of a distribution of targets (random_fields.py)
5      the false alarms (sensor/clutter.py, sensor/surveillance.py)
6      a picture's targets: target n's measurement noise and misses from
       children 1 and 2 of child (6, n) (:func:`target_seed`)
=====  =============================================================

Three streams hang off the root seed itself, shared by every run, each with a key no run's
spawn key can take: the scan times' jitter (``SeedSequence([root, JITTER_STREAM])``,
truth/scan_times.py), the draws that check a file's random fields (``CHECK_STREAM``,
random_fields.py) and, apart from any scenario, the clutter bound's scans
(``SeedSequence(IRF_SEED)``, evaluation/clutter_bound.py).
"""

from __future__ import annotations

import numpy as np

PROCESS_NOISE_STREAM = 0
MEASUREMENT_STREAM = 1
MISSED_DETECTION_STREAM = 2
GPS_STREAM = 3
RANDOM_FIELDS_STREAM = 4
CLUTTER_STREAM = 5
TARGETS_STREAM = 6


def run_seed(root_seed: int, run_index: int, prefix: tuple[int, ...] = ()) -> np.random.SeedSequence:
    """The seed of Monte Carlo run ``run_index``: ``SeedSequence(root).spawn(N)[run_index]``
    for any ``N > run_index``, made directly so it does not depend on ``N``. A sweep passes its
    cell index as ``prefix``, so each cell has streams of its own: ``spawn_key = (cell, run)``."""
    return np.random.SeedSequence(entropy=root_seed, spawn_key=(*prefix, run_index))


def child_stream(seed: np.random.SeedSequence, index: int) -> np.random.Generator:
    """Generator of child ``index`` of ``seed``, the same as ``seed.spawn(n)[index]`` for any n."""
    return np.random.default_rng(np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, index)))


def target_seed(seed: np.random.SeedSequence, stream: int, target: int) -> np.random.SeedSequence:
    """The seed of target ``target``'s own streams in run ``seed`` of a picture of many targets:
    ``spawn_key = (*run's key, stream, target)``, so one target's draws never depend on another's."""
    return np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, stream, target))
