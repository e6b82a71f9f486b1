"""The committed results/ are what the code makes today, under the numerical contract
(docs/numerical-contract.md, tests/contract.py), and an independent EKF written from run.json's
numbers alone reproduces the estimates in track.csv."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import ROOT
from tests.contract import (
    FLOAT_ORDER,
    allowed_differences,
    allowed_per_run,
    chaotic_values,
    compare_differences,
    per_run_differences,
    relative_moves,
    run_table_differences,
)

COMMITTED = ROOT / "results"
CHAOTIC = COMMITTED / "chaotic.csv"


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("regenerated")
    for name in ("s1", "s2"):
        result = CliRunner().invoke(
            main, ["run", str(ROOT / "scenarios" / f"{name}.yaml"), "--out", str(out / name), "-q"]
        )
        assert result.exit_code == 0, result.output
    return out


@pytest.mark.parametrize("name", ["s1", "s2"])
@pytest.mark.parametrize("table", ["track.csv", "track_fixed_q.csv", "convergence.csv", "bounds.csv"])
def test_committed_tables_match_a_fresh_run(regenerated: Path, name: str, table: str) -> None:
    """Every column to FLOAT_ORDER of its range: the single run is the reference (filterpy)
    engine, whose BLAS kernels differ from CPU to CPU in the order of their sums."""
    worst = run_table_differences(regenerated / name / table, COMMITTED / name / table)
    assert worst <= FLOAT_ORDER, f"{name}/{table}: largest difference {worst:.3g} of a column's range"


def independent_ekf(meta: dict, track: pd.DataFrame, adapt: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An EKF written from docs/model.md and run.json only: no radar_ekf, no filterpy.

    Predict x = Phi x - [0; o(k) - o(k-1)], P = Phi P Phi^T + s(k) Q; update with
    h = [R, atan2(Rx, Ry), atan2(Rz, Rxy)], the bearing innovation wrapped, Joseph form; its own
    detector: the sum of the last L NIS against the threshold, s(k+1) = q_factor while it is
    at or above it (adaptive Q), 1 otherwise. Returns the estimates, the Q scales and the flags.
    """
    f = meta["filter"]
    dt = f["dt"]
    phi = np.eye(6)
    phi[3:, :3] = dt * np.eye(3)
    Q, R = np.array(f["Q"]), np.array(f["R"])
    x, P = np.array(f["x0"]), np.array(f["P0"])
    t = track["t"].to_numpy()
    obs = track[["obs_x", "obs_y", "obs_z"]].to_numpy()
    z = np.column_stack([track["z_range_m"], np.radians(track["z_bearing_deg"]), np.radians(track["z_elevation_deg"])])
    k0 = int(np.flatnonzero(np.isclose(t, f["t0"]))[0])
    assert np.allclose(obs[k0], f["observer_t0"])
    out = np.full((t.size, 6), np.nan)
    scales = np.full(t.size, np.nan)
    flags = np.zeros(t.size, dtype=bool)
    nis_values: list[float] = []
    scale = 1.0
    for k in range(k0 + 1, t.size):
        x = phi @ x
        x[3:] -= obs[k] - obs[k - 1]
        P = phi @ P @ phi.T + scale * Q
        scales[k] = scale
        rx, ry, rz = x[3:]
        rxy = np.hypot(rx, ry)
        rng = np.sqrt(rxy**2 + rz**2)
        H = np.zeros((3, 6))
        H[0, 3:] = [rx / rng, ry / rng, rz / rng]
        H[1, 3:] = [ry / rxy**2, -rx / rxy**2, 0.0]
        H[2, 3:] = [-rx * rz / (rng**2 * rxy), -ry * rz / (rng**2 * rxy), rxy / rng**2]
        y = z[k] - np.array([rng, np.arctan2(rx, ry), np.arctan2(rz, rxy)])
        y[1] = (y[1] + np.pi) % (2 * np.pi) - np.pi
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T  # P H^T S^-1, with S and P symmetric
        x = x + K @ y
        A = np.eye(6) - K @ H
        P = A @ P @ A.T + K @ R @ K.T
        out[k] = x
        nis_values.append(float(y @ np.linalg.solve(S, y)))
        flags[k] = len(nis_values) >= f["window"] and sum(nis_values[-f["window"] :]) >= f["threshold"]
        scale = f["q_factor"] if (adapt and flags[k]) else 1.0
    return out, scales, flags


@pytest.mark.parametrize("name", ["s1", "s2"])
@pytest.mark.parametrize("table", ["track.csv", "track_fixed_q.csv"])
def test_independent_implementation_reproduces_the_estimates(name: str, table: str) -> None:
    """Agreement to 1e-6 m and m/s: floating-point order only (the issue asks for millimetres)."""
    meta = json.loads((COMMITTED / name / "run.json").read_text())
    track = pd.read_csv(COMMITTED / name / table)
    adapt = table == "track.csv"
    ours, scales, flags = independent_ekf(meta, track, adapt)
    theirs = track[["est_vx", "est_vy", "est_vz", "est_rx", "est_ry", "est_rz"]].to_numpy()
    np.testing.assert_array_equal(np.isnan(ours), np.isnan(theirs))
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6, equal_nan=True)
    # The detector and the Q policy, recomputed, agree with the file step for step.
    np.testing.assert_array_equal(scales, track["q_scale"].to_numpy())
    np.testing.assert_array_equal(flags[2:], track["maneuver"].to_numpy()[2:].astype(bool))
    assert flags.any()


@pytest.mark.parametrize(
    "name", ["s2-compare", "s2-random-turn", "flight-belevingsvlucht", "flights-compare", "s2-clutter"]
)
def test_committed_comparison_matches_a_fresh_one(name: str) -> None:
    """results/s2-compare and results/s2-random-turn (100 runs each) and
    results/flight-belevingsvlucht (a recorded flight, 50 runs) against a fresh comparison
    of every filter (all on the fast engine, as the command runs them) and the detector
    trade-off. CPU times differ from machine to machine and are left out; every other figure is
    a deterministic function of the seed, equal under the numerical contract: FLOAT_ORDER, and
    for the values results/chaotic.csv names, the margin measured for them."""
    from radar_ekf.experiments.compare import run_compare
    from radar_ekf.experiments.scoring import compare_table
    from radar_ekf.scenario.loading import load_scenario

    scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    assert scenario.filters is not None
    runs = scenario.compare.runs
    result = run_compare(scenario, runs)
    fresh = compare_table(result)
    committed = pd.read_csv(COMMITTED / name / "compare.csv", keep_default_na=False, na_values=[""])
    committed = committed[committed["filter"].isin(set(fresh["filter"]))]
    fresh = fresh[fresh["quantity"] != "cpu_per_step"].reset_index(drop=True)
    committed = committed[committed["quantity"] != "cpu_per_step"].reset_index(drop=True)
    diff = compare_differences(fresh, committed)
    allowed = allowed_differences(diff, chaotic_values(name, CHAOTIC))
    beyond = diff[~(diff["relative"] <= allowed)]
    assert beyond.empty, f"{len(beyond)} values beyond the contract:\n{beyond.head(20).to_string()}"
    assert result.tradeoff is not None
    tradeoff = pd.read_csv(COMMITTED / name / "tradeoff.csv")
    np.testing.assert_allclose(
        result.tradeoff.select_dtypes("number").to_numpy(dtype=float),
        tradeoff.select_dtypes("number").to_numpy(dtype=float),
        rtol=FLOAT_ORDER,
        equal_nan=True,
    )
    # Each run's errors, and (for the random turn) the groups by draw, row by row.
    from radar_ekf.reports.by_draw import by_draw_table, run_errors_table
    from radar_ekf.reports.common import draws_frame

    tables = {"run_errors.csv": run_errors_table(result)}
    if scenario.is_random:
        tables["by_draw.csv"] = by_draw_table(result, draws_frame(scenario, runs))
    for file, table in tables.items():
        written = pd.read_csv(COMMITTED / name / file)
        written = written[written["filter"].isin(set(table["filter"]))].reset_index(drop=True)
        rows = per_run_differences(table, written, file)
        allowed = allowed_per_run(rows, chaotic_values(name, CHAOTIC, file))
        beyond = rows[~(rows["relative"] <= allowed)]
        assert beyond.empty, f"{file}: {len(beyond)} rows beyond the contract:\n{beyond.head(20).to_string()}"


@pytest.mark.parametrize("name", ["crossing", "paris-cdg"])
def test_the_committed_picture_matches_a_fresh_one(name: str) -> None:
    """results/crossing (100 runs of seven aircraft, nine trackers) and results/paris-cdg (20
    runs of the Paris hour's 99 aircraft, six trackers) against a fresh comparison: the same
    rows, every figure of compare.csv to FLOAT_ORDER (the trackers' decisions are integers,
    their GOSPA and errors sums of floats in a fixed order) and gospa.csv's to its 7 significant
    digits (half a unit of the 7th: 5e-7 relative)."""
    from radar_ekf.experiments.picture_compare import run_picture_compare
    from radar_ekf.experiments.picture_simulation import checked_truth, with_aircraft
    from radar_ekf.reports.picture import gospa_table, picture_table
    from radar_ekf.scenario.picture import load_picture

    path = ROOT / "scenarios" / f"{name}.yaml"
    picture = with_aircraft(load_picture(path), str(path))
    result = run_picture_compare(picture, checked_truth(picture, str(path)))
    fresh = picture_table(result)
    committed = pd.read_csv(COMMITTED / name / "compare.csv", keep_default_na=False, na_values=[""])
    keys = ["tracker", "quantity", "target", "statistic", "unit"]
    pd.testing.assert_frame_equal(fresh[keys], committed[keys])
    moves = relative_moves(fresh["value"].to_numpy(dtype=float), committed["value"].to_numpy(dtype=float))
    assert (moves <= FLOAT_ORDER).all(), committed[moves > FLOAT_ORDER].head(20).to_string()
    steps = pd.read_csv(COMMITTED / name / "gospa.csv")
    fresh_steps = gospa_table(result)
    assert (fresh_steps["tracker"] == steps["tracker"]).all()
    numbers = [c for c in steps.columns if c != "tracker"]
    np.testing.assert_allclose(fresh_steps[numbers].to_numpy(dtype=float), steps[numbers].to_numpy(dtype=float),
                               rtol=5e-7, atol=1e-9)  # fmt: skip


def test_the_committed_picture_sweep_matches_a_fresh_one() -> None:
    """results/crossing-sweep (8 cells x 50 runs of crossing.yaml, four trackers) against a
    fresh sweep: the same rows, every figure to FLOAT_ORDER (counts of decisions, and sums of
    floats in a fixed order)."""
    from radar_ekf.experiments.picture_sweep import is_picture_base, load_picture_sweep, run_picture_sweep

    path = ROOT / "scenarios" / "crossing-sweep.yaml"
    _, base_data, base_path, spec = is_picture_base(path)
    fresh = pd.DataFrame(run_picture_sweep(load_picture_sweep(path, spec, base_data, base_path, None)))
    committed = pd.read_csv(COMMITTED / "crossing-sweep" / "sweep.csv")
    keys = [c for c in committed.columns if c != "value"]
    pd.testing.assert_frame_equal(fresh[keys], committed[keys], check_dtype=False)
    moves = relative_moves(fresh["value"].to_numpy(dtype=float), committed["value"].to_numpy(dtype=float))
    assert (moves <= FLOAT_ORDER).all(), committed[moves > FLOAT_ORDER].head(20).to_string()


def test_the_committed_clutter_comparison_says_what_the_guide_says() -> None:
    """docs/clutter.md's reading of results/s2-clutter (200 runs): the IMM-PDAF keeps the track
    in at least 95 % of the runs where nearest neighbour keeps it in at most half, and no
    tracker's RMSE is below 0.8 times the bound in clutter in any phase, over all its runs or over
    the runs it held (the issue's two targets)."""
    table = pd.read_csv(COMMITTED / "s2-clutter" / "compare.csv")
    lost = table[table["quantity"] == "track_lost"].set_index("filter")["value"]
    assert lost["imm-pda"] <= 0.05 and lost["nn-wide"] >= 0.5 and lost["nn-chi2"] >= 0.5
    clutter = table[table["parameter"] == "clutter"]
    ratios = clutter[clutter["quantity"].str.endswith("_rmse_over_bound")]
    held = clutter[clutter["quantity"].str.endswith("_rmse_held_over_bound")]
    assert len(ratios) == 7 * 3 * 2 and ratios["value"].min() >= 0.8  # over all runs
    assert set(held["filter"]) >= {"imm-pda", "pda-wide"} and held["value"].min() >= 0.8  # over the runs held


def test_a_real_change_breaks_the_contract(tmp_path: Path) -> None:
    """The contract's tolerances can fail: one parameter changed in its 4th significant digit
    moves the results far past them. The s2 run with the filter's sigma_w 0.1 -> 0.1001, and
    the CV-CT IMM of s2-compare with its CT model's sigma_w 5 -> 5.001 (that filter alone)."""
    from radar_ekf.experiments.compare import run_compare
    from radar_ekf.experiments.scoring import compare_table
    from radar_ekf.scenario.loading import load_scenario

    out = tmp_path / "s2"
    command = ["run", str(ROOT / "scenarios" / "s2.yaml"), "--set", "filter.sigma_w_mps2=0.1001", "--out", str(out)]
    result = CliRunner().invoke(main, [*command, "-q"])
    assert result.exit_code == 0, result.output
    assert run_table_differences(out / "track.csv", COMMITTED / "s2" / "track.csv") > 1e3 * FLOAT_ORDER

    name = "s2-compare"
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml", ["filters[8].models[1].sigma_w_mps2=5.001"])
    assert scenario.filters is not None
    changed = scenario.model_copy(update={"filters": [f for f in scenario.filters if f.name == "imm-cv-ct"]})
    fresh = compare_table(run_compare(changed, 100, tradeoff=False))
    committed = pd.read_csv(COMMITTED / name / "compare.csv", keep_default_na=False, na_values=[""])
    keys = ["filter", "quantity", "phase", "parameter", "statistic"]
    both = fresh.merge(committed, on=keys, suffixes=("_fresh", "_committed"))
    both = both[(both["filter"] == "imm-cv-ct") & (both["quantity"] != "cpu_per_step")]
    a, b = both["value_fresh"].to_numpy(dtype=float), both["value_committed"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        relative = np.where(a == b, 0.0, np.abs(a - b) / np.maximum(np.abs(a), np.abs(b)))
    allowed = allowed_differences(both, chaotic_values(name, CHAOTIC))
    beyond = int(np.count_nonzero(relative > allowed))
    # The RMSEs and ratios to the bound during and after the turn move, by 2e-6 to 9e-5 (6 of
    # the filter's 54 values, measured); the convergence times and counts do not.
    assert beyond >= 5, f"only {beyond} of {len(both)} values moved past the contract"
    assert float(np.nanmax(relative)) > 1e3 * FLOAT_ORDER


def test_every_committed_markdown_table_row_has_its_header_s_cells() -> None:
    """A pipe inside a cell (a bound written |v| <= 350 m/s) is escaped: every row of every
    table in the committed reports splits into as many cells as its header."""
    import re

    unescaped = re.compile(r"(?<!\\)\|")
    for path in sorted(COMMITTED.glob("*/*.md")):
        width = None
        for line in path.read_text(encoding="utf-8").splitlines():
            if not line.startswith("|"):
                width = None
                continue
            cells = len(unescaped.split(line)) - 2
            width = cells if width is None else width
            assert cells == width, f"{path.name} of {path.parent.name}: {line[:100]}"
