# A small product sweep for the tests: 3 x 2 cells of scenario 2 shortened to 400 s.
name: tiny
base: ../../../scenarios/s2.yaml
mode: product
grid:
  radar.sigma_range_m: [5, 10, 20]
  detector.alpha: [0.01, 0.001]
  duration_s: [400]
runs: 4
seed: 99
