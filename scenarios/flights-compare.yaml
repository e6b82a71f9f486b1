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

# The trackers of the single-flight scenarios (scenarios/flight-*.yaml), each with its speed held
# to 350 m/s (max_speed_mps: faster than any of these aircraft flies, an airliner's ground speed
# in a jet stream included), its climb rate to 40 m/s (none climbs or sinks faster than 24 m/s),
# and restarted at a detection 30 s or more after its last update (restart_after_s: the
# coverage gaps; docs/model.md), and two IMMs of three models, untuned (the subjects of
# studies/flights-imm-cv-lr.yaml and studies/flights-imm-cv-ct-cv.yaml) and tuned (below).
# A CT model's turn rate relaxes to 0 over 60 s and is held to 6 deg/s (the defaults).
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
  - name: imm-cv-lr
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.3}
      - {name: left, motion: fixed_turn, turn_rate_dps: -3, sigma_w_mps2: 1}
      - {name: right, motion: fixed_turn, turn_rate_dps: 3, sigma_w_mps2: 1}
    transition: [[0.96, 0.02, 0.02], [0.1, 0.85, 0.05], [0.1, 0.05, 0.85]]
    initial_probabilities: [0.8, 0.1, 0.1]
    max_speed_mps: 350
    max_climb_rate_mps: 40
    restart_after_s: 30
  - name: imm-cv-ct-cv
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.3}
      - {name: ct, motion: ct, sigma_w_mps2: 1, turn_rate_noise_dps2: 0.3}
      - {name: noisy, sigma_w_mps2: 3}
    transition: [[0.94, 0.03, 0.03], [0.1, 0.85, 0.05], [0.1, 0.05, 0.85]]
    initial_probabilities: [0.8, 0.1, 0.1]
    max_speed_mps: 350
    max_climb_rate_mps: 40
    restart_after_s: 30
# The two above as studies/flights-imm-cv-lr.yaml and studies/flights-imm-cv-ct-cv.yaml tuned them
# (results/flights-imm-cv-lr/best.yaml, results/flights-imm-cv-ct-cv/best.yaml, pasted; tuned on
# runs 0-99 of this scenario, half of this comparison's: their studies' validation runs, 100-299,
# are the unbiased figures).
  - name: imm-cv-lr-tuned
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.014527378782550854}
      - {name: left, sigma_w_mps2: 1.4656823780009822, motion: fixed_turn, turn_rate_dps: -2.9863404322702167}
      - {name: right, sigma_w_mps2: 2.6730275939235226, motion: fixed_turn, turn_rate_dps: 3.7580226294084653}
    transition:
      - [0.9930101837525981, 0.00534398941503265, 0.0016458268323693169]
      - [0.16965464126229732, 0.7803453587377027, 0.05]
      - [0.17270683100212406, 0.05, 0.7772931689978759]
    initial_probabilities: [0.8, 0.1, 0.1]
    max_speed_mps: 350.0
    max_climb_rate_mps: 40.0
    restart_after_s: 30.0
  - name: imm-cv-ct-cv-tuned
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.3912477821500788}
      - {name: ct, turn_rate_noise_dps2: 0.15984627392007308, initial_turn_rate_sigma_dps: 3.0315405758353995, turn_rate_time_constant_s: 180.2217174643998, sigma_w_mps2: 1.2648157147990076, motion: ct}
      - {name: noisy, sigma_w_mps2: 3.612110447348307}
    transition:
      - [0.9680295953135601, 0.024596594602717778, 0.007373810083722041]
      - [0.04049707574855457, 0.9095029242514454, 0.05]
      - [0.005748970783920922, 0.05, 0.9442510292160791]
    initial_probabilities: [0.8, 0.1, 0.1]
    max_speed_mps: 350.0
    max_climb_rate_mps: 40.0
    restart_after_s: 30.0

compare:
  runs: 200
  tradeoff_windows: [3, 5]
  tradeoff_alphas: [0.01, 0.05]
  tradeoff_rhos: [0.8]
