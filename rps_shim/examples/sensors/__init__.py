"""Sensors: distance rays, IMU (accelerometer, gyro, magnetometer, orientation) and wheel encoders."""

__all__ = ["sensor_readings", "distance_sensor_avoidance"]
