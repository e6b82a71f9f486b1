"""One filter over a batch of runs, on the engine it runs on: the fast engine's batch kernels,
or the filterpy reference run by run (here, on a process pool or on Dask). The Monte Carlo of
``run --runs``, ``compare`` and the sweep cells all filter through :func:`run_filter`."""

from __future__ import annotations

import time
import typing
from concurrent.futures import Executor

import numpy as np

from radar_ekf.evaluation.metrics import nees
from radar_ekf.experiments.executors import result_of
from radar_ekf.experiments.filter_choice import ResolvedFilter, engine_for
from radar_ekf.experiments.simulation import BatchSimulation
from radar_ekf.experiments.single import ADAPTIVE, FIXED, detector_settings, filter_setups
from radar_ekf.filters.base import BatchTrack, FilterSetup, FilterTrack
from radar_ekf.geometry import FloatArray
from radar_ekf.scenario.schema import Scenario


def scenario_filter(scenario: Scenario, name: str) -> ResolvedFilter:
    """``adaptive_q`` or ``fixed_q``, the EKF of ``radar-ekf run``: the scenario's own sigma_w
    and detector, its Q raised on a detection or never."""
    adapt = name == ADAPTIVE
    if name not in (ADAPTIVE, FIXED):
        raise ValueError(f"unknown filter {name!r}")
    policy = "chi2_window" if adapt else "fixed"
    return ResolvedFilter(name, "ekf", policy, scenario.filter.sigma_w_mps2, detector_settings(scenario, adapt))


def reference_tracks(
    resolved: ResolvedFilter, t: FloatArray, z: FloatArray, observer: FloatArray, setups: list[FilterSetup],
    clutter: FloatArray | None = None, clutter_count: np.ndarray | None = None,
) -> tuple[list[FilterTrack], float]:  # fmt: skip
    """Runs ``z`` (n, T, 3) of one filter on the filterpy reference engine, one after the
    other (with their false alarms ``clutter`` (n, T, M, 3), ``clutter_count`` (n, T), read by
    a filter that associates); returns the tracks and the CPU seconds this process spent (a
    worker's unit of work)."""
    started = time.process_time()

    def scans(i: int) -> dict[str, typing.Any]:
        """Run i's false alarms, for a filter that associates."""
        if clutter is None or clutter_count is None:
            return {}
        return {"clutter": clutter[i], "clutter_count": clutter_count[i]}

    if resolved.kind == "plugin":
        from radar_ekf.experiments.plugins import load_factory
        from radar_ekf.filters.plugin import run_plugin_filter

        assert resolved.plugin is not None or resolved.factory is not None
        factory = resolved.factory if resolved.factory is not None else load_factory(str(resolved.plugin))
        params = dict(resolved.params)
        tracks = [
            run_plugin_filter(t, z[i], observer[i], s, factory, resolved.name, params, **scans(i))
            for i, s in enumerate(setups)
        ]
    elif resolved.kind == "ukf":
        from radar_ekf.filters.reference.ukf import SigmaPointParameters, run_filterpy_ukf

        assert resolved.sigma_points is not None
        points = SigmaPointParameters(*resolved.sigma_points)
        tracks = [run_filterpy_ukf(t, z[i], observer[i], s, points=points) for i, s in enumerate(setups)]
    elif resolved.imm is not None:
        from radar_ekf.filters.reference.imm import run_filterpy_imm

        imm = resolved.imm
        tracks = [run_filterpy_imm(t, z[i], observer[i], s, imm, **scans(i)) for i, s in enumerate(setups)]
    else:
        from radar_ekf.filters.reference.ekf import run_filterpy_ekf

        tracks = [run_filterpy_ekf(t, z[i], observer[i], s, **scans(i)) for i, s in enumerate(setups)]
    return tracks, time.process_time() - started


def run_engine(
    resolved: ResolvedFilter,
    batch: BatchSimulation,
    setups: list[FilterSetup],
    engine: str,
    executor: Executor | None = None,
    workers: int = 1,
    cluster: str | None = None,
) -> tuple[BatchTrack, float]:
    """The batch track and the CPU seconds of filtering it. With an ``executor``, the reference
    engine's runs are shared out in ``workers`` contiguous chunks (executors.py: a process pool
    or Dask): each run is filtered alone, so the result does not depend on where it ran."""
    t, z, obs, truth = batch.t, batch.z, batch.observer_used, batch.filter_truth
    if engine == "fast":
        started = time.process_time()  # counts every numba thread of this process
        # numba is imported only when the fast engine is used, and each kernel only when it runs
        if resolved.imm is not None:
            from radar_ekf.filters.fast.imm import run_fast_imm

            track = run_fast_imm(
                t, z, obs, truth, setups, resolved.imm, clutter=batch.clutter, clutter_count=batch.clutter_count
            )
        elif resolved.kind == "ukf":
            from radar_ekf.filters.fast.ukf import run_fast_ukf

            assert resolved.sigma_points is not None
            track = run_fast_ukf(t, z, obs, truth, setups, resolved.sigma_points)
        else:
            from radar_ekf.filters.fast.ekf import run_fast_ekf

            track = run_fast_ekf(t, z, obs, truth, setups, clutter=batch.clutter, clutter_count=batch.clutter_count)
        return track, time.process_time() - started
    if engine != "filterpy":
        raise ValueError(f"unknown engine {engine!r}")
    runs = len(setups)
    if executor is None or runs < 2:
        tracks, cpu = reference_tracks(resolved, t, z, obs, setups, batch.clutter, batch.clutter_count)
    else:
        parts_of = max(1, min(workers, runs))
        chunks = [c for c in np.array_split(np.arange(runs), parts_of) if c.size]
        scans = (batch.clutter, batch.clutter_count)
        futures = [
            executor.submit(reference_tracks, resolved, t, z[c], obs[c], [setups[i] for i in c],
                            *(None if a is None else a[c] for a in scans))
            for c in chunks
        ]  # fmt: skip
        parts = [result_of(f, cluster) for f in futures]
        tracks = [tr for part, _ in parts for tr in part]
        cpu = sum(seconds for _, seconds in parts)
    return BatchTrack.stack(tracks, [nees(tr.x - truth[i], tr.P) for i, tr in enumerate(tracks)]), cpu


def run_filter(
    scenario: Scenario,
    batch: BatchSimulation,
    resolved: ResolvedFilter,
    engine: str = "fast",
    executor: Executor | None = None,
    workers: int = 1,
    cluster: str | None = None,
    warm_up: bool = True,
) -> tuple[list[FilterSetup], BatchTrack, float]:
    """One resolved filter over every run of ``batch``; returns the setups, the track and the
    CPU seconds the filtering took (all threads and worker processes; the fast engine's
    compilation excluded by a warm-up run, unless ``warm_up`` is False: the kernel is known to be
    loaded). ``executor``/``workers``: where and in how many parts the reference engine's runs go."""
    setups = filter_setups(
        scenario, batch.t, batch.z, batch.observer_used, resolved.detector.adapt,
        detector=resolved.detector, sigma_w=resolved.sigma_w, turn=resolved.turn, association=resolved.association,
        max_speed=resolved.max_speed, restart_after=resolved.restart_after, max_climb_rate=resolved.max_climb_rate,
    )  # fmt: skip
    engine = engine_for(resolved, engine)
    if engine == "fast" and warm_up:
        run_engine(resolved, batch.select([0]), setups[:1], engine)  # compile or load the cache first
    track, cpu = run_engine(resolved, batch, setups, engine, executor, workers, cluster)
    return setups, track, cpu
