# Scenario 2 of Jahan et al. (Table 1) for `radar-ekf compare`: the same truth, radar and
# seed as s2.yaml, with the filters to compare. See results/s2-compare/compare.md.
schema_version: 1
name: s2-compare
description: "Jahan et al., Table 1, scenario 2: the paper's adaptive Q against the alternatives"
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

# The filters compared on the same seeded runs (radar-ekf compare). Two pairs share their Q
# levels, so the switching rule is all that differs within a pair:
#   ekf-chi2 and imm: 0.1 and 0.1 * sqrt(10) = 0.32 m/s^2, the paper's levels (Q x 10);
#   ekf-chi2-q1e4 and imm-turn: 0.1 and 10 m/s^2, a high level near the turn's lateral
#   acceleration (400 m/s * 3 deg/s = 20.9 m/s^2).
filters:
  - {name: ekf-fixed, kind: ekf, q_policy: fixed}
  - {name: ekf-chi2, kind: ekf, q_policy: chi2_window}            # the paper: L = 5, alpha = 0.01, Q x 10
  - {name: ekf-fading, kind: ekf, q_policy: fading_memory, rho: 0.8}
  - {name: ekf-chi2-q1e4, kind: ekf, q_policy: chi2_window, q_factor: 10000}
  - name: imm
    kind: imm
    models: [{name: quiet, sigma_w_mps2: 0.1}, {name: manoeuvre, sigma_w_mps2: 0.31622776601683794}]
    transition: [[0.95, 0.05], [0.05, 0.95]]
    initial_probabilities: [0.9, 0.1]
  - name: imm-turn
    kind: imm
    models: [{name: quiet, sigma_w_mps2: 0.1}, {name: manoeuvre, sigma_w_mps2: 10}]
    transition: [[0.95, 0.05], [0.05, 0.95]]
    initial_probabilities: [0.9, 0.1]
  - {name: ukf, kind: ukf, q_policy: chi2_window}
# Two trackers built for the turn, on the coordinated-turn (CT) model: the turn rate omega is a
# state (docs/model.md, "Coordinated turn"). One CT model, used two ways: alone, with the
# paper's detector raising its Q (ekf-ct), and as the manoeuvre model of a two-model IMM
# beside the quiet CV model of every other filter here (imm-cv-ct). Its numbers follow
# general rules, but for sigma_w, raised until the failure described below stopped; all were
# checked on a gentler, a later and an opposite turn too (docs/compare.md, "Trackers built for the turn"):
#   turn_rate_noise_dps2 0.3: a "nearly constant" turn rate, drifting by about 1 deg/s (1 sigma)
#     over 10 s; the jump into a turn is the mode switch's and sigma_w's to absorb;
#   sigma_w_mps2 5 (about half a g): the acceleration the turn rate does not explain, at the
#     onset of a turn before omega is found and in speed changes. Less lets the EKF's omega
#     run off: a turn seen nearly head-on (little cross-range motion, a range rate that drops
#     alike for a left and a right turn) can drive omega the wrong way (a traced run: -3 to
#     -8 deg/s against the true +3) and the track off by kilometres. With fixed Q, errors over
#     3 km after the turn's start in 86, 62, 33 and 4 of 100 runs at 0.1, 1, 3 and 5 m/s^2;
#   transition: mean sojourn times of 100 s in straight flight and 20 s in a turn at dt = 1 s
#     (a Markov chain stays tau = dt / (1 - p_ii) on average).
  - {name: ekf-ct, kind: ekf, motion: ct, q_policy: chi2_window, sigma_w_mps2: 5, turn_rate_noise_dps2: 0.3}
  - name: imm-cv-ct
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.1}
      - {name: ct, motion: ct, sigma_w_mps2: 5, turn_rate_noise_dps2: 0.3}
    transition: [[0.99, 0.01], [0.05, 0.95]]
    initial_probabilities: [0.9, 0.1]
# An IMM of CV and a left and a right turn of known rate (docs/model.md, "Coordinated turn"),
# tuned over random turns, not this one (studies/s2-random-turn-imm-cv-lr.yaml; its best.yaml,
# pasted from results/s2-random-turn-imm-cv-lr/).
  - name: imm-cv-lr-tuned
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.006052240976642078}
      - {name: left, sigma_w_mps2: 0.13923329588902122, motion: fixed_turn, turn_rate_dps: -5.289269207307304}
      - {name: right, sigma_w_mps2: 2.528534279607777, motion: fixed_turn, turn_rate_dps: 4.8252471839911735}
    transition:
      - [0.9996833663586906, 0.0002133444893447889, 0.00010328915196466845]
      - [0.0013377039655023955, 0.9486622960344976, 0.05]
      - [0.003087335646461417, 0.05, 0.9469126643535386]
    initial_probabilities: [0.8, 0.1, 0.1]

compare:
  runs: 100
  tradeoff_windows: [3, 5, 10]
  tradeoff_alphas: [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1]
  tradeoff_rhos: [0.8]
