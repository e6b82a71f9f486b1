# The IMM of CV and a left and a right turn of known rate (flights-compare's imm-cv-lr), tuned over
# the recorded flights against the truth bound (radar-ekf tune): the three models' noise, the turns'
# rates and the switching probabilities (each row's diagonal takes up the rest).
schema_version: 1
description: "imm-cv-lr of flights-compare (a 20-minute window of one of four recorded flights per run): CV with a left and a right turn of known rate"
scenario: ../scenarios/flights-compare.yaml
filter: imm-cv-lr
space:
  models[0].sigma_w_mps2: {log_uniform: [0.001, 1]}           # the quiet CV model
  models[1].sigma_w_mps2: {log_uniform: [0.1, 30]}            # the left turn
  models[2].sigma_w_mps2: {log_uniform: [0.1, 30]}            # the right turn
  models[1].turn_rate_dps: {uniform: [-6, -0.5]}
  models[2].turn_rate_dps: {uniform: [0.5, 6]}
  transition[0][1]: {log_uniform: [0.0001, 0.1]}              # straight flight into a turn
  transition[0][2]: {log_uniform: [0.0001, 0.1]}
  transition[1][0]: {log_uniform: [0.0001, 0.3]}              # a turn back to straight flight
  transition[2][0]: {log_uniform: [0.0001, 0.3]}
objective: worst_ratio
trials: 200
runs: 100
validation_runs: 200
seed: 1
