"""Filter engines. ``filterpy_ekf`` is the reference (filterpy's ExtendedKalmanFilter)."""
