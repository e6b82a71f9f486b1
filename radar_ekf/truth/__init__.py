"""The truth of a target, as arrays at the radar's scans: planned legs and turns
(``planned``), the scan grid (``scan_times``), a recorded trajectory (``flight_readers`` for its
formats, ``recorded`` for its smoothed truth with holes) and the manoeuvres found in a truth
(``maneuvers``). Takes a target section and scan times, never the whole scenario."""
