"""Geometry of the certificate QP: the speed polygon, the wall normals and the certificate's parameters.

The unknowns are the stacked single-integrator velocities, robot major
(``[u_0x, u_0y, u_1x, ...]``, the testbed's column-major flattening of a
``2 x n`` array). Every agent has eight speed rows ``n_k' u_i <= l_k`` (normals
at multiples of 45 degrees) and, with a boundary, four wall rows.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "POLYGON_NORMALS",
    "WALL_NORMALS",
    "PAIR_SIGNS",
    "polygon_limits",
    "polygon_vertices",
    "polygon_max_speed",
    "BarrierSpec",
]

#: Outward unit normals of the 8-sided speed polygon, shape (8, 2).
POLYGON_NORMALS = np.stack(
    [np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)], axis=1
)
POLYGON_NORMALS.setflags(write=False)

#: Wall rows per agent, in the testbed's order: upper, lower, right, left (normals on u).
WALL_NORMALS = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]])
WALL_NORMALS.setflags(write=False)

#: Pair row coefficients: ``-2 d`` on agent i, ``+2 d`` on agent j.
PAIR_SIGNS = np.array([[-2.0], [2.0]])
PAIR_SIGNS.setflags(write=False)


def polygon_limits(magnitude_limit: float, first_row_full: bool) -> np.ndarray:
    """Right-hand sides of the 8 polygon rows, shape (8,), in m/s.

    The testbed's SI certificate without boundary uses ``magnitude_limit`` for
    the first row (normal +x) and ``magnitude_limit * cos(pi/8)`` for the other
    seven; its boundary version uses ``cos(pi/8)`` for all eight. We mirror
    both so that a dry run predicts the testbed.
    """
    lim = np.full(8, magnitude_limit * math.cos(math.pi / 8))
    if first_row_full:
        lim[0] = magnitude_limit
    return lim


def polygon_vertices(limits: np.ndarray) -> np.ndarray:
    """Vertices (v, 2) of the polygon ``{u : n_k' u <= l_k}``, in m/s.

    Intersections of two face lines that satisfy every row (28 candidates),
    duplicates removed.
    """
    verts: list[np.ndarray] = []
    for a, b in itertools.combinations(range(8), 2):
        M = POLYGON_NORMALS[[a, b]]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        v = np.linalg.solve(M, limits[[a, b]])
        if np.all(POLYGON_NORMALS @ v <= limits + 1e-12) and not any(np.allclose(v, w, atol=1e-14) for w in verts):
            verts.append(v)
    return np.array(verts)


def polygon_max_speed(limits: np.ndarray) -> float:
    """Largest speed (m/s) inside the polygon: the maximum of a norm over a polytope is at a vertex."""
    return float(np.max(np.linalg.norm(polygon_vertices(limits), axis=1)))


@dataclass(frozen=True)
class BarrierSpec:
    """Parameters of one certificate's QP (SI velocities, SI points).

    Attributes
    ----------
    safety_radius : float
        ``r`` in the pair rows, metres (for the unicycle certificates already
        ``safety_radius + 2 projection_distance``).
    barrier_gain : float
        ``gain`` of the pair rows (1/(m^4 s)); the walls use ``0.4 gain``.
    magnitude_limit : float
        Speed bound of the polygon, m/s.
    first_row_full : bool
        Polygon quirk of the SI certificate without boundary (see
        :func:`polygon_limits`).
    boundary : tuple of 4 float or None
        ``(x_min, x_max, y_min, y_max)`` in metres, or None for no wall rows.
    """

    safety_radius: float
    barrier_gain: float
    magnitude_limit: float
    first_row_full: bool
    boundary: tuple | None = None

    @property
    def limits(self) -> np.ndarray:
        """The polygon's right-hand sides (8,), m/s."""
        return polygon_limits(self.magnitude_limit, self.first_row_full)
