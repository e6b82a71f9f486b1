# radar-ekf tune flights-imm-cv-ct-cv: the best of 200 trials on 100 tuning runs of flights-compare (first: worst_ratio 1.74). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- max_speed_mps: 350.0
  name: imm-cv-ct-cv
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.017371968164394094
    motion: cv
  - turn_rate_noise_dps2: 0.07083843184945857
    initial_turn_rate_sigma_dps: 9.591011731348255
    turn_rate_time_constant_s: 819.7924610696252
    name: ct
    sigma_w_mps2: 1.5920499282800815
    motion: ct
  - name: noisy
    sigma_w_mps2: 1.0127198432503184
    motion: cv
  transition:
  - - 0.9756227359720127
    - 0.016071979159437873
    - 0.008305284868549504
  - - 0.012647718459580388
    - 0.9373522815404196
    - 0.05
  - - 0.05495273531302955
    - 0.05
    - 0.8950472646869705
  initial_probabilities:
  - 0.8
  - 0.1
  - 0.1
  flag_probability: 0.5
