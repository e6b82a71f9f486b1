# The CV-CT IMM of scenario 2's comparison, tuned against the truth bound (radar-ekf tune).
schema_version: 1
description: "imm-cv-ct of s2-compare: its CT model's noise and the switching probabilities"
scenario: ../scenarios/s2-compare.yaml
filter: imm-cv-ct
space:
  models[0].sigma_w_mps2: {log_uniform: [0.02, 2]}
  models[1].sigma_w_mps2: {log_uniform: [0.1, 20]}
  models[1].turn_rate_noise_dps2: {log_uniform: [0.01, 3]}
  transition[0][1]: {log_uniform: [0.001, 0.3]}
  transition[1][0]: {log_uniform: [0.001, 0.3]}
objective: worst_ratio
trials: 200
runs: 100
validation_runs: 200
seed: 1
