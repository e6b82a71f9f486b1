"""The committed results/ are what the code makes today, and an independent EKF written
from run.json's numbers alone reproduces the estimates in track.csv."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from radar_ekf.cli import main
from tests.conftest import ROOT

COMMITTED = ROOT / "results"
# Floating-point order only: BLAS kernels differ between CPUs in the last bit, and the filter
# carries such differences along without growing them much (it is stable). Any change to the
# model, the seed or the data moves these columns by far more than 1e-7 of their range.
REL_OF_RANGE = 1e-7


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
    fresh = pd.read_csv(regenerated / name / table)
    committed = pd.read_csv(COMMITTED / name / table)
    assert list(fresh.columns) == list(committed.columns)
    assert fresh.shape == committed.shape
    for column in fresh.columns:
        a, b = fresh[column], committed[column]
        if not pd.api.types.is_numeric_dtype(a):
            assert a.fillna("").equals(b.fillna("")), column
            continue
        a, b = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=column)
        scale = np.nanmax(np.abs(b)) if np.isfinite(b).any() else 0.0
        np.testing.assert_allclose(a, b, rtol=0, atol=REL_OF_RANGE * scale + 1e-300, equal_nan=True, err_msg=column)


def independent_ekf(meta: dict, track: pd.DataFrame, adapt: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An EKF written from MODEL.md and run.json only: no radar_ekf, no filterpy.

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


@pytest.mark.parametrize("name", ["s2-compare", "s2-random-turn"])
def test_committed_comparison_matches_a_fresh_one(name: str) -> None:
    """results/s2-compare and results/s2-random-turn (100 runs each) against a fresh comparison
    of every filter on the fast engine and the detector trade-off (the UKF's 100 reference-engine runs would cost 30 s
    here; its equality with the EKF is tests/unit/filters/test_ukf.py's subject). CPU times differ
    from machine to machine and are left out; every other figure is a deterministic function
    of the seed: equal up to floating-point order (relative 1e-7, as above)."""
    from radar_ekf.experiments.compare import run_compare
    from radar_ekf.experiments.scoring import compare_table
    from radar_ekf.scenario.loading import load_scenario

    scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    assert scenario.filters is not None
    fast_only = scenario.model_copy(update={"filters": [f for f in scenario.filters if f.kind != "ukf"]})
    result = run_compare(fast_only, 100)
    fresh = compare_table(result)
    committed = pd.read_csv(COMMITTED / name / "compare.csv", keep_default_na=False, na_values=[""])
    committed = committed[committed["filter"].isin(set(fresh["filter"]))]
    fresh = fresh[fresh["quantity"] != "cpu_per_step"].reset_index(drop=True)
    committed = committed[committed["quantity"] != "cpu_per_step"].reset_index(drop=True)
    keys = ["filter", "kind", "q_policy", "quantity", "phase", "parameter", "statistic", "unit"]
    assert fresh[keys].fillna("").astype(str).equals(committed[keys].fillna("").astype(str))
    a, b = fresh["value"].to_numpy(dtype=float), committed["value"].to_numpy(dtype=float)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a, b, rtol=REL_OF_RANGE, atol=1e-300, equal_nan=True)
    assert result.tradeoff is not None
    tradeoff = pd.read_csv(COMMITTED / name / "tradeoff.csv")
    np.testing.assert_allclose(
        result.tradeoff.select_dtypes("number").to_numpy(dtype=float),
        tradeoff.select_dtypes("number").to_numpy(dtype=float),
        rtol=REL_OF_RANGE,
        equal_nan=True,
    )
    # Each run's errors, and (for the random turn) the groups by draw: the files keep 7
    # significant digits (float_format "%.7g"), half a unit of the 7th beside the above.
    from radar_ekf.reports.by_draw import by_draw_table, run_errors_table
    from radar_ekf.reports.common import draws_frame

    tables = {"run_errors.csv": run_errors_table(result)}
    if scenario.is_random:
        tables["by_draw.csv"] = by_draw_table(result, draws_frame(scenario, 100))
    for file, table in tables.items():
        written = pd.read_csv(COMMITTED / name / file)
        written = written[written["filter"].isin(set(table["filter"]))].reset_index(drop=True)
        pd.testing.assert_frame_equal(written, table, check_dtype=False, rtol=5e-7 + REL_OF_RANGE)
