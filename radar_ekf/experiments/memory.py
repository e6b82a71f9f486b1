"""Memory known before it is spent: what a scenario's largest allocation will take (a Monte
Carlo chunk, padded with its clutter; the clutter bound's scan scores), checked against what
this process can still be given (the machine's available memory, the address-space limit, a
cgroup's limit) when the file is validated, so that a valid-looking file never reaches an
out-of-memory. A setting past it is an :class:`~radar_ekf.errors.InputError` naming the field
to lower and the most it can be here.

The sizes are measured, not derived: ``BYTES_PER_RUN_STEP`` (monte_carlo.py) for a run and
sample while a chunk is evaluated; 48 bytes a false alarm (its three float64 in the padded
array and in the unpadded draw kept beside it, clutter.py); ``BYTES_PER_SCORE_POINT``
for each false alarm the bound's estimator holds (clutter_bound.scan_scores: 101 bytes a
point measured with 400 000 scans of 5 false alarms each, by peak RSS); ``BYTES_PER_KEPT_RUN_STEP``
for a tuning run kept for every trial (115 bytes a run-scan of s2-compare, by peak RSS)."""

from __future__ import annotations

import math
import resource
from pathlib import Path

from radar_ekf.experiments.monte_carlo import BYTES_PER_RUN_STEP
from radar_ekf.scenario.picture import PictureScenario
from radar_ekf.scenario.schema import Scenario, radar_sigmas

BYTES_PER_SCORE_POINT = 110  # clutter_bound.scan_scores, per false alarm in the bound's gate (measured: 101)
BYTES_PER_DETECTION = 48  # a false alarm: 3 float64 padded, and 3 unpadded beside them while a chunk is drawn
BYTES_PER_KEPT_RUN_STEP = 128  # a tuning run kept for every trial (TuningRuns): 115 measured by peak RSS
USABLE_SHARE = 0.6  # of what is free: the rest is for the interpreter, the kernels and the second filter
GIB = float(1 << 30)


def _meminfo_available() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _address_space_left() -> int | None:
    """The soft RLIMIT_AS (``ulimit -v``) less what this process has mapped already."""
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return None
    mapped = 0
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                mapped = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return max(soft - mapped, 0)


def _cgroup_left() -> int | None:
    """What this process's cgroup still allows: v2's memory.max, or v1's memory controller's
    limit_in_bytes (v1 writes a huge number for no limit), at the path /proc/self/cgroup names."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        number, controllers, path = [*line.split(":", 2), "", ""][:3]
        if number == "0" and controllers == "":
            folder, limit_file, used_file = Path("/sys/fs/cgroup") / path.lstrip("/"), "memory.max", "memory.current"
        elif "memory" in controllers.split(","):
            folder = Path("/sys/fs/cgroup/memory") / path.lstrip("/")
            limit_file, used_file = "memory.limit_in_bytes", "memory.usage_in_bytes"
        else:
            continue
        try:
            limit = (folder / limit_file).read_text().strip()
            if limit != "max" and int(limit) < 1 << 60:
                return max(int(limit) - int((folder / used_file).read_text().strip()), 0)
        except (OSError, ValueError):
            continue
    return None


def memory_available() -> tuple[float, str]:
    """Bytes this process can still be given, and what bounds them (for the message)."""
    found = [(_meminfo_available(), "the machine's available memory"),
             (_address_space_left(), "the address-space limit (ulimit -v) less what is mapped"),
             (_cgroup_left(), "the cgroup's memory limit")]  # fmt: skip
    known = [(float(n), what) for n, what in found if n is not None]
    if not known:
        return math.inf, "no limit known"
    return min(known)


def _steps(scenario: Scenario) -> int:
    from radar_ekf.truth.scan_times import sample_times

    return len(sample_times(scenario.duration_s, scenario.radar.dt_s))


def _false_alarms_per_scan(scenario: Scenario) -> float:
    clutter = scenario.radar.clutter
    if clutter is None:
        return 0.0
    mean = clutter.expected_per_scan(radar_sigmas(scenario.radar))
    return mean + 6.0 * math.sqrt(mean) + 1.0  # the padded width: the mean plus 6 Poisson sigmas


def chunk_bytes(scenario: Scenario, chunk_runs: int) -> float:
    """What a chunk of ``chunk_runs`` runs holds while it is evaluated (monte_carlo.py)."""
    per_step = BYTES_PER_RUN_STEP + BYTES_PER_DETECTION * _false_alarms_per_scan(scenario)
    return float(chunk_runs) * _steps(scenario) * per_step


def bound_score_bytes(scenario: Scenario) -> float:
    """What the clutter bound's information reduction factor holds (clutter_bound.scan_scores:
    IRF_SAMPLES scans, each with its false alarms inside the bound's gate)."""
    from radar_ekf.evaluation.clutter_bound import IRF_SAMPLES
    from radar_ekf.stats import chi2_quantile

    clutter = scenario.radar.clutter
    if clutter is None:
        return 0.0
    sigmas = radar_sigmas(scenario.radar)
    whitened = clutter.density(sigmas) * math.prod(sigmas)
    volume = 4.0 / 3.0 * math.pi * chi2_quantile(clutter.bound_gate_probability, 3) ** 1.5
    return float(IRF_SAMPLES * (whitened * volume + 1.0) * BYTES_PER_SCORE_POINT)


def memory_problems(
    scenario: Scenario, chunk_runs: int | None = None, chunk_field: str = "--chunk-runs"
) -> list[tuple[str, str]]:
    """(dotted path, expectation) for each allocation of ``scenario`` that would not fit in what
    this process can be given: one run, a chunk of ``chunk_runs`` runs when given (the default
    chunk is sized to 96 MiB by monte_carlo.py), and the clutter bound's scan scores."""
    available, bound = memory_available()
    usable = USABLE_SHARE * available
    problems: list[tuple[str, str]] = []
    steps = _steps(scenario)
    one_run = chunk_bytes(scenario, 1)
    if one_run > usable:
        field = "radar.clutter" if scenario.radar.clutter is not None else "duration_s"
        problems.append((field, f"expected a run that fits in memory: one run of {steps:,} scans"
                         f"{_clutter_words(scenario)} holds about {one_run / GIB:.3g} GiB, past the "
                         f"{usable / GIB:.3g} GiB usable here ({bound}: {available / GIB:.3g} GiB)"))  # fmt: skip
    elif chunk_runs is not None and chunk_bytes(scenario, chunk_runs) > usable:
        most = max(int(usable // one_run), 1)
        need = chunk_bytes(scenario, chunk_runs)
        problems.append((chunk_field, f"expected at most {most:,} runs a chunk here: {chunk_runs:,} runs of "
                         f"{steps:,} scans hold about {need / GIB:.3g} GiB, past the {usable / GIB:.3g} GiB "
                         f"usable ({bound}: {available / GIB:.3g} GiB)"))  # fmt: skip
    scores = bound_score_bytes(scenario)
    if scores > usable:
        problems.append(("radar.clutter", f"expected clutter whose bound fits in memory: the bound's estimator "
                         f"holds about {scores / GIB:.3g} GiB of false alarms in its gate, past the "
                         f"{usable / GIB:.3g} GiB usable here ({bound}); lower the density or the "
                         "bound_gate_probability"))  # fmt: skip
    return problems


BYTES_PER_TARGET_STEP = 64  # a picture's truth: position and velocity (48 B), alive and seen, and the plan's
PICTURE_TRACK_SLOTS = 32  # the fast tracker's first output width (filters/fast/gnn_tracker.FIRST_WIDTH)
BYTES_PER_TRACK_SLOT = 112  # an output slot a scan: its id, status, six states and six sigmas


def picture_scans_bytes(scans: int, targets: int, width: float) -> float:
    """A picture's scans in memory: its truth (``targets`` a scan), the scans padded to
    ``width`` detections, and the tracks at the fast tracker's first output width."""
    return scans * (targets * BYTES_PER_TARGET_STEP + width * BYTES_PER_DETECTION
                    + PICTURE_TRACK_SLOTS * BYTES_PER_TRACK_SLOT)  # fmt: skip


def _past_usable(need: float, what: str, field: str) -> list[tuple[str, str]]:
    """(``field``, why) when ``need`` bytes pass what this process may use, else nothing."""
    available, bound = memory_available()
    usable = USABLE_SHARE * available
    if need <= usable:
        return []
    return [(field, f"expected {what} about {need / GIB:.3g} GiB, past the {usable / GIB:.3g} GiB usable here "
             f"({bound}: {available / GIB:.3g} GiB)")]  # fmt: skip


def picture_memory_problems(picture: PictureScenario) -> list[tuple[str, str]]:
    """A picture whose truth and one run's scans and tracks would not fit in what this process
    can be given, as one problem (before the truth is made)."""
    from radar_ekf.truth.scan_times import sample_times

    steps = len(sample_times(picture.duration_s, picture.radar.dt_s))
    clutter = picture.radar.clutter
    mean = clutter.per_scan if clutter is not None else 0.0
    width = len(picture.targets) + mean + 6.0 * math.sqrt(mean) + 1.0  # a scan: the mean plus 6 Poisson sigmas
    what = (f"a picture that fits in memory: {len(picture.targets)} targets over {steps:,} scans and one run's "
            "scans and tracks hold")  # fmt: skip
    return _past_usable(picture_scans_bytes(steps, len(picture.targets), width), what, "duration_s")


def plot_memory_problems(scans: int, widest: int, targets: int) -> list[tuple[str, str]]:
    """A plot file whose tracks (the fast tracker's first output width, both engines'
    records alike), padded scans and truth would not fit in what this process can be given,
    as one problem, before anything is tracked."""
    what = f"a plot file whose tracks fit in memory: {scans:,} scans of up to {widest} detections hold"
    return _past_usable(picture_scans_bytes(scans, targets, widest), what, "")


def _clutter_words(scenario: Scenario) -> str:
    width = _false_alarms_per_scan(scenario)
    return f" padded to {width:,.0f} false alarms each" if width else ""


def kept_runs_problems(scenario: Scenario, runs: int, copies: int = 1, field: str = "runs") -> list[tuple[str, str]]:
    """(``field``, expectation) when ``runs`` runs of ``scenario`` kept in memory at once, in each
    of ``copies`` processes (the tuning runs of ``tune``, simulated once and filtered by every
    trial, in each of its jobs), would not fit."""
    available, bound = memory_available()
    usable = USABLE_SHARE * available
    per_run = _steps(scenario) * (BYTES_PER_KEPT_RUN_STEP + BYTES_PER_DETECTION * _false_alarms_per_scan(scenario))
    if runs * copies * per_run <= usable:
        return []
    most = max(int(usable // (per_run * copies)), 1)
    each = f" in each of {copies} jobs" if copies > 1 else ""
    return [(field, f"expected at most {most:,} runs kept here{each}: {runs:,} tuning runs of {_steps(scenario):,} "
             f"scans, kept for every trial, hold about {runs * copies * per_run / GIB:.3g} GiB, past the "
             f"{usable / GIB:.3g} GiB usable ({bound}: {available / GIB:.3g} GiB)")]  # fmt: skip
