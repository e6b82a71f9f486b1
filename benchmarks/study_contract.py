"""The numerical contract of the committed tuning studies (docs/numerical-contract.md, "Tuning
studies"): every committed trial of results/<study>/trials.csv filtered again at its settings,
in a process of its own under each code path of numerical_contract.py (NumPy's baseline,
OpenBLAS's older kernels, numba's generic x86-64, glibc's libm without FMA, all of them), and
its value (at the chunk where it finished or was pruned, at the 7 digits Optuna was told)
compared with the committed one.

A trial whose value moves by more than 1e-6 relative (one unit of its 7th digit for a leading
digit 1, up to ten for a leading 9) under some code path is
chaotic at its settings (a CT model whose turn rate spins off, say): ``--write-chaotic`` lists
them with the largest move seen in ``results/<study>/chaotic_trials.csv``, which
tests/integration/test_committed_studies.py allows three times that move, as it does
results/chaotic.csv's values.

    python benchmarks/study_contract.py [--write-chaotic]     # about 15 minutes on 2 cores
    python benchmarks/study_contract.py --checked --study NAME ... [--write-chaotic]

``--checked``: only the trials tests/integration/test_committed_studies.py filters again (its
first FIRST_TRIALS and first PRUNED_TRIALS pruned ones), a twelfth of the time; the chaotic
list written then covers those trials, the only ones the test reads it for. ``--study``: these
studies only (default: every committed one).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from numerical_contract import SETTINGS  # noqa: E402

from tests.contract import WRITTEN_DIGITS, relative_moves  # noqa: E402
from tests.integration.test_committed_studies import FIRST_TRIALS, PRUNED_TRIALS, STUDIES, settings_of  # noqa: E402

CHECKED_ONLY = "RADAR_EKF_CHECKED_TRIALS"  # set for the --evaluate child: the test's trials only
CHOSEN = "RADAR_EKF_STUDIES"  # comma-separated studies for the child
ONE_WRITTEN_UNIT = 2 * WRITTEN_DIGITS


def evaluate(out: Path) -> None:
    """Every committed trial of every study filtered again here: study, number, value."""
    from radar_ekf.experiments.filter_choice import default_filters
    from radar_ekf.experiments.tuning import TrialTask, evaluate_trial, written
    from radar_ekf.scenario.study_loading import load_study

    rows = []
    for name in chosen():
        study, scenario, entry = load_study(ROOT / "studies" / f"{name}.yaml", default_filters)
        trials = pd.read_csv(ROOT / "results" / name / "trials.csv")
        if os.environ.get(CHECKED_ONLY):
            pruned = trials.index[trials["state"] == "PRUNED"][:PRUNED_TRIALS]
            trials = trials.loc[sorted({*trials.index[:FIRST_TRIALS], *pruned})]
        for _, row in trials.iterrows():
            task = TrialTask(scenario, entry, settings_of(row, study.space), study.objectives, study.runs, {})
            steps = evaluate_trial(task).steps
            rows.append({"study": name, "number": int(row["number"]), "value": written(steps[int(row["chunks"]) - 1])})
    pd.DataFrame(rows).to_csv(out, index=False)


def chosen() -> tuple[str, ...]:
    names = os.environ.get(CHOSEN, "")
    return tuple(names.split(",")) if names else STUDIES


def moves(fresh: pd.DataFrame) -> pd.DataFrame:
    """Each trial's relative move from its committed value (the trials evaluated)."""
    parts = []
    for name in chosen():
        committed = pd.read_csv(ROOT / "results" / name / "trials.csv")
        committed = committed[committed["number"].isin(fresh.loc[fresh["study"] == name, "number"])]
        mine = fresh[fresh["study"] == name].set_index("number")["value"].reindex(committed["number"])
        relative = relative_moves(mine.to_numpy(dtype=float), committed["value"].to_numpy(dtype=float))
        parts.append(pd.DataFrame({"study": name, "number": committed["number"], "relative": relative}))
    return pd.concat(parts, ignore_index=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--write-chaotic", action="store_true", help="write results/<study>/chaotic_trials.csv")
    parser.add_argument("--evaluate", type=Path, help=argparse.SUPPRESS)  # one code path, in this process
    parser.add_argument("--checked", action="store_true", help="only the trials the committed-studies test checks")
    parser.add_argument("--study", action="append", default=[], choices=STUDIES, help="this study only (repeatable)")
    args = parser.parse_args()
    if args.checked:
        os.environ[CHECKED_ONLY] = "1"
    if args.study:
        os.environ[CHOSEN] = ",".join(args.study)
    if args.evaluate is not None:
        evaluate(args.evaluate)
        return
    seen = []
    with tempfile.TemporaryDirectory() as scratch:
        for label, env in {"default": {}, **SETTINGS}.items():
            out = Path(scratch) / f"{label.replace(' ', '_')}.csv"
            full_env = dict(os.environ, **env)  # numba's cache keys its code by the CPU it targets
            subprocess.run([sys.executable, __file__, "--evaluate", str(out)], env=full_env, check=True, cwd=ROOT)
            moved = moves(pd.read_csv(out)).assign(setting=label)
            seen.append(moved)
            worst = moved.groupby("study")["relative"].max()
            chaotic = moved[moved["relative"] > ONE_WRITTEN_UNIT].groupby("study").size()
            print(f"{label}: largest move " + ", ".join(f"{s} {worst[s]:.2g} ({chaotic.get(s, 0)} trials past one "
                                                         "written unit)" for s in chosen()), flush=True)  # fmt: skip
    table = pd.concat(seen, ignore_index=True)
    if args.write_chaotic:
        for name in chosen():
            mine = table[(table["study"] == name) & (table["relative"] > ONE_WRITTEN_UNIT)]
            listed = mine.groupby("number")["relative"].max().rename("largest_relative_move").reset_index()
            listed.to_csv(ROOT / "results" / name / "chaotic_trials.csv", index=False, float_format="%.3g")
            print(f"results/{name}/chaotic_trials.csv: {len(listed)} trials")


if __name__ == "__main__":
    main()
