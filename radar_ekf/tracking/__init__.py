"""Many targets: what a tracker of unlabelled scans decides, engine-agnostic, so that both
engines of filters/ make the same decisions from it (as they do from filters/detector.py): the
life of a track (``logic``: started, confirmed by M of N or by its score, deleted), where tracks
start (``initiation``: two detections under a speed bound) and global nearest neighbour's
assignment of a scan (``gnn``: its costs and the settings a tracker of a picture is given)."""
