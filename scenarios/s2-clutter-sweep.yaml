# Scenario 2 in clutter (s2-clutter.yaml) from no false alarms to 3 per noise gate, 200 runs per
# cell: the share of runs each tracker loses and the RMSE of the runs it holds, against the
# density (docs/clutter.md, "The density sweep").
schema_version: 1
name: s2-clutter-sweep
description: "scenario 2 in clutter of 0 to 3 false alarms per noise gate"
base: s2-clutter.yaml
grid:
  radar.clutter.per_gate: [0, 0.03, 0.1, 0.3, 1, 3]
axis:
  name: false alarms per noise gate
  values: [0, 0.03, 0.1, 0.3, 1, 3]
runs: 200
seed: 2026
filters: [ekf-chi2, nn-chi2, nn-wide, pda-chi2, pda-wide, pda-ct, imm-pda]
