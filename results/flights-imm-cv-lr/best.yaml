# radar-ekf tune flights-imm-cv-lr: the best of 200 trials on 100 tuning runs of flights-compare (first: worst_ratio 1.65). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- max_speed_mps: 350.0
  max_climb_rate_mps: 40.0
  restart_after_s: 30.0
  name: imm-cv-lr
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.014527378782550854
    motion: cv
  - name: left
    sigma_w_mps2: 1.4656823780009822
    motion: fixed_turn
    turn_rate_dps: -2.9863404322702167
  - name: right
    sigma_w_mps2: 2.6730275939235226
    motion: fixed_turn
    turn_rate_dps: 3.7580226294084653
  transition:
  - - 0.9930101837525981
    - 0.00534398941503265
    - 0.0016458268323693169
  - - 0.16965464126229732
    - 0.7803453587377027
    - 0.05
  - - 0.17270683100212406
    - 0.05
    - 0.7772931689978759
  initial_probabilities:
  - 0.8
  - 0.1
  - 0.1
  flag_probability: 0.5
