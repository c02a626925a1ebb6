"""The range-sensor geometry and noise of :mod:`rps.utilities.sensors`, for checked arguments.

The public functions of ``rps.utilities.sensors`` check their arguments and
call these; the Robotarium's ``step()`` calls :func:`measure` directly (its
arguments are its own constants and poses), which also returns the end
points it draws. The model is described in ``rps.utilities.sensors``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rps._checks import describe
from rps.errors import ArgumentError

__all__ = [
    "NO_READING",
    "as_obstacles",
    "rays",
    "segment_hits",
    "circle_hits",
    "true_distances",
    "noisy_readings",
    "endpoints",
    "measure",
]

NO_READING = -1.0
#: Below this |ray x segment| the official takes the two as parallel (no hit).
_PARALLEL = 1e-10


def as_obstacles(value: Any) -> np.ndarray:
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


def rays(poses: np.ndarray, orientation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sensor positions and unit ray directions, each ``2 x K x N`` (sensor k of robot i at ``[:, k, i]``)."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    sx, sy = orientation[0][:, None], orientation[1][:, None]
    origin = np.stack((c * sx - s * sy + poses[0], s * sx + c * sy + poses[1]))
    heading = poses[2][None, :] + orientation[2][:, None]
    return origin, np.stack((np.cos(heading), np.sin(heading)))


def segment_hits(start: np.ndarray, ray: np.ndarray, segments: np.ndarray, limit: np.ndarray) -> np.ndarray:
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


def circle_hits(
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


def true_distances(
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
    start, direction = rays(poses, orientation)
    ray = (start + rng_range * direction) - start
    d = np.full(start.shape[1:], rng_range)
    d = segment_hits(start, ray, obstacles, d)
    if robots is not None:
        d = circle_hits(start, ray, poses[:2], diameter / 2, d)
    return d


def noisy_readings(d: np.ndarray, rng_range: float, error: float, dropout: float, outlier: float) -> np.ndarray:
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


def endpoints(poses: np.ndarray, orientation: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """World end points of the readings from the (unmoved) poses, ``2 x K x N``; NaN where no reading."""
    origin, direction = rays(poses, orientation)
    valid = readings >= 0
    return np.where(valid[None], origin + readings[None] * direction, np.nan)


def measure(
    poses: np.ndarray,
    obstacles: np.ndarray,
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
    d = true_distances(poses, obstacles, orientation, rng_range, robots)
    readings = noisy_readings(d, rng_range, error, dropout, outlier)
    return readings, endpoints(poses, orientation, readings)
