# Scenario 2 with a filter from a plugin beside the built-ins (docs/plugins.md):
#   pip install ./examples/plugin && radar-ekf compare examples/plugin/s2-plugin.yaml
schema_version: 1
name: s2-plugin
description: "scenario 2: a Singer-model EKF from a plugin beside the built-in trackers"
duration_s: 800          # the turn ends at 341.7 s; speed needs hundreds of seconds after it
seed: 2

target:
  initial_range_m: 3000
  initial_bearing_deg: 0
  initial_elevation_deg: 0
  course_deg: 170
  speed_mps: 400
  climb_rate_mps: 0
  maneuvers:
    - start_s: 300
      final_course_deg: 295
      turn_rate_dps: 3
      direction: shortest   # +125 deg, clockwise, 41.7 s

observer:
  start: {x_m: 0, y_m: 0, z_m: 0}
  course_deg: 90
  speed_mps: 20

radar:
  dt_s: 1
  sigma_range_m: 10
  sigma_bearing_deg: 0.33
  sigma_elevation_deg: 0.33

filter:
  sigma_w_mps2: 0.1        # the paper gives none (docs/model.md); see docs/paper.md, "Choosing sigma_w"
  init:
    method: two_point

detector:
  enabled: true
  window: 5
  alpha: 0.01              # threshold chi2.ppf(0.99, 15) = 30.58
  q_factor: 10

convergence:
  course_tol_deg: 3
  speed_tol_mps: 1
  elevation_tol_deg: 1

reference:
  source: "Jahan et al., Table 2, scenario 2"
  before_maneuver: {course_s: 67, speed_s: 43, elevation_s: 2, solution_s: 67}
  after_maneuver: {course_s: 460, speed_s: 43, elevation_s: 2, solution_s: 460}

filters:
  - {name: ekf-chi2, kind: ekf, q_policy: chi2_window}            # the paper
  - {name: ekf-chi2-q1e4, kind: ekf, q_policy: chi2_window, q_factor: 10000}
  - name: imm-cv-ct
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.1}
      - {name: ct, motion: ct, sigma_w_mps2: 5, turn_rate_noise_dps2: 0.3}
    transition: [[0.99, 0.01], [0.05, 0.95]]
    initial_probabilities: [0.9, 0.1]
  # The plugin: Singer's model with a 20 s manoeuvre time constant and 10 m/s^2 of acceleration
  # (Singer 1970: tau of the order of a manoeuvre's duration, sigma_m of its acceleration).
  - {name: singer, kind: plugin, plugin: singer, params: {tau_s: 20, sigma_m_mps2: 10}}

compare:
  runs: 100
  tradeoff_windows: [5]
  tradeoff_alphas: [0.01]
