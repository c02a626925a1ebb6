"""State estimation: dead reckoning and an extended Kalman filter on the robots' own sensors."""

__all__ = ["dead_reckoning", "extended_kalman_filter"]
