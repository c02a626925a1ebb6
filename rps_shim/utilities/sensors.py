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

import numpy as np
from rps._checks import check_matrix, check_real_number
from rps.utilities._range_sensors import as_obstacles, noisy_readings, true_distances

__all__ = [
    "simulate_distance_sensors",
    "simulate_distance_sensors_without_robots",
]

def _check_all(poses, obstacles, orientation, rng_range, error, dropout, outlier) -> tuple:
    poses = check_matrix("poses", poses, min_rows=3)[:3]
    orientation = check_matrix("distance_sensors_orientation", orientation, min_rows=3)
    return (
        poses,
        as_obstacles(obstacles),
        orientation,
        check_real_number("distance_sensor_range", rng_range),
        check_real_number("distance_sensor_error", error),
        check_real_number("distance_sensor_dropout_prob", dropout),
        check_real_number("distance_sensor_outlier_prob", outlier),
    )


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
    d = true_distances(poses, obstacles, orientation, rng_range, robots)
    return noisy_readings(d, rng_range, error, dropout, outlier)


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
    d = true_distances(poses, obstacles, orientation, rng_range, None)
    return noisy_readings(d, rng_range, error, dropout, outlier)
