"""Recorded aircraft trajectories as targets: the readers of their formats (``readers``), the
truth they make at the radar's scans (``truth``), the manoeuvres found in it (``maneuvers``)
and where a radar sees them (``coverage``)."""
