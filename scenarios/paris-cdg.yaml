# One hour of every aircraft around Paris (ADS-B, OpenSky Network via the traffic library;
# data/air-pictures/README.md) as the targets of an airport surveillance radar at Paris-Charles
# de Gaulle: arrivals and departures of CDG and Orly, overflights, aircraft born and dying
# everywhere. Each aircraft's truth is its smoothed ADS-B track (its reports on the ground and
# its implausible ones left out, truth/air_picture.py); the radar sees it from 0.5 deg up to
# 60 NM. docs/many-targets.md, "An air picture", reads the results.
schema_version: 1
name: paris-cdg
description: "One hour of the Paris air picture from an airport surveillance radar at Charles de Gaulle"
duration_s: 3592          # the hour's scans that have truth (the file ends at 13:59:59 UTC)
seed: 33

air_picture:
  file: ../data/air-pictures/paris-cdg.json.gz   # 13:00-14:00 UTC, 7 October 2021, within 125 km
  start_s: 0                                      # the picture's t = 0 at the file's first report

observer:
  site: {lat_deg: 49.0097, lon_deg: 2.5479, alt_m: 140}   # CDG's reference point, an antenna 20 m up

radar:
  dt_s: 4                   # an airport surveillance radar's rotation (15 rpm)
  sigma_range_m: 50         # about the terminal-area accuracy of EUROCONTROL's radar standard
  sigma_bearing_deg: 0.08   # (SUR.ET1.ST01.1000-STD-01-01); an ASR measures no elevation: the
  sigma_elevation_deg: 0.3  # 3-D model's elevation noise is an assumption, as a 3-D radar's
  p_detect: 0.9
  coverage:
    max_range_m: 111120     # 60 NM
    min_elevation_deg: 0.5
  clutter:
    per_scan: 20            # over the whole region: 0-60 NM, every bearing, 0.5-30 deg
    max_elevation_deg: 30

trackers:
  - name: gnn               # M of N: 3 of 4 to confirm, 3 misses in a row to delete; CV EKF
  - name: jpda
    association: jpda
  - name: gnn-imm           # the crossing's CV-CT IMM per track
    imm:
      models:
        - {name: cv, sigma_w_mps2: 1}
        - {name: ct, sigma_w_mps2: 1, motion: ct}
      transition: [[0.95, 0.05], [0.05, 0.95]]
      initial_probabilities: [0.8, 0.2]
  - name: mht               # the track-oriented MHT: hypotheses over the last 3 scans, its score's logic
    association: mht
  - name: mht-imm           # the MHT with gnn-imm's IMM per hypothesis
    association: mht
    imm:
      models:
        - {name: cv, sigma_w_mps2: 1}
        - {name: ct, sigma_w_mps2: 1, motion: ct}
      transition: [[0.95, 0.05], [0.05, 0.95]]
      initial_probabilities: [0.8, 0.2]
  - name: true-association
    association: truth

compare:
  runs: 20
