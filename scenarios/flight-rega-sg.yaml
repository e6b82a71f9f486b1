# A rescue helicopter's 20-minute flight out of St. Gallen (ADS-B, OpenSky Network via the
# traffic library; see data/flights/README.md), tracked from St. Gallen-Altenrhein. No terrain:
# the Alps' shadows are not modelled, only the curved Earth's.
schema_version: 1
name: flight-rega-sg
description: "A recorded rescue-helicopter flight (eastern Switzerland, 2019-05-23) as the target of a ground radar"
duration_s: 1180
seed: 24

target:
  recording:
    file: ../data/flights/rega_sg.json.gz
    start_s: 0
    altitude: barometric

observer:
  site: {lat_deg: 47.4850, lon_deg: 9.5608, alt_m: 420}   # St. Gallen-Altenrhein, antenna 22 m above the field

radar:
  dt_s: 4                 # an airport surveillance radar's scan period
  sigma_range_m: 50
  sigma_bearing_deg: 0.1
  sigma_elevation_deg: 0.5
  coverage: {max_range_m: 100000, min_elevation_deg: 0.5}

filter:
  sigma_w_mps2: 1.0
  init:
    method: two_point

detector:
  enabled: true
  window: 5
  alpha: 0.01
  q_factor: 10

convergence:
  course_tol_deg: 3
  speed_tol_mps: 5
  elevation_tol_deg: 1

# The trackers compared on the flight (radar-ekf compare), with the sample time of 5 s in mind:
# a manoeuvre level of 3 m/s^2 (a rate-one turn at 70 m/s pulls 3.7 m/s^2 sideways).
# Each tracker's speed is held to 350 m/s (max_speed_mps: faster than any bundled aircraft flies,
# an airliner's ground speed in a jet stream included) and its climb rate to 40 m/s (none of them
# climbs or sinks faster than 24 m/s; docs/model.md, "Bounds on the estimate"), and a detection
# 30 s or more after the last update restarts the track at it (docs/model.md, "Restart after a gap").
filters:
  - {name: ekf-fixed, kind: ekf, q_policy: fixed, max_speed_mps: 350, max_climb_rate_mps: 40, restart_after_s: 30}
  - {name: ekf-chi2, kind: ekf, q_policy: chi2_window, max_speed_mps: 350, max_climb_rate_mps: 40, restart_after_s: 30}
  - {name: ekf-fading, kind: ekf, q_policy: fading_memory, rho: 0.8, max_speed_mps: 350, max_climb_rate_mps: 40, restart_after_s: 30}
  - name: imm
    kind: imm
    models: [{name: quiet, sigma_w_mps2: 0.3}, {name: manoeuvre, sigma_w_mps2: 3}]
    transition: [[0.95, 0.05], [0.1, 0.9]]
    initial_probabilities: [0.9, 0.1]
    max_speed_mps: 350
    max_climb_rate_mps: 40
    restart_after_s: 30
  - {name: ukf, kind: ukf, q_policy: chi2_window, max_speed_mps: 350, max_climb_rate_mps: 40, restart_after_s: 30}
  - {name: ekf-ct, kind: ekf, motion: ct, q_policy: chi2_window, sigma_w_mps2: 1, turn_rate_noise_dps2: 0.3,
     max_speed_mps: 350, max_climb_rate_mps: 40, restart_after_s: 30}
  - name: imm-cv-ct
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.3}
      - {name: ct, motion: ct, sigma_w_mps2: 1, turn_rate_noise_dps2: 0.3}
    transition: [[0.95, 0.05], [0.1, 0.9]]
    initial_probabilities: [0.9, 0.1]
    max_speed_mps: 350
    max_climb_rate_mps: 40
    restart_after_s: 30

compare:
  runs: 50
  tradeoff_windows: [3, 5]
  tradeoff_alphas: [0.01, 0.05]
  tradeoff_rhos: [0.8]
