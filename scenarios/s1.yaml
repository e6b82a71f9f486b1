# Scenario 1 of Jahan et al., Table 1: a 300 m/s target 2 km north of a UAV radar, passing
# 1.3 km from it within 6 s, then turning at 3 deg/s from course 135 to 235 at t = 300 s.
schema_version: 1
name: s1
description: "Jahan et al., Table 1, scenario 1"
duration_s: 800          # the turn ends at 333.3 s; speed needs hundreds of seconds after it
seed: 1

target:
  initial_range_m: 2000
  initial_bearing_deg: 0
  initial_elevation_deg: 0
  course_deg: 135
  speed_mps: 300
  climb_rate_mps: 0
  maneuvers:
    - start_s: 300
      final_course_deg: 235
      turn_rate_dps: 3
      direction: shortest   # +100 deg, clockwise, 33.3 s

observer:
  start: {x_m: 0, y_m: 0, z_m: 0}
  course_deg: 90
  speed_mps: 25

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
  source: "Jahan et al., Table 2, scenario 1"
  before_maneuver: {course_s: 54, speed_s: 84, elevation_s: 8, solution_s: 84}
  after_maneuver: {course_s: 385, speed_s: 84, elevation_s: 8, solution_s: 385}
