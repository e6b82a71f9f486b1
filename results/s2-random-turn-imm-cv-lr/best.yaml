# radar-ekf tune s2-random-turn-imm-cv-lr: the best of 200 trials on 100 tuning runs of s2-random-turn (first: worst_ratio 2.84). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- name: imm-cv-lr
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.006052240976642078
    motion: cv
  - name: left
    sigma_w_mps2: 0.13923329588902122
    motion: fixed_turn
    turn_rate_dps: -5.289269207307304
  - name: right
    sigma_w_mps2: 2.528534279607777
    motion: fixed_turn
    turn_rate_dps: 4.8252471839911735
  transition:
  - - 0.9996833663586906
    - 0.0002133444893447889
    - 0.00010328915196466845
  - - 0.0013377039655023955
    - 0.9486622960344976
    - 0.05
  - - 0.003087335646461417
    - 0.05
    - 0.9469126643535386
  initial_probabilities:
  - 0.8
  - 0.1
  - 0.1
  flag_probability: 0.5
