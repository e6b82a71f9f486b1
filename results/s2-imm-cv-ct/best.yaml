# radar-ekf tune s2-imm-cv-ct: the best of 200 trials on 100 tuning runs of s2-compare (first: worst_ratio 3.28). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- name: imm-cv-ct
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.005076733801629478
    motion: cv
  - turn_rate_noise_dps2: 0.3265276945952734
    initial_turn_rate_sigma_dps: 23.808207559650555
    name: ct
    sigma_w_mps2: 4.354824857757867
    motion: ct
  transition:
  - - 0.9970295634799109
    - 0.0029704365200890685
  - - 0.0033320890605691034
    - 0.9966679109394309
  initial_probabilities:
  - 0.9
  - 0.1
  flag_probability: 0.5
