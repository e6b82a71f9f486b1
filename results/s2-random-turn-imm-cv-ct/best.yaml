# radar-ekf tune s2-random-turn-imm-cv-ct: the best of 200 trials on 100 tuning runs of s2-random-turn (first: worst_ratio 3.3). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- name: imm-cv-ct
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.016668979001591686
    motion: cv
  - turn_rate_noise_dps2: 0.5916491253803957
    initial_turn_rate_sigma_dps: 3.7506789465039962
    name: ct
    sigma_w_mps2: 8.121308190500123
    motion: ct
  transition:
  - - 0.999199450943333
    - 0.0008005490566670295
  - - 0.010036305513362383
    - 0.9899636944866376
  initial_probabilities:
  - 0.9
  - 0.1
  flag_probability: 0.5
