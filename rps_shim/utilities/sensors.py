"""Distance (time-of-flight) sensors and the IMU, magnetometer and encoder models of :mod:`rps`.

Each robot carries K (7 on the GRITSbot) range sensors at body-frame
positions and headings ``distance_sensors_orientation`` (``3 x K``: x, y in m,
heading in rad). A ray starts at the sensor and hits the first of

- the line-segment obstacles (``M x 2 x 2``: start ``[k, 0, :]``, end ``[k, 1, :]``), and
- the other robots, circles of radius ``robot_diameter / 2`` whose centre sits
  ``robot_center_offset`` ahead of each pose along its heading
  (the ``_without_robots`` variant leaves robots out).

The reading is the distance from the sensor (m) with a fractional Gaussian
error (``d (1 + error * n)``, ``n ~ N(0, 1)``, clipped to ``[0, range]``);
with probability ``outlier_prob`` a ray returns a spurious distance uniform
in ``[0, range]`` instead; with probability ``dropout_prob`` it returns no
reading. No reading, like nothing within range, is ``-1``. The random numbers
come from numpy's global state (``np.random``, as the official code), four
arrays of ``K x N`` per call whatever the geometry, so a seeded script draws
the same numbers every time. All of it is vectorised over rays, obstacles
and robots.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rps._checks import check_array, check_obstacles, check_real, describe
from rps.errors import ArgumentError

__all__ = [
    "simulate_distance_sensors",
    "simulate_distance_sensors_without_robots",
]

NO_READING = -1.0


def _rays(poses: np.ndarray, orientation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ray origins and unit directions, each ``2 x K x N`` (sensor k of robot i at ``[:, k, i]``)."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    sx, sy = orientation[0][:, None], orientation[1][:, None]
    origin = np.stack((poses[0] + c * sx - s * sy, poses[1] + s * sx + c * sy))
    heading = poses[2][None, :] + orientation[2][:, None]
    return origin, np.stack((np.cos(heading), np.sin(heading)))


def _segment_hits(origin: np.ndarray, direction: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance along each ray to the nearest segment (inf when none), ``K x N``."""
    if segments.shape[0] == 0:
        return np.full(origin.shape[1:], np.inf)
    o = origin[..., None]  # 2 x K x N x 1
    u = direction[..., None]
    a = segments[:, 0, :].T[:, None, None, :]  # 2 x 1 x 1 x M
    e = (segments[:, 1, :] - segments[:, 0, :]).T[:, None, None, :]
    w = a - o
    den = u[0] * e[1] - u[1] * e[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w[0] * e[1] - w[1] * e[0]) / den
        t = (w[0] * u[1] - w[1] * u[0]) / den
    hit = (den != 0) & (s >= 0) & (t >= 0) & (t <= 1)
    return np.where(hit, s, np.inf).min(axis=-1)


def _circle_hits(origin: np.ndarray, direction: np.ndarray, centres: np.ndarray, radius: float) -> np.ndarray:
    """Distance along each ray to the nearest other robot's circle (inf when none), ``K x N``."""
    n = centres.shape[1]
    if n < 2:
        return np.full(origin.shape[1:], np.inf)
    rel = origin[..., None] - centres[:, None, None, :]  # 2 x K x N(ray's robot) x N(target)
    b = direction[0][..., None] * rel[0] + direction[1][..., None] * rel[1]
    c = rel[0] ** 2 + rel[1] ** 2 - radius**2
    disc = b * b - c
    root = np.sqrt(np.where(disc >= 0, disc, 0.0))
    near, far = -b - root, -b + root
    # A sensor inside another robot's circle reads 0.
    dist = np.where(near >= 0, near, np.where(far >= 0, 0.0, np.inf))
    dist = np.where(disc >= 0, dist, np.inf)
    own = np.eye(n, dtype=bool)[None, :, :]
    return np.where(own, np.inf, dist).min(axis=-1)


def _true_distances(poses, obstacles, orientation, robot_diameter, robot_center_offset, with_robots):
    origin, direction = _rays(poses, orientation)
    d = _segment_hits(origin, direction, obstacles)
    if with_robots:
        centres = poses[:2] + robot_center_offset * np.vstack((np.cos(poses[2]), np.sin(poses[2])))
        d = np.minimum(d, _circle_hits(origin, direction, centres, robot_diameter / 2))
    return d, origin, direction


def _noisy(d: np.ndarray, rng_range: float, error: float, dropout: float, outlier: float) -> np.ndarray:
    """Apply the error, outlier and dropout model; ``d`` holds true distances (inf: no hit)."""
    shape = d.shape
    noise = np.random.standard_normal(shape)
    u_out, u_val, u_drop = np.random.random_sample(shape), np.random.random_sample(shape), np.random.random_sample(shape)
    hit = d <= rng_range
    out = np.where(hit, np.clip(np.where(hit, d, 0.0) * (1.0 + error * noise), 0.0, rng_range), NO_READING)
    out = np.where(u_out < outlier, u_val * rng_range, out)
    return np.where(u_drop < dropout, NO_READING, out)


def _check_all(
    poses,
    obstacles,
    distance_sensors_orientation,
    robot_diameter,
    robot_center_offset,
    distance_sensor_range,
    distance_sensor_error,
    distance_sensor_dropout_prob,
    distance_sensor_outlier_prob,
) -> tuple:
    poses = check_array("poses", poses, (3, None))
    obstacles = check_obstacles("obstacles", obstacles)
    if not isinstance(distance_sensors_orientation, np.ndarray) or distance_sensors_orientation.ndim != 2:
        raise ArgumentError(
            f"distance_sensors_orientation: expected an ndarray of shape (3, K), got {describe(distance_sensors_orientation)}"
        )
    orientation = check_array("distance_sensors_orientation", distance_sensors_orientation, (3, None), dim_names=("K",))
    return (
        poses,
        obstacles,
        orientation,
        check_real("robot_diameter", robot_diameter, 0.0),
        check_real("robot_center_offset", robot_center_offset),
        check_real("distance_sensor_range", distance_sensor_range, 0.0, strict_low=True),
        check_real("distance_sensor_error", distance_sensor_error, 0.0),
        check_real("distance_sensor_dropout_prob", distance_sensor_dropout_prob, 0.0, 1.0),
        check_real("distance_sensor_outlier_prob", distance_sensor_outlier_prob, 0.0, 1.0),
    )


def _measure(
    poses: np.ndarray,
    obstacles: Any,
    orientation: np.ndarray,
    robot_diameter: float,
    robot_center_offset: float,
    rng_range: float,
    error: float,
    dropout: float,
    outlier: float,
    with_robots: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Readings and their end points, for already checked arguments (used by the Robotarium each step).

    Returns
    -------
    distances : numpy.ndarray
        ``K x N`` (m, ``-1`` for no reading).
    endpoints : numpy.ndarray
        ``2 x K x N`` world coordinates of each reading's end point (m; NaN for no reading).
    """
    d, origin, direction = _true_distances(poses, obstacles, orientation, robot_diameter, robot_center_offset, with_robots)
    readings = _noisy(d, rng_range, error, dropout, outlier)
    valid = readings >= 0
    endpoints = np.where(valid[None], origin + direction * np.where(valid, readings, 0.0)[None], np.nan)
    return readings, endpoints


def simulate_distance_sensors(
    poses,
    obstacles,
    distance_sensors_orientation,
    robot_diameter,
    robot_center_offset,
    distance_sensor_range,
    distance_sensor_error,
    distance_sensor_dropout_prob,
    distance_sensor_outlier_prob,
) -> np.ndarray:
    """Simulate every robot's range sensors against the obstacles and the other robots.

    Parameters
    ----------
    poses : numpy.ndarray
        ``3 x N`` poses (m, rad).
    obstacles : numpy.ndarray or None
        ``M x 2 x 2`` line segments (m); None or empty for none.
    distance_sensors_orientation : numpy.ndarray
        ``3 x K`` body-frame sensor x, y (m) and heading (rad).
    robot_diameter : float
        Diameter of the robots' circles (m).
    robot_center_offset : float
        Distance of each circle's centre ahead of the pose (m).
    distance_sensor_range : float
        Largest distance read (m), > 0.
    distance_sensor_error : float
        Fractional standard deviation of a reading, >= 0.
    distance_sensor_dropout_prob, distance_sensor_outlier_prob : float
        Probabilities in ``[0, 1]`` of no reading and of a spurious reading.

    Returns
    -------
    numpy.ndarray
        ``K x N`` float64 readings (m), ``-1`` where nothing is within range
        or the reading dropped out.
    """
    args = _check_all(
        poses,
        obstacles,
        distance_sensors_orientation,
        robot_diameter,
        robot_center_offset,
        distance_sensor_range,
        distance_sensor_error,
        distance_sensor_dropout_prob,
        distance_sensor_outlier_prob,
    )
    return _measure(*args, with_robots=True)[0]


def simulate_distance_sensors_without_robots(
    poses,
    obstacles,
    distance_sensors_orientation,
    robot_diameter,
    robot_center_offset,
    distance_sensor_range,
    distance_sensor_error,
    distance_sensor_dropout_prob,
    distance_sensor_outlier_prob,
) -> np.ndarray:
    """:func:`simulate_distance_sensors` against the obstacles only (robots are transparent).

    Same parameters and return; ``robot_diameter`` and ``robot_center_offset``
    are checked but unused.
    """
    args = _check_all(
        poses,
        obstacles,
        distance_sensors_orientation,
        robot_diameter,
        robot_center_offset,
        distance_sensor_range,
        distance_sensor_error,
        distance_sensor_dropout_prob,
        distance_sensor_outlier_prob,
    )
    return _measure(*args, with_robots=False)[0]
