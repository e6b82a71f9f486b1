# crossing.yaml's trackers against the clutter and the detection probability: 2 to 100 false
# alarms a scan over the surveillance region, at P_D 0.9 and 0.8, 50 runs a cell (the same
# seeds in every cell); docs/many-targets.md, "Where each tracker breaks". The lowest point is
# 2 a scan (nearly clear), not 0: the MHT's track score weighs detections against the clutter's
# density, so it needs some.
schema_version: 1
name: crossing-sweep
description: "crossing.yaml's trackers from 2 to 100 false alarms a scan, at P_D 0.9 and 0.8"
base: crossing.yaml
grid:
  radar.clutter.per_scan: [2, 20, 50, 100]
  radar.p_detect: [0.9, 0.8]
runs: 50
seed: 32
filters: [gnn, gnn-imm, jpda, mht, true-association]
