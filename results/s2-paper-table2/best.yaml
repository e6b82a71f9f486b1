# radar-ekf tune s2-paper-table2: the best of 200 trials on 100 tuning runs of s2 (first: reference 2.06). Paste these keys into a scenario: the entries into its filters: list, a filter: or detector: section in place of its own.
filters:
- name: ekf-chi2
  q_policy: chi2_window
  kind: ekf
  motion: cv
filter:
  sigma_w_mps2: 0.12747289906232545
  init:
    method: assumed
    assumed_speed_mps: 579.4542308020704
    assumed_course_deg: 82.04709270742937
    assumed_climb_rate_mps: 0.0
    sigma_speed_mps: 1.017154264453063
    sigma_course_deg: 0.7388870502381597
    sigma_climb_rate_mps: 10.0
  observer_sigma_m: 0.0
