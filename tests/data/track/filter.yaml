# A track config: what `radar-ekf track` needs, without any truth (scenario 2's filter).
name: recorded
radar: {sigma_range_m: 10, sigma_bearing_deg: 0.33, sigma_elevation_deg: 0.33}
filter:
  sigma_w_mps2: 0.1
  init: {method: two_point}
detector: {enabled: true, window: 5, alpha: 0.01, q_factor: 10}
