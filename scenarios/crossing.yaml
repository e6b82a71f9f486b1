# A picture of seven aircraft over ten minutes, seen by a ground surveillance radar: two
# crossings (one at 90 deg, one at 15 deg; 300 m apart in height), a pair flying in parallel
# 1 km apart (one of them born at 60 s and gone at 540 s), one aircraft turning at 3 deg/s while
# another passes it 2 km away, and one that leaves the picture at 450 s. Positions are given as
# today's target: range, bearing and elevation from the radar at t = 0 (docs/scenarios.md,
# "Many targets").
schema_version: 1
name: crossing
description: "Seven aircraft, two crossings, a parallel pair, a turn beside a passing aircraft"
duration_s: 600
seed: 32

targets:
  - name: east-1            # eastbound at 6 km: crossed by south-1 at t = 250 s, by shallow at 400 s
    initial_range_m: 63529.5
    initial_bearing_deg: 288.4349
    initial_elevation_deg: 5.4193
    course_deg: 90
    speed_mps: 230
  - name: south-1           # southbound at 6.3 km: crosses east-1 at right angles
    initial_range_m: 75305.6
    initial_bearing_deg: 358.0908
    initial_elevation_deg: 4.7989
    course_deg: 180
    speed_mps: 220
  - name: shallow           # course 075 at 6.3 km: crosses east-1 at 15 deg
    initial_range_m: 61214.5
    initial_bearing_deg: 265.4786
    initial_elevation_deg: 5.9072
    course_deg: 75
    speed_mps: 240
  - name: pair-a            # north-west at 9 km, beside pair-b
    initial_range_m: 59000.0
    initial_bearing_deg: 120.9638
    initial_elevation_deg: 8.7743
    course_deg: 300
    speed_mps: 210
  - name: pair-b            # 1 km to the right of pair-a, born at 60 s, gone at 540 s
    initial_range_m: 58991.9
    initial_bearing_deg: 119.9811
    initial_elevation_deg: 8.7755
    course_deg: 300
    speed_mps: 210
    appear_s: 60
    disappear_s: 540
  - name: turner            # north at 5 km, then a 3 deg/s turn to the west at 200 s
    initial_range_m: 58523.5
    initial_bearing_deg: 149.0362
    initial_elevation_deg: 4.9011
    course_deg: 0
    speed_mps: 200
    maneuvers:
      - start_s: 200
        final_course_deg: 270
        turn_rate_dps: 3
        direction: counterclockwise
  - name: passer            # south at 5.3 km, 2 km east of turner at 215 s; gone at 450 s
    initial_range_m: 54462.4
    initial_bearing_deg: 36.1828
    initial_elevation_deg: 5.5846
    course_deg: 180
    speed_mps: 250
    disappear_s: 450

observer:                   # a ground radar at the origin
  start: {x_m: 0, y_m: 0, z_m: 0}
  speed_mps: 0

radar:
  dt_s: 4                   # an airport surveillance radar's rotation
  sigma_range_m: 50
  sigma_bearing_deg: 0.1
  sigma_elevation_deg: 0.3
  p_detect: 0.9
  coverage:
    max_range_m: 120000
    min_elevation_deg: 0.5
  clutter:
    per_scan: 20            # over the whole region: range 0-120 km, every bearing, 0.5-20 deg
    max_elevation_deg: 20

trackers:                   # the same gate; four associations, two track logics, three filters and the yardstick
  - name: gnn               # M of N: confirmed at 3 hits of 4 scans, deleted after 3 misses in a row
    confirm: {hits: 3, scans: 4}
    delete_misses: 3
  - name: gnn-score         # the sequential track score (docs/many-targets.md): P_FC 1e-4, P_TM 1e-3
    logic: score
  - name: gnn-ct            # M of N, each track a coordinated-turn EKF (omega in its state)
    motion: ct
  - name: gnn-imm           # M of N, each track an IMM of a CV and a CT model (untuned: the textbook pair)
    imm:
      models:
        - {name: cv, sigma_w_mps2: 1}
        - {name: ct, sigma_w_mps2: 1, motion: ct}
      transition: [[0.95, 0.05], [0.05, 0.95]]
      initial_probabilities: [0.8, 0.2]
  - name: jpda              # M of N, each track's update weighing every gated detection (JPDA)
    association: jpda
  - name: jpda-imm          # JPDA over gnn-imm's IMM per track (the IMM-JPDA: each model weighed on its own)
    association: jpda
    imm:
      models:
        - {name: cv, sigma_w_mps2: 1}
        - {name: ct, sigma_w_mps2: 1, motion: ct}
      transition: [[0.95, 0.05], [0.05, 0.95]]
      initial_probabilities: [0.8, 0.2]
  - name: mht               # the track-oriented MHT: hypotheses over the last 3 scans, its score's logic
    association: mht
  - name: mht-imm           # the MHT with gnn-imm's IMM per hypothesis
    association: mht
    imm:
      models:
        - {name: cv, sigma_w_mps2: 1}
        - {name: ct, sigma_w_mps2: 1, motion: ct}
      transition: [[0.95, 0.05], [0.05, 0.95]]
      initial_probabilities: [0.8, 0.2]
  - name: true-association  # each target's own detections: what association costs
    association: truth
