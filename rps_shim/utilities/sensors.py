"""Distance (time-of-flight) sensors of :mod:`rps`, as the official V2 simulates them.

Each robot carries K (7 on the GRITSbot) range sensors at body-frame
positions and headings ``distance_sensors_orientation`` (``3 x K``: x, y in m,
heading in rad). A ray of length ``distance_sensor_range`` starts at the
sensor and stops at the nearest of

- the line-segment obstacles (``M x 2 x 2``: start ``[k, 0, :]``, end ``[k, 1, :]``), and
- (:func:`simulate_distance_sensors` only) the other robots, circles of
  diameter ``robot_diameter``.

In :func:`simulate_distance_sensors` every pose is first moved
``robot_center_offset`` ahead along its heading, and both the sensors and the
circles are placed from the moved poses (as the official does).

Geometry, as the official: a segment counts where the ray and segment
parameters are both in ``[0, 1]`` and they are not parallel (``|cross| >=
1e-10``); a circle counts when its centre projects onto the ray within its
length, the ray passes within the radius, and the entry point is at or
ahead of the sensor (a sensor inside another robot does not see it).

Noise, drawn from numpy's global ``np.random`` exactly in the official's
order: robot by robot, sensor by sensor, for the rays that hit something
only, one ``rand()`` for dropout (``-1``), if kept one ``rand()`` for an
outlier (then ``uniform(0, range)``), else one ``randn()`` for the reading
``clip(d + error * d * randn(), 0, range)``. Rays that hit nothing read
``-1`` and draw nothing. The draws are scalar calls in sequence, so the
legacy Gaussian's cached second value is used where the official uses it.
The geometry is vectorised; only the draws loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rps._checks import check_matrix, check_real_number, describe
from rps.errors import ArgumentError

__all__ = [
    "simulate_distance_sensors",
    "simulate_distance_sensors_without_robots",
]

NO_READING = -1.0
#: Below this |ray x segment| the official takes the two as parallel (no hit).
_PARALLEL = 1e-10


def _rays(poses: np.ndarray, orientation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sensor positions and unit ray directions, each ``2 x K x N`` (sensor k of robot i at ``[:, k, i]``)."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    sx, sy = orientation[0][:, None], orientation[1][:, None]
    origin = np.stack((c * sx - s * sy + poses[0], s * sx + c * sy + poses[1]))
    heading = poses[2][None, :] + orientation[2][:, None]
    return origin, np.stack((np.cos(heading), np.sin(heading)))


def _segment_hits(start: np.ndarray, ray: np.ndarray, segments: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Nearest of ``limit`` and the distances to the segments hit by each ray (``ray`` is end minus start)."""
    if segments.shape[0] == 0:
        return limit
    p = start[..., None]  # 2 x K x N x 1
    r = ray[..., None]
    a = segments[:, 0, :].T[:, None, None, :]  # 2 x 1 x 1 x M
    e = (segments[:, 1, :] - segments[:, 0, :]).T[:, None, None, :]
    cross = r[0] * e[1] - r[1] * e[0]
    w = a - p
    parallel = np.abs(cross) < _PARALLEL
    safe = np.where(parallel, 1.0, cross)
    t = (w[0] * e[1] - w[1] * e[0]) / safe
    u = (w[0] * r[1] - w[1] * r[0]) / safe
    hit = ~parallel & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    # The distance from the start to start + t ray, as the official measures it.
    hx, hy = (p[0] + t * r[0]) - p[0], (p[1] + t * r[1]) - p[1]
    dist = np.where(hit, np.sqrt(hx * hx + hy * hy), np.inf)
    return np.minimum(limit, dist.min(axis=-1))


def _circle_hits(
    start: np.ndarray, ray: np.ndarray, centres: np.ndarray, radius: float, limit: np.ndarray
) -> np.ndarray:
    """Nearest of ``limit`` and the distances to the other robots' circles hit by each ray."""
    n = centres.shape[1]
    if n < 2:
        return limit
    length = np.sqrt(ray[0] ** 2 + ray[1] ** 2)  # K x N
    ux, uy = ray[0] / length, ray[1] / length
    # Axes: K x N (the ray's robot) x N (the other robot).
    tx = centres[0][None, None, :] - start[0][..., None]
    ty = centres[1][None, None, :] - start[1][..., None]
    proj = tx * ux[..., None] + ty * uy[..., None]
    along = (proj >= 0) & (proj <= length[..., None])
    cx = start[0][..., None] + proj * ux[..., None] - centres[0][None, None, :]
    cy = start[1][..., None] + proj * uy[..., None] - centres[1][None, None, :]
    perp = np.sqrt(cx * cx + cy * cy)
    inside = along & (perp <= radius)
    dist = proj - np.sqrt(np.where(inside, radius**2 - perp**2, 0.0))
    ok = inside & (dist >= 0)
    ok &= ~np.eye(n, dtype=bool)[None, :, :]
    return np.minimum(limit, np.where(ok, dist, np.inf).min(axis=-1))


def _true_distances(
    poses: np.ndarray,
    obstacles: np.ndarray,
    orientation: np.ndarray,
    rng_range: float,
    robots: tuple[float, float] | None,
) -> np.ndarray:
    """Noise-free distance of each ray, ``K x N`` (``rng_range`` where it hits nothing nearer)."""
    if robots is not None:
        diameter, offset = robots
        poses = poses.copy()
        poses[:2] += offset * np.array([np.cos(poses[2]), np.sin(poses[2])])
    start, direction = _rays(poses, orientation)
    ray = (start + rng_range * direction) - start
    d = np.full(start.shape[1:], rng_range)
    d = _segment_hits(start, ray, obstacles, d)
    if robots is not None:
        d = _circle_hits(start, ray, poses[:2], diameter / 2, d)
    return d


def _noisy(d: np.ndarray, rng_range: float, error: float, dropout: float, outlier: float) -> np.ndarray:
    """Readings from the true distances ``d`` (``K x N``), drawing as the official, robot-major."""
    out = np.full(d.shape, NO_READING)
    rand, randn, uniform = np.random.rand, np.random.randn, np.random.uniform
    by_robot = d.T.tolist()
    for i, j in np.argwhere(d.T < rng_range).tolist():  # (robot, sensor) in robot-major order
        if rand() < dropout:
            continue
        if rand() < outlier:
            out[j, i] = uniform(0, rng_range)
        else:
            true = by_robot[i][j]
            # clip to [0, range] (max/min: the same value as np.clip on a finite scalar, 10x faster)
            out[j, i] = min(max(true + error * true * randn(), 0.0), rng_range)
    return out


def _endpoints(poses: np.ndarray, orientation: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """World end points of the readings from the (unmoved) poses, ``2 x K x N``; NaN where no reading."""
    origin, direction = _rays(poses, orientation)
    valid = readings >= 0
    return np.where(valid[None], origin + readings[None] * direction, np.nan)


def _obstacles(value: Any) -> np.ndarray:
    """Obstacles as ``(M, 2, 2)`` float64; None or any empty array (the official skips them) as none."""
    if value is None:
        return np.zeros((0, 2, 2))
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "biuf":
        raise ArgumentError(f"obstacles: expected None or an ndarray of shape (M, 2, 2), got {describe(value)}")
    if value.size == 0:
        return np.zeros((0, 2, 2))
    if value.ndim != 3 or value.shape[1:] != (2, 2):
        raise ArgumentError(f"obstacles: expected an ndarray of shape (M, 2, 2), got {describe(value)}")
    return value.astype(np.float64)


def _check_all(poses, obstacles, orientation, rng_range, error, dropout, outlier) -> tuple:
    poses = check_matrix("poses", poses, min_rows=3)[:3]
    orientation = check_matrix("distance_sensors_orientation", orientation, min_rows=3)
    return (
        poses,
        _obstacles(obstacles),
        orientation,
        check_real_number("distance_sensor_range", rng_range),
        check_real_number("distance_sensor_error", error),
        check_real_number("distance_sensor_dropout_prob", dropout),
        check_real_number("distance_sensor_outlier_prob", outlier),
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
        ``K x N`` (m, ``-1`` for no reading), as :func:`simulate_distance_sensors`.
    endpoints : numpy.ndarray
        ``2 x K x N`` world coordinates of each reading's end point (m; NaN for
        no reading), from the sensors of the unmoved poses, as the official's
        Robotarium computes them for drawing.
    """
    robots = (robot_diameter, robot_center_offset) if with_robots else None
    d = _true_distances(poses, _obstacles(obstacles), orientation, rng_range, robots)
    readings = _noisy(d, rng_range, error, dropout, outlier)
    return readings, _endpoints(poses, orientation, readings)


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
        How far ahead of each pose its circle and sensors are placed (m).
    distance_sensor_range : float
        Ray length (m); a reading is below it.
    distance_sensor_error : float
        Fractional standard deviation of a reading.
    distance_sensor_dropout_prob, distance_sensor_outlier_prob : float
        Probabilities of no reading and of a spurious reading (uniform in ``[0, range]``).

    Returns
    -------
    numpy.ndarray
        ``K x N`` float64 readings (m), ``-1`` where nothing is within range
        or the reading dropped out.
    """
    poses, obstacles, orientation, rng_range, error, dropout, outlier = _check_all(
        poses,
        obstacles,
        distance_sensors_orientation,
        distance_sensor_range,
        distance_sensor_error,
        distance_sensor_dropout_prob,
        distance_sensor_outlier_prob,
    )
    robots = (
        check_real_number("robot_diameter", robot_diameter),
        check_real_number("robot_center_offset", robot_center_offset),
    )
    d = _true_distances(poses, obstacles, orientation, rng_range, robots)
    return _noisy(d, rng_range, error, dropout, outlier)


def simulate_distance_sensors_without_robots(
    poses,
    obstacles,
    distance_sensors_orientation,
    distance_sensor_range,
    distance_sensor_error,
    distance_sensor_dropout_prob,
    distance_sensor_outlier_prob,
) -> np.ndarray:
    """:func:`simulate_distance_sensors` against the obstacles only, sensors placed from the poses as given.

    The official's signature: no ``robot_diameter`` or ``robot_center_offset``.
    Same return and draws (for the rays that hit an obstacle).
    """
    poses, obstacles, orientation, rng_range, error, dropout, outlier = _check_all(
        poses,
        obstacles,
        distance_sensors_orientation,
        distance_sensor_range,
        distance_sensor_error,
        distance_sensor_dropout_prob,
        distance_sensor_outlier_prob,
    )
    d = _true_distances(poses, obstacles, orientation, rng_range, None)
    return _noisy(d, rng_range, error, dropout, outlier)
