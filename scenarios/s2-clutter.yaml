# Scenario 2 (s2.yaml) in clutter: 0.1 false alarms on average inside the radar's 99 % noise
# gate in every scan, uniform in range x bearing x elevation (docs/clutter.md). A tracker must
# find the target's detection among them; which tracker keeps the track through the close pass
# and the 2 g turn is what this comparison shows (docs/clutter.md, "What the comparison shows").
schema_version: 1
name: s2-clutter
description: "Jahan et al. scenario 2, in clutter of 0.1 false alarms per noise gate"
duration_s: 800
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
      direction: shortest

observer:
  start: {x_m: 0, y_m: 0, z_m: 0}
  course_deg: 90
  speed_mps: 20

radar:
  dt_s: 1
  sigma_range_m: 10
  sigma_bearing_deg: 0.33
  sigma_elevation_deg: 0.33
  clutter:
    per_gate: 0.1          # lambda = 1.88 false alarms per m rad^2; 28.8 a scan in the simulated region

filter:
  sigma_w_mps2: 0.1
  init:
    method: two_point

detector:
  enabled: true
  window: 5
  alpha: 0.01
  q_factor: 10

track_loss:
  sigmas: 10               # lost: h(estimate) more than 10 sigmas of R from the truth's ...
  scans: 5                 # ... for 5 scans in a row

compare:
  runs: 200

filters:
  - name: ekf-chi2         # given the target's own detection: the yardstick, no association
    kind: ekf
    q_policy: chi2_window
  - name: nn-chi2          # the nearest detection in a 99 % gate, the paper's detector
    kind: ekf
    q_policy: chi2_window
    association: {method: nn}
  - name: nn-wide
    kind: ekf
    q_policy: fixed
    sigma_w_mps2: 20
    association: {method: nn, gate_probability: 0.9999}
  - name: pda-chi2         # PDAF, 99 % gate, the paper's detector
    kind: ekf
    q_policy: chi2_window
    association: {method: pda}
  - name: pda-wide         # PDAF, a wide gate and a Q that covers the 2 g turn
    kind: ekf
    q_policy: fixed
    sigma_w_mps2: 20
    association: {method: pda, gate_probability: 0.9999}
  - name: pda-ct           # PDAF on the coordinated-turn model
    kind: ekf
    motion: ct
    q_policy: fixed
    sigma_w_mps2: 1
    association: {method: pda, gate_probability: 0.9999}
  - name: imm-pda          # IMM-PDAF: a quiet CV model and a CT model for the turn, one gate on the combined prior
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.1}
      - {name: ct, sigma_w_mps2: 20, motion: ct}
    transition: [[0.95, 0.05], [0.05, 0.95]]
    initial_probabilities: [0.9, 0.1]
    association: {method: pda, gate_probability: 0.9999}
