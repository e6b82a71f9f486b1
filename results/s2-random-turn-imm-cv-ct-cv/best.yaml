# radar-ekf tune s2-random-turn-imm-cv-ct-cv: the best of 200 trials on 100 tuning runs of s2-random-turn (first: worst_ratio 3.81). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- name: imm-cv-ct-cv
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.0011321186689103912
    motion: cv
  - turn_rate_noise_dps2: 1.3522055686994199
    initial_turn_rate_sigma_dps: 24.455587011293527
    turn_rate_time_constant_s: 101.39867314812786
    name: ct
    sigma_w_mps2: 10.072167438382538
    motion: ct
  - name: noisy
    sigma_w_mps2: 99.57509709424252
    motion: cv
  transition:
  - - 0.9992947547668855
    - 0.0005848160524235725
    - 0.00012042918069097951
  - - 0.008036040318096174
    - 0.9819639596819039
    - 0.01
  - - 0.001461022055844617
    - 0.05
    - 0.9485389779441554
  initial_probabilities:
  - 0.8
  - 0.1
  - 0.1
  flag_probability: 0.5
