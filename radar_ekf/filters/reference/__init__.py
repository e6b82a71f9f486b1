"""The reference engine: filterpy's filters driven with our models (``ekf``: the
ExtendedKalmanFilter with the adaptive-Q hook; ``imm``: an IMM of those EKFs; ``ukf``:
filterpy's UnscentedKalmanFilter). The only package that imports filterpy."""
