# Scenario 2 of Jahan et al., Table 1: a 400 m/s target 3 km north of a UAV radar, passing
# 0.37 km from it within 8 s, then turning at 3 deg/s from course 170 to 295 at t = 300 s.
schema_version: 1
name: s2
description: "Jahan et al., Table 1, scenario 2"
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
