# radar-ekf tune s2-random-turn-imm-cv-ct: the best of 200 trials on 100 tuning runs of s2-random-turn (first: worst_ratio 3.28). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- name: imm-cv-ct
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.0027744693875862395
    motion: cv
  - turn_rate_noise_dps2: 0.7404726813437034
    initial_turn_rate_sigma_dps: 19.198320225895376
    name: ct
    sigma_w_mps2: 9.19425569927506
    motion: ct
  transition:
  - - 0.9996731810533284
    - 0.00032681894667166916
  - - 0.042683461368199074
    - 0.9573165386318009
  initial_probabilities:
  - 0.9
  - 0.1
  flag_probability: 0.5
