"""Progress bars: only on a terminal and without --quiet; reused work left out; the line ends
before anything else is printed; the experiments report every unit, in order, to the end."""

from __future__ import annotations

import io
from pathlib import Path

from radar_ekf.cli.progress import TerminalProgress
from radar_ekf.experiments.compare import run_compare
from radar_ekf.experiments.sweep import run_sweep
from radar_ekf.experiments.sweep_plan import load_sweep
from radar_ekf.scenario.loading import load_scenario
from tests.conftest import SCENARIOS


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_no_bar_when_quiet_or_not_a_terminal() -> None:
    assert TerminalProgress.on_terminal("x", quiet=False, stream=io.StringIO()) is None
    assert TerminalProgress.on_terminal("x", quiet=True, stream=Terminal()) is None
    assert TerminalProgress.on_terminal("x", quiet=False, stream=Terminal()) is not None


def test_the_bar_counts_fresh_work_and_ends_its_line() -> None:
    terminal = Terminal()
    progress = TerminalProgress("s: cells", lambda done, total: f"runs {done * 10}/{total * 10}", terminal)
    for done in range(2, 6):  # two cells reused by --resume
        progress(done, 5)
    progress.close()
    screen = terminal.getvalue()
    assert "s: cells (2 reused)" in screen
    assert "3/3" in screen and "runs 50/50" in screen
    assert screen.endswith("\n"), "the next message starts on a line of its own"


def test_nothing_is_drawn_when_everything_was_reused() -> None:
    terminal = Terminal()
    progress = TerminalProgress("s: cells", stream=terminal)
    progress(5, 5)
    progress.close()
    assert terminal.getvalue() == ""


def test_compare_reports_each_filter_of_each_chunk_then_the_end() -> None:
    """Progress counts run-filter passes: each filter over a chunk of runs (here 2 chunks of
    one run), then the detector trade-off's configurations over that chunk."""
    heard: list[tuple[int, int, str]] = []
    scenario = load_scenario(SCENARIOS / "s2-compare.yaml")
    run_compare(scenario, 2, tradeoff=True, chunk_runs=1,
                progress=lambda done, total, now: heard.append((done, total, now)))  # fmt: skip
    assert scenario.filters, "s2-compare names its filters"
    settings = scenario.compare
    configs = len(settings.tradeoff_alphas) * (len(settings.tradeoff_windows) + len(settings.tradeoff_rhos))
    per_chunk = len(scenario.filters) + configs
    assert {h[1] for h in heard} == {2 * per_chunk}
    names = [f"{e.name} (fast)" for e in scenario.filters]
    chunk = [*names, "detector trade-off"]
    assert [h[2] for h in heard] == [*chunk, *chunk, "done"]
    starts = [*range(len(names) + 1)]
    expected_done = [*starts, *(per_chunk + d for d in starts), 2 * per_chunk]
    assert [h[0] for h in heard] == expected_done


def test_sweep_reports_every_cell(tmp_path: Path) -> None:
    heard: list[tuple[int, int]] = []
    plan = load_sweep(SCENARIOS / "s2-noise-sweep.yaml", runs=2)
    run_sweep(plan, tmp_path / "out", progress=lambda done, total: heard.append((done, total)))
    assert heard == [(done, len(plan.cells)) for done in range(len(plan.cells) + 1)]


def test_a_compiling_kernel_is_announced_on_a_terminal_only() -> None:
    from radar_ekf.cli.progress import announce_compilation
    from radar_ekf.filters import compile_notice

    terminal, pipe = Terminal(), io.StringIO()
    stops = [announce_compilation(False, terminal), announce_compilation(False, pipe)]
    stops.append(announce_compilation(True, Terminal()))
    compile_notice.announce("IMM kernel (7 states)", None)
    compile_notice.announce("IMM kernel (7 states)", 12.34)
    for stop in stops:
        stop()
    compile_notice.announce("EKF kernel (6 states)", None)  # nobody listens any more
    lines = terminal.getvalue().replace("\r\033[K", "").splitlines()
    assert lines == [
        "compiling the fast engine's IMM kernel (7 states) for this machine "
        "(once: later runs load the compiled code from numba's cache)",
        "compiled the fast engine's IMM kernel (7 states) in 12.3 s",
    ]
    assert pipe.getvalue() == ""
