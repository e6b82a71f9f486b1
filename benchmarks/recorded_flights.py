"""The bundled flights as truths: how long reading and smoothing each takes, how far the
smoothed velocity is from what the aircraft reported, and what a run-step costs on a recorded
target against a simulated one of the same length.

    python benchmarks/recorded_flights.py [--smoothing S ...] [--runs N]

1. Per flight and smoothing half-width (default 2, 5, 10 and 20 s): the time to read the file
   and to fit the splines (best of 3, in this process), the RMS of the points' residuals about
   the splines, and the median and 95th percentile of |smoothed - recorded| for the ground
   speed and the vertical rate (each over the points where the file reports them, the whole
   flight). The course is left out: the calibration flights' ``track`` column disagrees with
   their own positions (data/flights/README.md), which the line "raw course against track"
   shows from consecutive raw points, before any smoothing.
2. ``radar-ekf run SCENARIO --runs N`` on the fast engine for scenarios/flight-toulouse.yaml
   and for the same radar and filters on a simulated straight target with the same number of
   scans, as whole processes (median of 3) at N and 3N runs: their ratio, and the marginal cost
   per run-step (the difference over the 2N runs' steps) of each.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from radar_ekf.scenario.schema import Origin  # noqa: E402
from radar_ekf.truth.flight_readers import read_flight  # noqa: E402
from radar_ekf.truth.recorded import enu_from_geodetic, evaluate, stretches  # noqa: E402

FLIGHTS = ("toulouse", "vienna", "belevingsvlucht", "rega_sg")


def best_of(repeat: int, work):  # type: ignore[no-untyped-def]
    times, result = [], None
    for _ in range(repeat):
        started = time.perf_counter()
        result = work()
        times.append(time.perf_counter() - started)
    return min(times), result


def flight_table(smoothing: list[float]) -> None:
    print("| flight | points | half-width (s) | read (s) | smooth (s) | residual RMS (m) | "
          "ground speed |d| median, p95 (m/s) | vertical rate |d| median, p95 (m/s) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for name in FLIGHTS:
        path = ROOT / "data" / "flights" / f"{name}.json.gz"
        read_s, flight = best_of(3, lambda path=path: read_flight(path))
        origin = Origin(lat_deg=float(np.median(flight.lat_deg)), lon_deg=float(np.median(flight.lon_deg)))
        enu = enu_from_geodetic(flight.lat_deg, flight.lon_deg, flight.alt_m, origin)
        for h in smoothing:
            smooth_s, parts = best_of(3, lambda h=h, t=flight.t, enu=enu: stretches(t, enu, 20.0, h))
            inside, position, velocity, _ = evaluate(parts, flight.t)
            position, velocity = position[inside], velocity[inside]  # NaN elsewhere
            residual = np.sqrt(np.mean(np.sum((position - enu[inside]) ** 2, axis=1)))
            speed = np.abs(np.hypot(velocity[:, 0], velocity[:, 1]) - flight.speed_mps[inside])
            climb = np.abs(velocity[:, 2] - flight.vertical_rate_mps[inside])
            print(f"| {name} | {flight.t.size} | {h:g} | {read_s:.2f} | {smooth_s:.2f} | {residual:.1f} | "
                  f"{np.nanmedian(speed):.2f}, {np.nanpercentile(speed, 95):.1f} | "
                  f"{np.nanmedian(climb):.2f}, {np.nanpercentile(climb, 95):.1f} |")  # fmt: skip
        north = np.diff(enu[:, 1])
        east = np.diff(enu[:, 0])
        course = np.degrees(np.arctan2(east, north)) % 360.0
        off = np.abs((course - flight.track_deg[1:] + 180.0) % 360.0 - 180.0)
        moving = flight.speed_mps[1:] > 30.0
        print(f"|   raw course against track | | | | | | share of points off by > 30 deg: "
              f"{np.nanmean(off[moving] > 30.0):.0%} | |")  # fmt: skip


def whole_run(scenario: Path, runs: int) -> float:
    times = []
    for _ in range(3):
        with tempfile.TemporaryDirectory() as out:
            command = [sys.executable, "-m", "radar_ekf", "run", str(scenario), "--runs", str(runs), "--out",
                       str(Path(out) / "r"), "-q"]  # fmt: skip
            started = time.perf_counter()
            subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - started)
    return statistics.median(times)


def run_cost(runs: int) -> None:
    flight = ROOT / "scenarios" / "flight-toulouse.yaml"
    data = yaml.safe_load(flight.read_text(encoding="utf-8"))
    data["target"]["recording"]["file"] = str(ROOT / "data" / "flights" / "toulouse.json.gz")
    with tempfile.TemporaryDirectory() as folder:
        recorded = Path(folder) / "recorded.yaml"
        recorded.write_text(yaml.safe_dump(data), encoding="utf-8")
        simulated = dict(data, name="simulated-straight")
        simulated["target"] = {"initial_range_m": 20_000, "initial_bearing_deg": 150, "initial_elevation_deg": 2,
                               "course_deg": 300, "speed_mps": 60}  # fmt: skip
        simulated["observer"] = {}
        del simulated["radar"]["coverage"]
        straight = Path(folder) / "simulated.yaml"
        straight.write_text(yaml.safe_dump(simulated), encoding="utf-8")
        whole_run(recorded, 10)  # numba's cache filled, the file read once by the OS
        whole_run(straight, 10)
        times = {(kind, n): whole_run(path, n) for n in (runs, 3 * runs)
                 for kind, path in (("recorded", recorded), ("simulated", straight))}  # fmt: skip
    scans = 721  # 3600 s every 5 s, both targets (the recorded one's coverage gaps are scans without detection)
    print(f"\n`run --runs N` (fast engine, whole process, median of 3), N = {runs} and {3 * runs}:")
    marginal = {}
    for kind in ("recorded", "simulated"):
        first, last = times[(kind, runs)], times[(kind, 3 * runs)]
        marginal[kind] = (last - first) / (2 * runs * scans) * 1e6
        print(f"  {kind}: {first:.2f} s and {last:.2f} s; marginal {marginal[kind]:.2f} us per run-step")
    whole = times[("recorded", runs)] / times[("simulated", runs)]
    print(
        f"  ratio recorded / simulated: whole process at N = {runs}: {whole:.2f}; "
        f"marginal: {marginal['recorded'] / marginal['simulated']:.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--smoothing", type=float, nargs="+", default=[2.0, 5.0, 10.0, 20.0])
    parser.add_argument("--runs", type=int, default=1000)
    args = parser.parse_args()
    flight_table(args.smoothing)
    run_cost(args.runs)


if __name__ == "__main__":
    main()
