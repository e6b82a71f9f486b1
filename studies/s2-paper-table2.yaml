# The paper's adaptive EKF on its scenario 2, with the settings the paper does not state (sigma_w,
# the initialisation and its P0) searched for those that come closest to its Table 2
# (radar-ekf tune). The detector keeps the paper's L = 5, alpha = 0.01 and Q x 10.
schema_version: 1
description: "Jahan et al. scenario 2: sigma_w and the initialisation searched for the paper's Table 2"
scenario: ../scenarios/s2.yaml
filter: ekf-chi2            # the paper's filter: the EKF with the chi-square window (compare's default entry)
space:
  scenario.filter.sigma_w_mps2: {log_uniform: [0.01, 3]}
  scenario.filter.init.method: {choice: [two_point, assumed]}
  # the assumed initialisation (position from the first measurement, velocity from an assumed
  # speed and course); its sigmas are the velocity part of P0 (the truth: 400 m/s, course 170)
  scenario.filter.init.assumed_speed_mps: {uniform: [200, 600]}
  scenario.filter.init.assumed_course_deg: {uniform: [80, 260]}
  scenario.filter.init.sigma_speed_mps: {log_uniform: [1, 300]}
  scenario.filter.init.sigma_course_deg: {log_uniform: [0.3, 90]}
objective: reference        # the RMS log ratio of the median convergence times to the paper's Table 2
trials: 200
runs: 100
validation_runs: 200
seed: 1
