"""How paris-cdg.json.gz was cut from the shared three-hour sample (README.md): one hour,
13:00 to 14:00 UTC on 7 October 2021, of every aircraft reported within 125 km of
Paris-Charles de Gaulle's radar, every second report of each aircraft (about 2 s apart: the
radar scans every 4 s), the columns the truth reads and ADS-B's ground flag. Nothing else is
changed: the transmission errors, the missing altitudes and the aircraft on the ground stay.

    python data/air-pictures/cut_paris.py /path/to/paris.json.gz data/air-pictures/paris-cdg.json.gz
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd

SITE = (49.0097, 2.5479)  # deg: Paris-Charles de Gaulle's aerodrome reference point
RADIUS_KM = 125.0
COLUMNS = ["timestamp", "icao24", "callsign", "latitude", "longitude", "altitude", "onground", "groundspeed",
           "track", "vertical_rate"]  # fmt: skip


def main(source: str, target: str) -> int:
    frame = pd.read_json(source)
    frame["timestamp"] = pd.to_datetime(frame["timestamp"])
    start = pd.Timestamp("2021-10-07 13:00:00")
    window = frame[(frame["timestamp"] >= start) & (frame["timestamp"] < start + pd.Timedelta(hours=1))]
    north = (window["latitude"] - SITE[0]) * 111.2
    east = (window["longitude"] - SITE[1]) * 111.2 * np.cos(np.radians(SITE[0]))
    near = window[np.hypot(north, east) < RADIUS_KM].sort_values(["timestamp", "icao24"], kind="stable")
    kept = near[near.groupby("icao24").cumcount() % 2 == 0][COLUMNS].copy()
    kept["timestamp"] = kept["timestamp"].dt.strftime("%Y-%m-%d %H:%M:%S")
    kept.to_json(target, orient="records", compression="gzip")
    print(f"{len(kept)} reports of {kept['icao24'].nunique()} aircraft written to {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], sys.argv[2]))
