"""The batch kernels' common inputs, built once per batch from the Python-side setups:
contiguous float64 arrays of the initial states, covariances, noise levels and detector
settings that the compiled EKF, IMM and UKF kernels read; and the threads that run them."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numba
import numpy as np

from radar_ekf.filters.base import (
    AssociationSettings,
    FilterSetup,
    ImmSettings,
    TurnModel,
)
from radar_ekf.filters.models import DIM_Z
from radar_ekf.geometry import FloatArray

StartMap = Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]


def kernel_inputs(
    t: FloatArray,
    z: FloatArray,
    observer: FloatArray,
    truth: FloatArray,
    setups: list[FilterSetup],
    sigma_rows: FloatArray | None,
    start_map: StartMap | None = None,
) -> tuple[Any, ...]:
    """The arguments both batch kernels start with, contiguous float64: t, z, observer (N or 1
    runs), truth, start samples, x0, P0, R, per-row sigmas (N or 1 runs; NaN = R's), observer sigma.
    ``start_map`` turns each setup's (x0, P0) into the kernel's (the CT model's seven states)."""
    first = setups[0]
    starts = [(s.x0, s.P0) if start_map is None else start_map(s.x0, s.P0) for s in setups]
    observer_runs = observer if observer.ndim == 3 else observer[None]
    rows = (
        np.full((1, 1, DIM_Z), np.nan)
        if sigma_rows is None
        else (sigma_rows if sigma_rows.ndim == 3 else sigma_rows[None])
    )
    return (
        np.ascontiguousarray(t, dtype=np.float64),
        np.ascontiguousarray(z, dtype=np.float64),
        np.ascontiguousarray(observer_runs, dtype=np.float64),
        np.ascontiguousarray(truth, dtype=np.float64),
        np.array([s.start_index for s in setups], dtype=np.int64),
        np.ascontiguousarray(np.stack([start[0] for start in starts]), dtype=np.float64),
        np.ascontiguousarray(np.stack([start[1] for start in starts]), dtype=np.float64),
        np.ascontiguousarray(first.R, dtype=np.float64),
        np.ascontiguousarray(rows, dtype=np.float64),
        float(first.observer_sigma),
    )


def association_inputs(
    association: AssociationSettings | None, steps: int, clutter: FloatArray | None, clutter_count: np.ndarray | None
) -> tuple[FloatArray, np.ndarray, FloatArray]:
    """The kernels' clutter (N, T, M, 3), counts (N, T) and association settings
    ``[method, gamma, P_G, P_D, lambda]`` (method 0: none; the clutter then (1, 1, 0, 3), unread)."""
    if association is None or clutter is None or clutter_count is None:
        scans, counts = np.zeros((1, steps, 0, 3)), np.zeros((1, steps), dtype=np.int64)
    else:
        scans = np.ascontiguousarray(clutter, dtype=np.float64)
        counts = np.ascontiguousarray(clutter_count, dtype=np.int64)
    if association is None:
        return scans, counts, np.zeros(5)
    settings = np.array([association.method, association.gate_threshold, association.gate_probability,
                         association.p_detect, association.clutter_density], dtype=np.float64)  # fmt: skip
    return scans, counts, settings


def size_marker(n_x: int) -> tuple[int, ...]:
    """A tuple of ``n_x`` zeros, passed to a kernel so that the state size is part of the
    argument *types* (numba types a tuple with its length): the kernel is compiled once per
    size, with the loops over the state unrolled for that size. The size read from the arrays
    instead costs about 40 % of the EKF kernel's speed (measured: 0.26 -> 0.37 us per
    run-step); ``numba.literally`` would retype the kernel at every call."""
    return (0,) * n_x


def run_in_threads(kernel: Callable[..., None], runs: int, *args: Any) -> None:
    """``kernel(*args, first, last)`` over runs ``0..runs-1`` in contiguous slices, one per numba
    thread (``numba.get_num_threads()``: the cores, or 1 on a Dask worker), on Python threads:
    the kernels are compiled ``nogil``, so the slices run side by side. Runs are independent and
    each writes only its own rows, so how they are split changes no number.

    Why not numba's own ``parallel=True``/``prange``: its parallel-loop passes cost about a
    quarter of the kernels' compile time (measured: EKF 10.6 -> 7.9 s, IMM 17 -> 9 s on an
    empty cache with this split), for the same speed on independent runs."""
    threads = max(1, min(numba.get_num_threads(), runs))
    if threads == 1:
        kernel(*args, 0, runs)
        return
    bounds = np.linspace(0, runs, threads + 1).round().astype(np.int64)
    with ThreadPoolExecutor(threads) as pool:
        parts = [pool.submit(kernel, *args, int(a), int(b)) for a, b in itertools.pairwise(bounds)]
        for part in parts:
            part.result()


def imm_arrays(imm: ImmSettings | None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """An IMM per track as track_run reads it: (M, 4) each model's sigma_w, CT flag, turn-rate
    noise and prior omega variance, the (M, M) transition and the (M,) initial probabilities;
    M = 0 without one."""
    if imm is None:
        return np.zeros((0, 4)), np.zeros((0, 0)), np.zeros(0)
    rows = []
    for j, sigma in enumerate(imm.sigma_w):
        turn = imm.turn(j)
        rows.append((sigma, 0.0, 0.0, 0.0) if turn is None else
                    (sigma, 1.0, turn.turn_rate_noise, turn.initial_turn_rate_sigma**2))  # fmt: skip
    return (np.array(rows, dtype=float), np.asarray(imm.transition, dtype=float),
            np.asarray(imm.initial_probability, dtype=float))  # fmt: skip


def motion_inputs(turn: TurnModel | None, setup: FilterSetup) -> FloatArray:
    """The kernel's ``motion`` row: [sigma_omega, tau, max |omega|, max |v|, fixed omega, restart
    after (s), omega's prior variance, max |vz|]; a CV model's turn entries are unused (0, inf,
    inf, 0) and its omega is held at 0; a CT model that estimates omega has NaN for the fixed one."""
    speed, restart, climb = setup.max_speed, setup.restart_after, setup.max_climb_rate
    if turn is None:
        return np.array([0.0, np.inf, np.inf, speed, 0.0, restart, 0.0, climb], dtype=np.float64)
    if turn.fixed_rate is not None:  # omega held at its rate, as the reference's 6 states: no noise, relaxation, bound
        return np.array([0.0, np.inf, np.inf, speed, turn.fixed_rate, restart, 0.0, climb], dtype=np.float64)
    return np.array([turn.turn_rate_noise, turn.time_constant, turn.max_turn_rate, speed, np.nan, restart,
                     turn.initial_turn_rate_sigma**2, climb], dtype=np.float64)  # fmt: skip
