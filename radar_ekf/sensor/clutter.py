"""False detections (clutter) in a scan: how many, where, and in which arrays.

A scan's false alarms are a Poisson number of points uniform in (range, bearing, elevation)
of density lambda per m x rad x rad (Bar-Shalom, Daum and Huang, "The probabilistic data
association filter", IEEE Control Systems Magazine 29(6), 2009, sec. "Clutter model").

Where. A real radar's false alarms cover its whole coverage: at the densities that matter to a
tracker (a few per gate) that is millions a scan, of which a tracker only ever
looks at the few near its track. So they are simulated in the radar's cells around the target
only: a lattice of cells ``cell_sigmas`` standard deviations of range, bearing and elevation
wide (fixed in measurement space, the same for every run), and the region is the 2 x 2 x 2
block of cells around the lattice node nearest the target's noise-free measurement. The target
then lies at least half a cell inside the region, and the region does not move with every
wobble of the truth: its centre is a lattice node. A gate that reaches past the region's edge
sees clutter on the target's side only, which pulls a PDA estimate back towards the target;
the default cells (40 sigmas of range, 12 of each angle) are wide enough that scenario 2's
held tracks never see that edge (docs/clutter.md, "The simulated region", shows the results
with smaller cells). Ranges below 0 are cut off (the region shrinks, and its count with it).

Arrays, never a Python object per detection: a chunk's clutter is ``(runs, T, M, 3)`` padded
with NaN to ``M``, the largest count of the chunk, and ``count`` (runs, T) says how many of
each scan's rows hold detections, in order of range (so a gate's range window is found by
bisection, filters/fast/association.py). The target's own detection stays in the simulation's ``z``.
"""

from __future__ import annotations

import typing

import numpy as np

from radar_ekf.geometry import FloatArray, wrap_pi
from radar_ekf.scenario.clutter import Clutter
from radar_ekf.scenario.seeds import CLUTTER_STREAM, child_stream


def clutter_regions(h_true: FloatArray, sigmas: FloatArray, side_sigmas: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The low and high corners (..., 3) of each scan's region: the lattice node nearest the
    noise-free measurement ``h_true`` (..., 3) plus or minus one cell (``side_sigmas`` (3,) sigmas)."""
    cell = side_sigmas * sigmas
    node = np.round(h_true / cell) * cell
    low, high = node - cell, node + cell
    low[..., 0] = np.maximum(low[..., 0], 0.0)
    return low, high


def draw_scan_clutter(
    rng: np.random.Generator, h_true: FloatArray, sigmas: FloatArray, clutter: Clutter
) -> tuple[FloatArray, np.ndarray]:
    """One run's false alarms: all its detections (P, 3), scan after scan, and each scan's
    count (T,); none where the run has no truth (NaN ``h_true``: a recorded flight's hole).
    The counts are drawn first, for every scan, then the points in scan order, from ``rng`` alone."""
    density = clutter.density((float(sigmas[0]), float(sigmas[1]), float(sigmas[2])))
    has = np.asarray(np.isfinite(h_true).all(axis=-1))
    low, high = clutter_regions(np.where(has[:, None], h_true, 0.0), sigmas, np.array(clutter.cell_sigmas))
    volume = np.where(has, np.prod(np.maximum(high - low, 0.0), axis=-1), 0.0)
    counts = rng.poisson(density * volume)
    points = low.repeat(counts, axis=0) + rng.random((int(counts.sum()), 3)) * (high - low).repeat(counts, axis=0)
    points[:, 1] = wrap_pi(points[:, 1])
    # each scan's in order of range: the fast engine's gate finds its range window by bisection
    scan = np.repeat(np.arange(counts.size), counts)
    return points[np.lexsort((points[:, 0], scan))], counts


def padded(points: typing.Sequence[FloatArray], counts: np.ndarray) -> FloatArray:
    """Each run's detections (P_n, 3), scan after scan, with their counts (runs, T), as one
    (runs, T, M, 3) array, NaN past each scan's count (M: the largest count)."""
    runs, steps = counts.shape
    out = np.full((runs, steps, int(counts.max(initial=0)), 3), np.nan)
    for n in range(runs):
        scan = np.repeat(np.arange(steps), counts[n])
        first = np.cumsum(counts[n]) - counts[n]
        out[n, scan, np.arange(scan.size) - first[scan]] = points[n]
    return out


def false_alarms(
    seeds: typing.Sequence[np.random.SeedSequence], h_true: FloatArray, sigmas: FloatArray, clutter: Clutter
) -> tuple[FloatArray, np.ndarray]:
    """Every run's false alarms (N, T, M, 3), NaN past each scan's count, and the counts (N, T):
    run ``n``'s from child 5 of its seed around its noise-free measurements ``h_true[n]`` (or
    ``h_true[0]`` for every run, when ``h_true`` is (1, T, 3): the runs share one truth)."""
    if h_true.shape[0] not in (1, len(seeds)):
        raise ValueError(f"h_true has {h_true.shape[0]} runs for {len(seeds)} seeds (expected 1, shared, or one each)")
    shared = h_true.shape[0] == 1
    scans = [draw_scan_clutter(child_stream(seed, CLUTTER_STREAM), h_true[0 if shared else n], sigmas, clutter)
             for n, seed in enumerate(seeds)]  # fmt: skip
    counts = np.stack([count for _, count in scans]) if scans else np.zeros((0, h_true.shape[1]), dtype=np.int64)
    return padded([points for points, _ in scans], counts), counts
