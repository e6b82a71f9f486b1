"""Many targets: the life of a track (``logic``: started, confirmed by M of N or by its score,
deleted), for trackers that take a scan of unlabelled detections."""
