"""The range-sensor geometry and noise of :mod:`rps.utilities.sensors`, for checked arguments.

The public functions of ``rps.utilities.sensors`` check their arguments and
call these; the Robotarium's ``step()`` calls :func:`measure` directly (its
arguments are its own constants and poses), which also returns the end
points it draws. The model is described in ``rps.utilities.sensors``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from rps._checks import describe
from rps.errors import ArgumentError

__all__ = [
    "NO_READING",
    "Rays",
    "as_obstacles",
    "headings",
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


class Rays(NamedTuple):
    """Every sensor ray of a team, each field ``K x N`` (sensor k of robot i at ``[k, i]``).

    ``x, y``: the sensor's position (m); ``dx, dy``: the ray's unit direction.
    Kept as separate components: the geometry below is a few passes over
    tiny arrays, where stacking them costs as much as the arithmetic.
    """

    x: np.ndarray
    y: np.ndarray
    dx: np.ndarray
    dy: np.ndarray


def headings(poses: np.ndarray, orientation: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(c, s, dx, dy)``: cos/sin of the robots' headings (``N``) and their rays' unit directions (``K x N``)."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    heading = poses[2][None, :] + orientation[2][:, None]
    return c, s, np.cos(heading), np.sin(heading)


def _origins(
    px: np.ndarray, py: np.ndarray, c: np.ndarray, s: np.ndarray, orientation: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Sensor positions ``K x N`` of robots at ``(px, py)`` with heading cosines/sines ``c, s``."""
    sx, sy = orientation[0][:, None], orientation[1][:, None]
    return c * sx - s * sy + px, s * sx + c * sy + py


def segment_hits(start: tuple, ray: tuple, segments: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Nearest of ``limit`` and the distances to the segments hit by each ray.

    ``start`` and ``ray`` (end minus start) are ``(x, y)`` pairs of ``K x N`` arrays; ``segments`` ``(M, 2, 2)``.
    """
    if segments.shape[0] == 0:
        return limit
    p0, p1 = start[0][..., None], start[1][..., None]  # K x N x 1
    r0, r1 = ray[0][..., None], ray[1][..., None]
    a0, a1 = segments[:, 0, 0], segments[:, 0, 1]  # M: broadcast along the last axis
    e0, e1 = segments[:, 1, 0] - a0, segments[:, 1, 1] - a1
    cross = r0 * e1 - r1 * e0
    w0, w1 = a0 - p0, a1 - p1
    parallel = np.abs(cross) < _PARALLEL
    safe = np.where(parallel, 1.0, cross)
    t = (w0 * e1 - w1 * e0) / safe
    u = (w0 * r1 - w1 * r0) / safe
    hit = ~parallel & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    # The distance from the start to start + t ray, as the official measures it.
    hx, hy = (p0 + t * r0) - p0, (p1 + t * r1) - p1
    dist = np.where(hit, np.sqrt(hx * hx + hy * hy), np.inf)
    return np.minimum(limit, dist.min(axis=-1))


def circle_hits(start: tuple, ray: tuple, centres: np.ndarray, radius: float, limit: np.ndarray) -> np.ndarray:
    """Nearest of ``limit`` and the distances to the other robots' circles hit by each ray (pairs as above)."""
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
    return _distances(poses, *headings(poses, orientation), obstacles, orientation, rng_range, robots)


def _distances(poses, c, s, dx, dy, obstacles, orientation, rng_range, robots) -> np.ndarray:
    """:func:`true_distances` from the headings' ``c, s`` and the rays' directions ``dx, dy``."""
    px, py = poses[0], poses[1]
    if robots is not None:
        # The robots' circles are centred ahead of their poses, and so are their sensors.
        diameter, offset = robots
        px, py = px + offset * c, py + offset * s
    x, y = _origins(px, py, c, s, orientation)
    ray = ((x + rng_range * dx) - x, (y + rng_range * dy) - y)
    d = np.full(x.shape, rng_range)
    d = segment_hits((x, y), ray, obstacles, d)
    if robots is not None:
        d = circle_hits((x, y), ray, np.stack((px, py)), diameter / 2, d)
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


def endpoints(ray: Rays, readings: np.ndarray) -> np.ndarray:
    """World end points of the readings along ``ray`` (the unmoved poses' rays), ``2 x K x N``; NaN where none."""
    valid = readings >= 0
    out = np.full((2,) + readings.shape, np.nan)
    np.add(ray.x, readings * ray.dx, out=out[0], where=valid)
    np.add(ray.y, readings * ray.dy, out=out[1], where=valid)
    return out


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
    # One trigonometric pass serves both: the readings' rays start ahead of the poses (the
    # robots' centres), the drawn end points from the poses themselves, along the same directions.
    c, s, dx, dy = headings(poses, orientation)
    d = _distances(poses, c, s, dx, dy, obstacles, orientation, rng_range, robots)
    readings = noisy_readings(d, rng_range, error, dropout, outlier)
    return readings, endpoints(Rays(*_origins(poses[0], poses[1], c, s, orientation), dx, dy), readings)
