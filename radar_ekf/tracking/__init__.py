"""Many targets: what a tracker of unlabelled scans decides, engine-agnostic, so that both
engines of filters/ make the same decisions from it (as they do from filters/detector.py): the
life of a track (``logic``: started, confirmed by M of N or by its score, deleted)."""
