# A track config for measurement files whose scans hold several detections (a radar in
# clutter, docs/clutter.md): scenario 2's radar, a PDAF with a wide gate and a Q that covers
# the 2 g turn, the clutter density estimated scan by scan (the file does not say it).
name: recorded-clutter
radar: {sigma_range_m: 10, sigma_bearing_deg: 0.33, sigma_elevation_deg: 0.33}
filter:
  sigma_w_mps2: 20
  init: {method: two_point}
detector: {enabled: false}
association: {method: pda, gate_probability: 0.9999, clutter_density: estimated}
