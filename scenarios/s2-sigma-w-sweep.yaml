# Scenario 2 with the filter's process noise sigma_w from 0.03 to 3 m/s^2 (the paper gives
# none; the bundled scenarios use 0.1), 100 Monte Carlo runs per cell, adaptive against fixed Q.
schema_version: 1
name: s2-sigma-w-sweep
description: "scenario 2, process noise sigma_w from 0.03 to 3 m/s^2"
base: s2.yaml
mode: product
grid:
  filter.sigma_w_mps2: [0.03, 0.1, 0.3, 1.0, 3.0]
runs: 100
seed: 2027
filters: [adaptive_q, fixed_q]
