# The Paris hour's trackers at three clutter rates: 5, 20 (the picture's own) and 50 false alarms
# a scan over the surveillance region, 20 runs a cell (the same seeds in every cell); GNN, JPDA,
# the MHT and the yardstick. About 10 minutes on 2 cores, so not part of the test suite and its
# results not committed: docs/many-targets.md, "Where each tracker breaks", gives what it printed.
schema_version: 1
name: paris-cdg-sweep
description: "The Paris hour at 5, 20 and 50 false alarms a scan: GNN, JPDA, the MHT and the yardstick"
base: paris-cdg.yaml
grid:
  radar.clutter.per_scan: [5, 20, 50]
runs: 20
seed: 33
filters: [gnn, jpda, mht, true-association]
