"""Extended Kalman filter for a unicycle robot: encoder prediction, GPS / gyro / orientation / beacon updates."""

__all__ = ["uni_ekf", "ekf_experiment"]
