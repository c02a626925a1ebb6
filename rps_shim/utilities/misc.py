"""Pose generators, arrival checkers and plotting helpers of the Robotarium V2 API.

Random poses draw from numpy's global random state (``np.random``) like the
official code, so a script that calls ``np.random.seed(s)`` is reproducible.

V1 names kept for old scripts (warn once): ``generate_initial_conditions``,
``at_pose``, ``at_position``, ``determine_marker_size``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from rps._checks import check_array, check_int, check_real, describe
from rps.errors import ArgumentError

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
]

#: Robots per charger row and the distance between charger rows on one side (m).
CHARGERS_PER_ROW = 11
CHARGER_ROW_SPACING = 0.25
#: Closest two charger rows may be (m): two robots facing each other keep their
#: barrier-certificate points (0.03 m ahead) the certificate's 0.18 m apart.
_MIN_CHARGER_ROW_SPACING = 0.2
_ROBOT_DIAMETER = 0.11


def _grid(spacing: float, width: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Centred grid of points ``spacing`` apart inside ``width x height`` (x and y of each cell)."""
    nx = int(math.floor(width / spacing + 1e-9)) + 1
    ny = int(math.floor(height / spacing + 1e-9)) + 1
    gx = (np.arange(nx) - (nx - 1) / 2) * spacing
    gy = (np.arange(ny) - (ny - 1) / 2) * spacing
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    return X.ravel(), Y.ravel()


def random_pose_capacity(spacing: float, width: float, height: float) -> int:
    """How many robots :func:`generate_random_poses` can place (grid cells of the area)."""
    return _grid(spacing, width, height)[0].size


def generate_random_positions(N, spacing=0.5, width=3.0, height=1.8) -> np.ndarray:
    """Random distinct positions at least ``spacing`` apart, centred in a ``width x height`` area.

    Positions are distinct cells of a centred square grid of pitch ``spacing``
    (drawn without replacement), so every pair is at least ``spacing`` apart.

    Parameters
    ----------
    N : int
        Number of positions, >= 0.
    spacing : float
        Grid pitch (m), > 0.
    width, height : float
        Size of the area centred on the origin (m), >= 0.

    Returns
    -------
    numpy.ndarray
        ``2 x N`` float64 (m).

    Raises
    ------
    rps.errors.ArgumentError
        ``N`` exceeds the number of grid cells (the message gives it).
    """
    N = check_int("N", N, 0)
    spacing = check_real("spacing", spacing, 0.0, strict_low=True)
    width = check_real("width", width, 0.0)
    height = check_real("height", height, 0.0)
    gx, gy = _grid(spacing, width, height)
    if N > gx.size:
        raise ArgumentError(
            f"N: at most {gx.size} positions fit {spacing} m apart in {width} m x {height} m, got N={N} "
            "(reduce spacing or enlarge the area)"
        )
    pick = np.random.choice(gx.size, N, replace=False)
    return np.vstack((gx[pick], gy[pick]))


def generate_random_poses(N, spacing=0.5, width=3.0, height=1.8) -> np.ndarray:
    """Random poses: :func:`generate_random_positions` plus headings uniform in ``[-pi, pi)``.

    Returns
    -------
    numpy.ndarray
        ``3 x N`` float64 ``[x; y; theta]`` (m, rad).
    """
    positions = generate_random_positions(N, spacing=spacing, width=width, height=height)
    theta = np.random.random_sample(positions.shape[1]) * 2 * np.pi - np.pi
    return np.vstack((positions, theta))


def generate_initial_poses(N, width=3.0, height=1.0) -> np.ndarray:
    """Charger poses: rows of 11 evenly spaced robots along the lower and upper edge of ``width x height``.

    Robot ``i`` sits in column ``i % 11`` of row ``i // 11``. Row 0 is the
    lower row at ``y = -(height - d)/2`` heading ``+pi/2``, row 1 the upper at
    ``y = +(height - d)/2`` heading ``-pi/2`` (``d`` the robot diameter); for
    more than 22 robots further rows alternate inward, 0.25 m apart (closer,
    down to 0.2 m, when the height requires it). The x positions span
    ``width - d``.

    Parameters
    ----------
    N : int
        Number of robots, >= 0.
    width, height : float
        Size of the charger area centred on the origin (m); ``width`` and
        ``height`` larger than the robot diameter.

    Returns
    -------
    numpy.ndarray
        ``3 x N`` float64 poses.

    Raises
    ------
    rps.errors.ArgumentError
        The rows needed for ``N`` do not fit in ``height``.
    """
    N = check_int("N", N, 0)
    width = check_real("width", width, _ROBOT_DIAMETER, strict_low=True)
    height = check_real("height", height, _ROBOT_DIAMETER, strict_low=True)
    n_rows = max(2, -(-N // CHARGERS_PER_ROW))
    span = height - _ROBOT_DIAMETER
    row_gap = min(CHARGER_ROW_SPACING, span / (n_rows - 1))
    if row_gap < _MIN_CHARGER_ROW_SPACING:
        raise ArgumentError(
            f"N: {N} robots need {n_rows} charger rows at least {_MIN_CHARGER_ROW_SPACING} m apart, "
            f"which do not fit in height={height} m"
        )
    i = np.arange(N)
    row, col = i // CHARGERS_PER_ROW, i % CHARGERS_PER_ROW
    xs = np.linspace(-(width - _ROBOT_DIAMETER) / 2, (width - _ROBOT_DIAMETER) / 2, CHARGERS_PER_ROW)
    lower = row % 2 == 0
    depth = row // 2
    y = np.where(lower, -span / 2 + depth * row_gap, span / 2 - depth * row_gap)
    theta = np.where(lower, np.pi / 2, -np.pi / 2)
    return np.vstack((xs[col], y, theta))


def _checked_pair(states, goals, goal_name: str, goal_rows: tuple, state_rows: tuple):
    from rps.utilities.controllers import _states_and_goals

    return _states_and_goals(states, state_rows, goals, goal_rows, goal_name)


def create_at_pose(position_error=0.05, rotation_error=0.2) -> Callable[[np.ndarray, np.ndarray], tuple[bool, np.ndarray]]:
    """Checker of arrival at poses.

    Parameters
    ----------
    position_error : float
        Largest distance to the goal position (m), >= 0.
    rotation_error : float
        Largest wrapped heading error (rad), >= 0.

    Returns
    -------
    callable
        ``f(states 3xN, poses 3xN) -> (done, mask)``: ``mask`` bool ``(N,)``
        true for robots at their pose, ``done`` a bool, true when all are.
    """
    pe = check_real("position_error", position_error, 0.0)
    re = check_real("rotation_error", rotation_error, 0.0)

    def at_pose(states: np.ndarray, poses: np.ndarray) -> tuple[bool, np.ndarray]:
        states, poses = _checked_pair(states, poses, "poses", (3,), (3,))
        d = np.hypot(states[0] - poses[0], states[1] - poses[1])
        h = np.abs(np.arctan2(np.sin(states[2] - poses[2]), np.cos(states[2] - poses[2])))
        mask = (d <= pe) & (h <= re)
        return bool(mask.all()), mask

    return at_pose


def create_at_position(position_error=0.05) -> Callable[[np.ndarray, np.ndarray], tuple[bool, np.ndarray]]:
    """Checker of arrival at positions.

    Parameters
    ----------
    position_error : float
        Largest distance to the goal (m), >= 0.

    Returns
    -------
    callable
        ``f(states 2xN or 3xN, points 2xN or 3xN) -> (done, mask)`` (only the
        first two rows are compared).
    """
    pe = check_real("position_error", position_error, 0.0)

    def at_position(states: np.ndarray, points: np.ndarray) -> tuple[bool, np.ndarray]:
        states, points = _checked_pair(states, points, "points", (2, 3), (2, 3))
        mask = np.hypot(states[0] - points[0], states[1] - points[1]) <= pe
        return bool(mask.all()), mask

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
        ``3 x 3 x N``: ``[:, :, k] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]``.
    """
    if isinstance(theta, (bool, np.bool_)):
        raise ArgumentError(f"theta: expected angles in rad, got {describe(theta)}")
    t = np.asarray(theta)
    if t.dtype.kind not in "iuf":
        raise ArgumentError(f"theta: expected real angles in rad, got {describe(theta)}")
    t = check_array("theta", t.astype(np.float64).reshape(-1), (None,))
    c, s = np.cos(t), np.sin(t)
    out = np.zeros((3, 3, t.size))
    out[0, 0], out[0, 1], out[1, 0], out[1, 1], out[2, 2] = c, -s, s, c, 1.0
    return out


def _points_per_metre(robotarium_instance: Any, axis: str = "y") -> float:
    """Typographic points per metre of the Robotarium axes (after the equal-aspect adjustment)."""
    ax = getattr(robotarium_instance, "_axes_handle", None)
    fig = getattr(robotarium_instance, "_fig", None)
    if ax is None or fig is None:
        raise ArgumentError(
            f"robotarium_instance: expected a Robotarium with a figure (_fig, _axes_handle), got "
            f"{type(robotarium_instance).__name__}"
        )
    ax.apply_aspect()
    pos = ax.get_position()
    if axis == "y":
        lo, hi = ax.get_ylim()
        length_pt = pos.height * fig.get_figheight() * 72.0
    else:
        lo, hi = ax.get_xlim()
        length_pt = pos.width * fig.get_figwidth() * 72.0
    return length_pt / abs(hi - lo)


def determine_font_size(robotarium_instance, font_height_meters) -> float:
    """Font size (points) whose height is ``font_height_meters`` on the Robotarium's axes.

    Parameters
    ----------
    robotarium_instance : rps.robotarium.Robotarium
        Its ``_axes_handle`` and ``_fig`` are measured.
    font_height_meters : float
        Wanted text height (m), > 0.

    Returns
    -------
    float
        Size in points, for ``fontsize=`` of ``Axes.text``.
    """
    h = check_real("font_height_meters", font_height_meters, 0.0, strict_low=True)
    return float(h * _points_per_metre(robotarium_instance, axis="y"))


def unique_filename(file_name) -> str:
    """``file_name`` + ``_`` + a timestamp (``%d_%m_%Y_%H_%M_%S``) + ``.npy``.

    If that file already exists (two saves within a second), ``_1``, ``_2``,
    ... is appended before ``.npy`` so nothing is overwritten.

    Parameters
    ----------
    file_name : str
        Path prefix.

    Returns
    -------
    str
    """
    if not isinstance(file_name, (str, os.PathLike)):
        raise ArgumentError(f"file_name: expected a str, got {describe(file_name)}")
    stem = f"{os.fspath(file_name)}_{time.strftime('%d_%m_%Y_%H_%M_%S')}"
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
