# Scenario 2 of Jahan et al. (Table 1) with its turn drawn anew for every run: when it starts,
# how fast and how far it turns, and which way. Everything else (the target's first leg, the
# UAV radar, the seed, the filters) is s2-compare.yaml's, so the two comparisons read side by
# side: one turn against turns in general. See results/s2-random-turn/compare.md.
schema_version: 1
name: s2-random-turn
description: "Jahan et al., Table 1, scenario 2, with a random turn: start, rate, size and sense drawn per run"
duration_s: 800          # the latest turn ends at 400 + 150 / 1 = 550 s: 250 s after it at least
seed: 2

target:
  initial_range_m: 3000
  initial_bearing_deg: 0
  initial_elevation_deg: 0
  course_deg: 170
  speed_mps: 400
  climb_rate_mps: 0
  maneuvers:
    # Each run draws these from a stream of its own (docs/scenarios.md, "Random fields"); its
    # measurement noise is the same as in s2-compare.yaml's run of the same index.
    - start_s: {uniform: [200, 400]}
      turn_rate_dps: {uniform: [1, 6]}          # s2's is 3: from 7 to 42 m/s^2 of lateral acceleration
      course_change_deg: {uniform: [60, 150]}  # s2's is 125
      direction: {choice: [clockwise, counterclockwise]}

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

# No `reference:`: the paper's Table 2 times are for its one turn, not for these.

# The filters compared on the same seeded runs (radar-ekf compare). Two pairs share their Q
# levels, so the switching rule is all that differs within a pair:
#   ekf-chi2 and imm: 0.1 and 0.1 * sqrt(10) = 0.32 m/s^2, the paper's levels (Q x 10);
#   ekf-chi2-q1e4 and imm-turn: 0.1 and 10 m/s^2, a high level near s2's turn's lateral
#   acceleration (400 m/s * 3 deg/s = 20.9 m/s^2).
# Every filter is tuned as in s2-compare.yaml, for s2's one turn: this file asks whether those
# tunings hold over turns in general, so none is retuned here.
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
# Two IMMs of three models (docs/compare.md, "Trackers built for the turn"): CV with a left and a
# right turn of known rate (Bar-Shalom et al. 2001, sec. 11.7.3), and CV with the CT model and a
# noisy CV model for what neither explains (a speed change, a turn's onset).
  - name: imm-cv-lr
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.1}
      - {name: left, motion: fixed_turn, turn_rate_dps: -3, sigma_w_mps2: 2}
      - {name: right, motion: fixed_turn, turn_rate_dps: 3, sigma_w_mps2: 2}
    transition: [[0.98, 0.01, 0.01], [0.05, 0.9, 0.05], [0.05, 0.05, 0.9]]
    initial_probabilities: [0.8, 0.1, 0.1]
  - name: imm-cv-ct-cv
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.1}
      - {name: ct, motion: ct, sigma_w_mps2: 2, turn_rate_noise_dps2: 0.3}
      - {name: noisy, sigma_w_mps2: 10}
    transition: [[0.98, 0.01, 0.01], [0.04, 0.95, 0.01], [0.05, 0.05, 0.9]]
    initial_probabilities: [0.8, 0.1, 0.1]
# The two above as studies/s2-random-turn-imm-cv-lr.yaml and s2-random-turn-imm-cv-ct-cv.yaml tuned
# them (results/<study>/best.yaml, pasted; tuned on runs 0-99 of this scenario, its first 100:
# their studies' validation runs, 100-299, are the unbiased figures).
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
  - name: imm-cv-ct-cv-tuned
    kind: imm
    models:
      - {name: cv, sigma_w_mps2: 0.0011321186689103912}
      - {name: ct, turn_rate_noise_dps2: 1.3522055686994199, initial_turn_rate_sigma_dps: 24.455587011293527, turn_rate_time_constant_s: 101.39867314812786, sigma_w_mps2: 10.072167438382538, motion: ct}
      - {name: noisy, sigma_w_mps2: 99.57509709424252}
    transition:
      - [0.9992947547668855, 0.0005848160524235725, 0.00012042918069097951]
      - [0.008036040318096174, 0.9819639596819039, 0.01]
      - [0.001461022055844617, 0.05, 0.9485389779441554]
    initial_probabilities: [0.8, 0.1, 0.1]

compare:
  runs: 100
  tradeoff_windows: [3, 5, 10]
  tradeoff_alphas: [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1]
  tradeoff_rhos: [0.8]
