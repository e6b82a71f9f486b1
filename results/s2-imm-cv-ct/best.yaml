# radar-ekf tune s2-imm-cv-ct: the best of 200 trials on 100 tuning runs of s2-compare (first: worst_ratio 3.19). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- name: imm-cv-ct
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.0010715113053515368
    motion: cv
  - turn_rate_noise_dps2: 0.32097796415936614
    initial_turn_rate_sigma_dps: 11.316434577323037
    name: ct
    sigma_w_mps2: 4.280742338151441
    motion: ct
  transition:
  - - 0.9988661638485437
    - 0.001133836151456396
  - - 0.007311257550884356
    - 0.9926887424491156
  initial_probabilities:
  - 0.9
  - 0.1
  flag_probability: 0.5
