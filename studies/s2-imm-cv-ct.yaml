# The CV-CT IMM of scenario 2's comparison, tuned against the truth bound (radar-ekf tune).
schema_version: 1
description: "imm-cv-ct of s2-compare: its two models' noise, the CT model's turn-rate prior and the switching probabilities"
scenario: ../scenarios/s2-compare.yaml
filter: imm-cv-ct
space:
  models[0].sigma_w_mps2: {log_uniform: [0.001, 1]}           # the quiet CV model
  models[1].sigma_w_mps2: {log_uniform: [0.1, 30]}            # the CT model
  models[1].turn_rate_noise_dps2: {log_uniform: [0.01, 3]}
  models[1].initial_turn_rate_sigma_dps: {log_uniform: [0.1, 30]}
  transition[0][1]: {log_uniform: [0.0001, 0.3]}              # its row's other entry becomes 1 - p
  transition[1][0]: {log_uniform: [0.0001, 0.3]}
objective: worst_ratio
trials: 200
runs: 100
validation_runs: 200
seed: 1
