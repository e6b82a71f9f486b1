# Eight cells on the reference engine, slow enough (about 0.3 s a cell) to be killed half way.
name: slow
base: ../../../scenarios/s2.yaml
mode: zip
grid:
  radar.sigma_bearing_deg: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
  duration_s: [350, 350, 350, 350, 350, 350, 350, 350]
axis: {name: bearing noise (deg), values: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]}
runs: 4
seed: 5
engine: filterpy
