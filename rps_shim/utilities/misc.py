"""Pose generators, arrival checkers and plotting helpers of the Robotarium V2 API.

Random poses draw from numpy's global random state (``np.random``), charger
poses from Python's ``random``, exactly as the official V2 does (same calls,
same order): after the same seeds they give the official's poses and leave
the same states.

V1 names kept for old scripts (warn once): ``generate_initial_conditions``,
``at_pose``, ``at_position``, ``determine_marker_size``.
"""

from __future__ import annotations

import os
import random
from collections.abc import Callable
from datetime import datetime
from typing import Any

import numpy as np
from rps._checks import check_int, check_matrix, check_real_number, describe
from rps.errors import ArgumentError
from rps.robotarium_abc import ARobotarium

__all__ = [
    "generate_random_poses",
    "generate_random_positions",
    "generate_initial_poses",
    "create_at_pose",
    "create_at_position",
    "rotation_matrix",
    "determine_font_size",
    "unique_filename",
    # V1 (legacy) names, re-exported from rps.compat
    "generate_initial_conditions",
    "at_pose",
    "at_position",
    "determine_marker_size",
    # Imported by the official module (for a type hint), so its star import gives it.
    "ARobotarium",
]

Checker = Callable[[np.ndarray, np.ndarray], tuple[bool, np.ndarray]]

#: Chargers per row, and the official's two rows (lower, upper) of them.
CHARGERS_PER_ROW = 11
OFFICIAL_CHARGERS = 2 * CHARGERS_PER_ROW
#: Our extension beyond the official's 22 chargers: further rows inward, this far apart (m) ...
CHARGER_ROW_SPACING = 0.25
#: ... and never closer than this (m) to any other row.
_MIN_CHARGER_ROW_SPACING = 0.2
#: The official's rejection sampling gives up after this many candidates.
RANDOM_POSE_ATTEMPTS = 10000


def _charger_poses(n_rows: int, width: float, height: float) -> list[tuple[float, float, float]]:
    """The charger poses in the order :func:`generate_initial_poses` samples them from.

    First the official's 22 (for each of 11 x from ``-width/2`` to ``width/2``:
    the lower then the upper charger, heading ``+pi/2`` where ``y < 0``, else
    ``-pi/2``); then our extra rows, alternately lower and upper, each
    ``CHARGER_ROW_SPACING`` further inward, 11 poses each in x order.
    """
    xs = np.linspace(-width / 2, width / 2, CHARGERS_PER_ROW, endpoint=True)
    ys = (-height / 2, height / 2)
    poses = [(x, y, np.pi / 2 if y < 0 else -np.pi / 2) for x in xs for y in ys]
    rows_y = list(ys)
    for row in range(2, n_rows):
        lower, depth = row % 2 == 0, row // 2
        y = -height / 2 + depth * CHARGER_ROW_SPACING if lower else height / 2 - depth * CHARGER_ROW_SPACING
        rows_y.append(y)
        poses.extend((x, y, np.pi / 2 if lower else -np.pi / 2) for x in xs)
    if n_rows > 2:
        gaps = np.diff(np.sort(rows_y))
        if gaps.min() < _MIN_CHARGER_ROW_SPACING - 1e-12:
            raise ArgumentError(
                f"N: {n_rows} charger rows do not fit {_MIN_CHARGER_ROW_SPACING} m apart in height={height} m "
                f"(the official has 2 rows, {OFFICIAL_CHARGERS} robots)"
            )
    return poses


def generate_initial_poses(N, width=3.0, height=1.0) -> np.ndarray:
    """Poses of ``N`` robots on chargers, picked at random (Python's ``random.sample``).

    The official V2 has 22 chargers: two rows of 11, at ``y = -height/2``
    (heading ``+pi/2``) and ``y = +height/2`` (heading ``-pi/2``), ``x`` evenly
    from ``-width/2`` to ``width/2``; it returns ``random.sample`` of them (as
    columns), so the poses and the next ``random`` draws are the official's.
    For ``N > 22``, where the official fails, the chargers continue in further
    rows ``0.25 m`` inward (lower, upper, lower, ...; 55 chargers for up to 55
    robots) and ``N`` are sampled from all of them.

    Parameters
    ----------
    N : int
        Number of robots, >= 0.
    width, height : float
        Span of the charger rows (m).

    Returns
    -------
    numpy.ndarray
        ``3 x N`` float64 poses; for ``N = 0`` the official's empty ``(0,)`` array.

    Raises
    ------
    rps.errors.ArgumentError
        ``N`` is not an int >= 0, or the rows needed do not fit 0.2 m apart in ``height``.
    """
    N = check_int("N", N, 0)
    width = check_real_number("width", width)
    height = check_real_number("height", height)
    n_rows = max(2, -(-N // CHARGERS_PER_ROW))
    return np.array(random.sample(_charger_poses(n_rows, width, height), N)).T


def _official_sizes(N: Any, spacing: Any, width: Any, height: Any, what: str) -> tuple[int, float, float, float]:
    """The official's checks of the random pose/position generators (N a Python int > 0, sizes > 0, area bound)."""
    if isinstance(N, bool) or not isinstance(N, int) or N <= 0:
        raise ArgumentError(f"N: expected a Python int > 0, got {describe(N)}")
    values = []
    for name, value in (("spacing", spacing), ("width", width), ("height", height)):
        if not (check_real_number(name, value) > 0):
            raise ArgumentError(f"{name}: expected a real number > 0 (m), got {describe(value)}")
        values.append(value)
    spacing, width, height = values
    capacity = random_pose_capacity(spacing, width, height)
    if N > capacity:
        raise ArgumentError(
            f"N: {N} {what} {spacing:.2f} m apart do not fit in {width:.2f} m x {height:.2f} m "
            f"(at most {capacity} by area)"
        )
    return N, spacing, width, height


def random_pose_capacity(spacing: float, width: float, height: float) -> int:
    """The official's upper bound on N for :func:`generate_random_poses`: ``floor(width height / spacing^2)``.

    Only a bound: near it the rejection sampling may fail to place them all.
    """
    area = (width * height) / (spacing**2)
    if not np.isfinite(area):
        raise ArgumentError(f"width: expected an area width x height finite in spacing^2, got {width} x {height}")
    return int(np.floor(area))


def _sample_positions(N: int, spacing: float, width: float, height: float, what: str) -> np.ndarray:
    """The official's rejection sampling: ``N x 2`` positions, in the order accepted.

    Each candidate draws ``np.random.rand()`` for x, then for y, and is kept
    when at least ``spacing`` from every kept one; at most
    ``RANDOM_POSE_ATTEMPTS`` candidates (all drawn before the failure is raised).
    """
    accepted = np.empty((N, 2))
    count = 0
    for _ in range(RANDOM_POSE_ATTEMPTS):
        if count == N:
            break
        x = (np.random.rand() - 0.5) * width
        y = (np.random.rand() - 0.5) * height
        candidate = np.array([x, y])
        if count == 0 or np.all(np.linalg.norm(accepted[:count] - candidate, axis=1) >= spacing):
            accepted[count] = candidate
            count += 1
    if count < N:
        raise ArgumentError(
            f"N: could place only {count} of {N} {what} {spacing:.2f} m apart in {width:.2f} m x {height:.2f} m "
            f"after {RANDOM_POSE_ATTEMPTS} attempts (reduce N or spacing)"
        )
    return accepted


def generate_random_positions(N, spacing=0.5, width=3.0, height=1.8) -> np.ndarray:
    """Random positions at least ``spacing`` apart, uniform in a ``width x height`` area centred on the origin.

    The official V2's rejection sampling, draw for draw (see
    :func:`generate_random_poses`).

    Parameters
    ----------
    N : int
        Number of positions, a Python int > 0.
    spacing : float
        Smallest distance between two positions (m), > 0.
    width, height : float
        Size of the area (m), > 0.

    Returns
    -------
    numpy.ndarray
        ``2 x N`` float64 (m).

    Raises
    ------
    rps.errors.ArgumentError
        Where the official's checks fail: bad arguments, ``N`` above
        ``floor(width height / spacing^2)``, or fewer than ``N`` placed after
        10000 candidates.
    """
    N, spacing, width, height = _official_sizes(N, spacing, width, height, "positions")
    positions = np.zeros((2, N))
    positions[:, :] = _sample_positions(N, spacing, width, height, "positions").T
    return positions


def generate_random_poses(N, spacing=0.5, width=3.0, height=1.8) -> np.ndarray:
    """Random poses: positions as :func:`generate_random_positions`, then headings uniform in ``[-pi, pi)``.

    Candidates ``((rand() - 0.5) width, (rand() - 0.5) height)`` (two scalar
    ``np.random.rand()`` calls, x first) are kept when at least ``spacing``
    from every kept one, until ``N`` are kept or 10000 were tried; then one
    ``np.random.rand(N)`` gives the headings ``2 pi u - pi``. Same draws, same
    poses, same state after as the official V2.

    Returns
    -------
    numpy.ndarray
        ``3 x N`` float64 ``[x; y; theta]`` (m, rad).

    Raises
    ------
    rps.errors.ArgumentError
        As :func:`generate_random_positions`.
    """
    N, spacing, width, height = _official_sizes(N, spacing, width, height, "poses")
    poses = np.zeros((3, N))
    poses[:2, :] = _sample_positions(N, spacing, width, height, "poses").T
    poses[2, :] = np.random.rand(N) * 2 * np.pi - np.pi
    return poses


def _check_against(states: Any, goals: Any, goal_name: str, state_rows: int | None, goal_rows: int) -> tuple:
    if state_rows is None:
        states = check_matrix("states", states, min_rows=2)
    else:
        states = check_matrix("states", states, state_rows)
    goals = check_matrix(goal_name, goals, goal_rows)
    if goals.shape[1] != states.shape[1]:
        raise ArgumentError(
            f"{goal_name}: expected {states.shape[1]} columns (one per robot of states), got shape {goals.shape}"
        )
    return states, goals


def create_at_pose(position_error=0.05, rotation_error=0.2) -> Checker:
    """Checker of arrival at poses.

    Parameters
    ----------
    position_error : float
        Largest distance to the goal position (m); ``<=`` counts.
    rotation_error : float
        Largest wrapped heading error (rad); ``<=`` counts.

    Returns
    -------
    callable
        ``f(states 3xN, poses 3xN) -> (done, mask)``: ``mask`` bool ``(N,)``
        true for robots at their pose, ``done`` a bool, true when all are.
    """
    pe = check_real_number("position_error", position_error)
    re = check_real_number("rotation_error", rotation_error)

    def at_pose(states: np.ndarray, poses: np.ndarray) -> tuple[bool, np.ndarray]:
        states, poses = _check_against(states, poses, "poses", 3, 3)
        near = np.linalg.norm(states[:2] - poses[:2], axis=0) <= pe
        err = states[2] - poses[2]
        mask = near & (np.abs(np.arctan2(np.sin(err), np.cos(err))) <= re)
        return bool(np.all(mask)), mask

    return at_pose


def create_at_position(position_error=0.05) -> Checker:
    """Checker of arrival at positions.

    Parameters
    ----------
    position_error : float
        Largest distance to the goal (m); ``<=`` counts.

    Returns
    -------
    callable
        ``f(states, positions 2xN) -> (done, mask)``: ``states`` has at least
        two rows (x, y; more are ignored); ``mask`` bool ``(N,)``.
    """
    pe = check_real_number("position_error", position_error)

    def at_position(states: np.ndarray, positions: np.ndarray) -> tuple[bool, np.ndarray]:
        states, positions = _check_against(states, positions, "positions", None, 2)
        mask = np.linalg.norm(states[:2] - positions, axis=0) <= pe
        return bool(np.all(mask)), mask

    return at_position


def rotation_matrix(theta) -> np.ndarray:
    """Rotations about the z axis, one per angle.

    Parameters
    ----------
    theta : float or array_like
        Angles (rad); any shape, flattened to ``N`` angles.

    Returns
    -------
    numpy.ndarray
        ``3 x 3 x N`` float64: ``[:, :, k] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]``.
    """
    try:
        t = np.atleast_1d(np.asarray(theta)).ravel()
    except (TypeError, ValueError):
        t = None
    if t is None or t.dtype.kind not in "biuf":
        raise ArgumentError(f"theta: expected real angles in rad, got {describe(theta)}")
    # cos/sin in the input's precision (as the official), stored as float64.
    c, s = np.cos(t), np.sin(t)
    out = np.zeros((3, 3, t.size))
    out[0, 0], out[0, 1], out[1, 0], out[1, 1], out[2, 2] = c, -s, s, c, 1.0
    return out


def determine_font_size(robotarium_instance, font_height_meters):
    """Font size for text ``font_height_meters`` high, by the official V2's formula.

    ``figure height in pixels * font_height_meters / arena height`` (the arena
    height from ``BOUNDARIES``), after drawing the figure's canvas once, as
    the official does.

    Parameters
    ----------
    robotarium_instance : rps.robotarium.Robotarium
        Its ``_fig`` and ``BOUNDARIES`` are read.
    font_height_meters : float
        Wanted text height (m).

    Returns
    -------
    numpy.float64
        The size, for ``fontsize=`` of ``Axes.text``.
    """
    h = check_real_number("font_height_meters", font_height_meters)
    fig = getattr(robotarium_instance, "_fig", None)
    bounds = getattr(robotarium_instance, "BOUNDARIES", None)
    if fig is None or bounds is None:
        raise ArgumentError(
            f"robotarium_instance: expected a Robotarium with a figure (_fig) and BOUNDARIES, got "
            f"{type(robotarium_instance).__name__}"
        )
    fig.canvas.draw()
    pixels = fig.get_size_inches()[1] * fig.dpi
    return pixels * (h / (bounds[3] - bounds[2]))


def unique_filename(file_name) -> str:
    """``file_name`` + ``_`` + the local time (``%Y_%m_%d_%H_%M_%S``) + ``.npy``, as the official V2.

    Our addition: if that file already exists (two saves within a second),
    ``_1``, ``_2``, ... is appended before ``.npy`` so nothing is overwritten.

    Parameters
    ----------
    file_name : str or os.PathLike
        Path prefix (formatted with ``str``).

    Returns
    -------
    str
    """
    stem = f"{file_name}_{datetime.now().strftime('%Y_%m_%d_%H_%M_%S')}"
    candidate, k = stem + ".npy", 0
    while os.path.exists(candidate):
        k += 1
        candidate = f"{stem}_{k}.npy"
    return candidate


from rps.compat import (  # noqa: E402  (V1 names, importable from here as in V1)
    at_pose,
    at_position,
    determine_marker_size,
    generate_initial_conditions,
)
