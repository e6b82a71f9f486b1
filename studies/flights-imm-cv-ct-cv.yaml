# The IMM of CV, the CT model and a noisy CV model (flights-compare's imm-cv-ct-cv), tuned over
# the recorded flights against the truth bound (radar-ekf tune): the models' noise, the CT model's
# turn-rate noise, prior and relaxation, and the switching probabilities (each row's diagonal
# takes up the rest).
schema_version: 1
description: "imm-cv-ct-cv of flights-compare (a 20-minute window of one of four recorded flights per run): CV, CT and a noisy CV model"
scenario: ../scenarios/flights-compare.yaml
filter: imm-cv-ct-cv
space:
  models[0].sigma_w_mps2: {log_uniform: [0.001, 1]}           # the quiet CV model
  models[1].sigma_w_mps2: {log_uniform: [0.1, 30]}            # the CT model
  models[1].turn_rate_noise_dps2: {log_uniform: [0.01, 3]}
  models[1].initial_turn_rate_sigma_dps: {log_uniform: [0.1, 30]}
  models[1].turn_rate_time_constant_s: {log_uniform: [10, 1000]}
  models[2].sigma_w_mps2: {log_uniform: [1, 100]}             # the noisy CV model
  transition[0][1]: {log_uniform: [0.0001, 0.1]}              # straight flight into a turn
  transition[0][2]: {log_uniform: [0.0001, 0.1]}
  transition[1][0]: {log_uniform: [0.0001, 0.3]}              # a turn back to straight flight
  transition[2][0]: {log_uniform: [0.0001, 0.3]}
objective: worst_ratio
trials: 200
runs: 100
validation_runs: 200
seed: 1
