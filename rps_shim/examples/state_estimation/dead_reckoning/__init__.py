"""Dead reckoning: integrate wheel encoders (and the IMU's heading) into a pose estimate."""

__all__ = ["dead_reckoning"]
