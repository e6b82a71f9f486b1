# radar-ekf tune flights-imm-cv-lr: the best of 200 trials on 100 tuning runs of flights-compare (first: worst_ratio 1.69). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- max_speed_mps: 350.0
  name: imm-cv-lr
  kind: imm
  models:
  - name: cv
    sigma_w_mps2: 0.06082323271760872
    motion: cv
  - name: left
    sigma_w_mps2: 1.913796320950349
    motion: fixed_turn
    turn_rate_dps: -2.269715225883009
  - name: right
    sigma_w_mps2: 2.0254304968211896
    motion: fixed_turn
    turn_rate_dps: 5.741611630833992
  transition:
  - - 0.9948291325549474
    - 0.004526922945388974
    - 0.0006439444996636104
  - - 0.12440071255051319
    - 0.8255992874494869
    - 0.05
  - - 0.23144318500196595
    - 0.05
    - 0.718556814998034
  initial_probabilities:
  - 0.8
  - 0.1
  - 0.1
  flag_probability: 0.5
