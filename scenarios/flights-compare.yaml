# The trackers over the four bundled flights (data/flights/README.md): each run draws one of them
# and a 20-minute window of it, tracked by an airport surveillance radar at the airport beside it.
# compare.md's "By draw" table gives each flight's own figures; runs.csv each run's draws.
schema_version: 1
name: flights-compare
description: "The trackers over four recorded flights: each run a 20-minute window of one of them"
duration_s: 1200          # each run's window; the helicopter's flight is 1 186 s, so its last scans are a hole
seed: 25

target:
  flight: {choice: [toulouse, vienna, belevingsvlucht, rega_sg]}
  flights:
    toulouse:             # a VOR calibration flight, Toulouse-Blagnac's radar
      file: ../data/flights/toulouse.json.gz
      start_s: {uniform: [600, 11000]}
      site: {lat_deg: 43.6293, lon_deg: 1.3638, alt_m: 200}
    vienna:               # a VOR calibration flight, Vienna-Schwechat's radar
      file: ../data/flights/vienna.json.gz
      start_s: {uniform: [600, 12200]}
      site: {lat_deg: 48.1103, lon_deg: 16.5697, alt_m: 230}
    belevingsvlucht:      # an airliner's five-hour flight of many manoeuvres, Schiphol's radar
      file: ../data/flights/belevingsvlucht.json.gz
      start_s: {uniform: [600, 16600]}
      site: {lat_deg: 52.3105, lon_deg: 4.7683, alt_m: 40}
    rega_sg:              # a rescue helicopter, St. Gallen-Altenrhein's radar (the whole flight)
      file: ../data/flights/rega_sg.json.gz
      start_s: 0
      site: {lat_deg: 47.4850, lon_deg: 9.5608, alt_m: 420}

radar:
  dt_s: 4                 # an airport surveillance radar's scan period
  sigma_range_m: 50
  sigma_bearing_deg: 0.1
  sigma_elevation_deg: 0.5
  coverage: {max_range_m: 200000, min_elevation_deg: 0.5}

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

# The trackers of the single-flight scenarios (scenarios/flight-*.yaml), unchanged.
filters:
  - {name: ekf-fixed, kind: ekf, q_policy: fixed}
  - {name: ekf-chi2, kind: ekf, q_policy: chi2_window}
  - {name: ekf-fading, kind: ekf, q_policy: fading_memory, rho: 0.8}
  - name: imm
    kind: imm
    models: [{name: quiet, sigma_w_mps2: 0.3}, {name: manoeuvre, sigma_w_mps2: 3}]
    transition: [[0.95, 0.05], [0.1, 0.9]]
    initial_probabilities: [0.9, 0.1]
  - {name: ukf, kind: ukf, q_policy: chi2_window}
  - {name: ekf-ct, kind: ekf, motion: ct, q_policy: chi2_window, sigma_w_mps2: 1, turn_rate_noise_dps2: 0.3}
  - name: imm-cv-ct
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.3}
      - {name: ct, motion: ct, sigma_w_mps2: 1, turn_rate_noise_dps2: 0.3}
    transition: [[0.95, 0.05], [0.1, 0.9]]
    initial_probabilities: [0.9, 0.1]

compare:
  runs: 200
  tradeoff_windows: [3, 5]
  tradeoff_alphas: [0.01, 0.05]
  tradeoff_rhos: [0.8]
