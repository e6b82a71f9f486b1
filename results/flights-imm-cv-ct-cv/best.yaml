# radar-ekf tune flights-imm-cv-ct-cv: the best of 200 trials on 100 tuning runs of flights-compare (first: worst_ratio 1.66). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- max_speed_mps: 350.0
  max_climb_rate_mps: 40.0
  restart_after_s: 30.0
  name: imm-cv-ct-cv
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.3912477821500788
    motion: cv
  - turn_rate_noise_dps2: 0.15984627392007308
    initial_turn_rate_sigma_dps: 3.0315405758353995
    turn_rate_time_constant_s: 180.2217174643998
    name: ct
    sigma_w_mps2: 1.2648157147990076
    motion: ct
  - name: noisy
    sigma_w_mps2: 3.612110447348307
    motion: cv
  transition:
  - - 0.9680295953135601
    - 0.024596594602717778
    - 0.007373810083722041
  - - 0.04049707574855457
    - 0.9095029242514454
    - 0.05
  - - 0.005748970783920922
    - 0.05
    - 0.9442510292160791
  initial_probabilities:
  - 0.8
  - 0.1
  - 0.1
  flag_probability: 0.5
