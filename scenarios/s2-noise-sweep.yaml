# Scenario 2 with the angle and range noise scaled together by 0.25, 0.5, 1, 2 and 4
# (Table 1's values at 1), 100 Monte Carlo runs per cell, adaptive against fixed Q.
schema_version: 1
name: s2-noise-sweep
description: "scenario 2, radar noise scaled by 0.25 to 4"
base: s2.yaml
mode: zip
grid:
  radar.sigma_bearing_deg:   [0.0825, 0.165, 0.33, 0.66, 1.32]
  radar.sigma_elevation_deg: [0.0825, 0.165, 0.33, 0.66, 1.32]
  radar.sigma_range_m:       [2.5, 5, 10, 20, 40]
axis:
  name: noise scale (x Table 1)
  values: [0.25, 0.5, 1, 2, 4]
runs: 100
seed: 2026
filters: [adaptive_q, fixed_q]
