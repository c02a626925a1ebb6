"""Barrier certificates of the Robotarium V2 API, solved exactly.

Each ``create_*`` factory returns a function that replaces a nominal velocity
by the closest velocity (in the Euclidean norm of the single-integrator
velocities) that keeps the robots apart, inside their speed polygon and, for
the ``_with_boundary`` versions, inside the arena:

    min_u ||u - u_hat||^2  s.t.  pair rows, obstacle rows, polygon, walls

with the constraint rows of the testbed's own module (see
``docs/barrier.md`` and :mod:`rps.utilities._qp`). The answer is the exact
optimum (its KKT conditions are checked to 1e-10), not a loose interior-point iterate.

A failed or infeasible QP warns with
:class:`rps.errors.BarrierCertificateWarning` and commands zero velocity; bad
arguments raise :class:`rps.errors.ArgumentError` naming the argument (and
the robot, for non-finite values).
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np
from rps._checks import check_real, describe
from rps.errors import ArgumentError, BarrierCertificateWarning
from rps.utilities._qp import BarrierQP, BarrierSpec, load_lapack
from rps.utilities.transformations import _Projected, as_robot_major

__all__ = [
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
    # V1 (legacy) names, re-exported from rps.compat
    "create_single_integrator_barrier_certificate",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate",
    "create_unicycle_barrier_certificate_with_boundary",
]

#: Default arena of the SI certificate with boundary, [x_min, x_max, y_min, y_max] in m.
_SI_DEFAULT_BOUNDARY = (-1.7, 1.7, -1.1, 1.1)
#: Default arena of the unicycle certificate with boundary (ARobotarium.BOUNDARIES).
_UNI_DEFAULT_BOUNDARY = (-1.6, 1.6, -1.0, 1.0)
# Cached QPs per certificate (one per robot / obstacle count); bounded so a
# script whose obstacle count changes every step cannot grow memory.
_CACHE_SIZE = 8


# --------------------------------------------------------------- arguments
def _positive(name: str, value: Any) -> float:
    return check_real(name, value, 0.0, strict_low=True)


def _boundary(name: str, value: Any, default: tuple) -> tuple:
    if value is None:
        return default
    if isinstance(value, (str, bytes)):
        raise ArgumentError(f"{name}: expected 4 numbers [x_min, x_max, y_min, y_max], got {describe(value)}")
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf" or arr.shape not in ((4,), (1, 4), (4, 1)):
        raise ArgumentError(f"{name}: expected 4 numbers [x_min, x_max, y_min, y_max], got {describe(value)}")
    arr = arr.astype(np.float64).ravel()
    if not np.all(np.isfinite(arr)) or arr[0] >= arr[1] or arr[2] >= arr[3]:
        raise ArgumentError(
            f"{name}: expected finite [x_min, x_max, y_min, y_max] with x_min < x_max and y_min < y_max, "
            f"got {arr.tolist()}"
        )
    return tuple(float(v) for v in arr)


def _state_array(name: str, value: Any, rows: tuple, n: int | None = None) -> np.ndarray:
    """Check a ``rows x N`` float array (rows one of ``rows``); return a float64 copy-free view."""
    if not isinstance(value, np.ndarray):
        raise ArgumentError(f"{name}: expected a numpy ndarray of shape ({' or '.join(map(str, rows))}, N), "
                            f"got {describe(value)}")
    if value.dtype.kind not in "iuf":
        raise ArgumentError(f"{name}: expected a real numeric ndarray, got {describe(value)}")
    want_n = "N" if n is None else str(n)
    if value.ndim != 2 or value.shape[0] not in rows or (n is not None and value.shape[1] != n):
        raise ArgumentError(
            f"{name}: expected shape ({' or '.join(map(str, rows))}, {want_n}), got {value.shape}"
        )
    arr = value.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        robot = int(np.argwhere(~finite.all(axis=0))[0, 0])
        raise ArgumentError(f"{name}: expected finite values, got {arr[:, robot].tolist()} for robot {robot}")
    return arr


def _obstacle_array(value: Any) -> np.ndarray | None:
    if value is None:
        return None
    if isinstance(value, np.ndarray) and value.size == 0:
        return None
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "iuf" or value.ndim != 2 or value.shape[0] != 2:
        raise ArgumentError(f"obstacles: expected a real ndarray of shape (2, M) or None, got {describe(value)}")
    arr = value.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        k = int(np.argwhere(~finite.all(axis=0))[0, 0])
        raise ArgumentError(f"obstacles: expected finite values, got {arr[:, k].tolist()} for obstacle {k}")
    return arr


# ------------------------------------------------------------------ solver
class _Certificate:
    """A certificate's QPs, one per (robot count, obstacle count), built on first use."""

    def __init__(self, spec: BarrierSpec) -> None:
        self.spec = spec
        self._qps: OrderedDict = OrderedDict()
        load_lapack()

    def qp(self, n: int, m_obs: int) -> BarrierQP:
        key = (n, m_obs)
        qp = self._qps.get(key)
        if qp is None:
            qp = BarrierQP(self.spec, n, m_obs)
            self._qps[key] = qp
            while len(self._qps) > _CACHE_SIZE:
                self._qps.popitem(last=False)
        else:
            self._qps.move_to_end(key)
        return qp

    def __call__(self, u_hat: np.ndarray, p: np.ndarray, obstacles: np.ndarray | None) -> np.ndarray:
        """Certified SI velocities (n, 2) for nominal ``u_hat`` (n, 2) at points ``p`` (n, 2)."""
        m_obs = 0 if obstacles is None else obstacles.shape[0]
        # Robot-major (n, 2) C order: the QP gathers rows (the SI factories pass transposed views).
        u_hat, p = np.ascontiguousarray(u_hat), np.ascontiguousarray(p)
        if obstacles is not None:
            obstacles = np.ascontiguousarray(obstacles)
        sol = self.qp(u_hat.shape[0], m_obs).solve(u_hat, p, obstacles)
        if sol.u is None:
            warnings.warn(
                f"barrier certificate QP failed ({sol.message}); commanding zero velocity",
                BarrierCertificateWarning,
                stacklevel=3,
            )
            return np.zeros_like(u_hat)
        return sol.u


# ------------------------------------------------------- unicycle mapping
def _through_projection(cert: _Certificate, d: float, dxu: np.ndarray, x: np.ndarray,
                        obstacles: np.ndarray | None) -> np.ndarray:
    """Certify checked unicycle commands through the SI points ``d`` ahead.

    The maps are rps.utilities.transformations' kernels on complex headings,
    computed once per call; their robot-major views go to the QP uncopied.
    """
    frame = _Projected(x, d)
    u = cert(as_robot_major(frame.to_si_c(dxu)), as_robot_major(frame.si_points_c()),
             None if obstacles is None else obstacles.T)
    return frame.to_uni_c(u.view(np.complex128).ravel())


# --------------------------------------------------------------- factories
def _si_certificate(cert: Any, *, min_robots: int) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The SI certificate function around a cached QP: checks, then ``dxi`` unchanged below ``min_robots``."""

    def f(dxi: np.ndarray, x: np.ndarray) -> np.ndarray:
        dxi = _state_array("dxi", dxi, (2,))
        x = _state_array("x", x, (2, 3), dxi.shape[1])
        if dxi.shape[1] < min_robots:
            return dxi.copy()
        return cert(dxi.T, x[:2].T, None).T.copy()

    return f


def create_si_barrier_certificate(
    safety_radius: float = 0.15, barrier_gain: float = 100.0, magnitude_limit: float = 0.2
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Barrier certificate for single-integrator robots (no walls).

    Parameters
    ----------
    safety_radius : float
        Minimum distance between robots' points, m.
    barrier_gain : float
        Gain of the pair rows ``-2 (x_i - x_j)'(u_i - u_j) <= gain h^3``.
    magnitude_limit : float
        Speed limit, m/s, as an 8-sided polygon (first row ``magnitude_limit``,
        the other seven ``magnitude_limit cos(pi/8)``, as on the testbed).

    Returns
    -------
    callable
        ``f(dxi, x) -> dxi_safe``: ``dxi`` (2, N) nominal velocities in m/s,
        ``x`` (2, N) positions or (3, N) poses in m; returns a new (2, N)
        float64 array. With N < 2 the input is returned unchanged (as a copy).

    Raises
    ------
    rps.errors.ArgumentError
        Bad factory or call arguments (named), non-finite values (robot named).
    """
    spec = BarrierSpec(
        _positive("safety_radius", safety_radius),
        _positive("barrier_gain", barrier_gain),
        _positive("magnitude_limit", magnitude_limit),
        first_row_full=True,
    )
    cert = _Certificate(spec)

    return _si_certificate(cert, min_robots=2)


def create_si_barrier_certificate_with_boundary(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = 0.2,
    boundary_points: np.ndarray | None = None,
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Barrier certificate for single-integrator robots inside a rectangular arena.

    Parameters
    ----------
    safety_radius : float
        Minimum distance between robots' points, m; the walls keep the points
        ``safety_radius / 2`` inside the boundary.
    barrier_gain : float
        Gain of the pair rows; the wall rows use ``0.4 * barrier_gain``.
    magnitude_limit : float
        Speed limit, m/s, as an 8-sided polygon of apothem
        ``magnitude_limit cos(pi/8)`` (all eight rows, as on the testbed).
    boundary_points : array_like of 4 float, optional
        ``[x_min, x_max, y_min, y_max]`` in m; None means ``[-1.7, 1.7, -1.1, 1.1]``.

    Returns
    -------
    callable
        ``f(dxi, x) -> dxi_safe`` with ``dxi`` (2, N) and ``x`` (2, N) or
        (3, N); returns a new (2, N) float64 array. Wall rows apply for
        every N >= 1.
    """
    spec = BarrierSpec(
        _positive("safety_radius", safety_radius),
        _positive("barrier_gain", barrier_gain),
        _positive("magnitude_limit", magnitude_limit),
        first_row_full=False,
        boundary=_boundary("boundary_points", boundary_points, _SI_DEFAULT_BOUNDARY),
    )
    cert = _Certificate(spec)

    # With walls a single robot is still constrained: only N = 0 passes through.
    return _si_certificate(cert, min_robots=1)


def create_uni_barrier_certificate(
    barrier_gain: float = 100.0,
    safety_radius: float = 0.15,
    projection_distance: float = 0.05,
    velocity_magnitude_limit: float = 0.2,
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Barrier certificate for unicycle robots (no walls).

    Maps each robot to the single-integrator point ``projection_distance``
    ahead of it, applies :func:`create_si_barrier_certificate` with safety
    radius ``safety_radius + 2 projection_distance`` and maps back.

    Parameters
    ----------
    barrier_gain : float
        Gain of the pair rows.
    safety_radius : float
        Minimum distance between robot centres, m.
    projection_distance : float
        Distance of the SI point ahead of the pose, m.
    velocity_magnitude_limit : float
        Speed limit of the SI points, m/s (8-sided polygon).

    Returns
    -------
    callable
        ``f(dxu, x) -> dxu_safe``: ``dxu`` (2, N) ``[v; omega]`` in m/s and
        rad/s, ``x`` (3, N) poses; returns a new (2, N) float64 array. With
        N < 2 the input is returned unchanged (as a copy).
    """
    barrier_gain = _positive("barrier_gain", barrier_gain)
    safety_radius = _positive("safety_radius", safety_radius)
    d = _positive("projection_distance", projection_distance)
    limit = _positive("velocity_magnitude_limit", velocity_magnitude_limit)
    cert = _Certificate(BarrierSpec(safety_radius + 2 * d, barrier_gain, limit, first_row_full=True))

    def f(dxu: np.ndarray, x: np.ndarray) -> np.ndarray:
        dxu = _state_array("dxu", dxu, (2,))
        x = _state_array("x", x, (3,), dxu.shape[1])
        if dxu.shape[1] < 2:
            return dxu.copy()
        return _through_projection(cert, d, dxu, x, None)

    return f


def create_uni_barrier_certificate_with_boundary(
    safety_radius: float = 0.12,
    barrier_gain: float = 150.0,
    projection_distance: float = 0.03,
    velocity_magnitude_limit: float = 0.2,
    boundary_points: np.ndarray | None = None,
) -> Callable[..., np.ndarray]:
    """Barrier certificate for unicycle robots inside the arena, with static obstacles.

    Maps each robot to the single-integrator point ``projection_distance``
    ahead of it, applies the SI certificate with boundary with safety radius
    ``safety_radius + 2 projection_distance`` (walls included: the SI points
    stay half that radius inside the boundary) and maps back.

    Parameters
    ----------
    safety_radius : float
        Minimum distance between robot centres, m.
    barrier_gain : float
        Gain of the pair rows; walls use ``0.4 * barrier_gain``.
    projection_distance : float
        Distance of the SI point ahead of the pose, m.
    velocity_magnitude_limit : float
        Speed limit of the SI points, m/s (8-sided polygon, apothem
        ``limit cos(pi/8)``).
    boundary_points : array_like of 4 float, optional
        ``[x_min, x_max, y_min, y_max]`` in m; None means the arena
        ``[-1.6, 1.6, -1.0, 1.0]``.

    Returns
    -------
    callable
        ``f(dxu, x, obstacles=None) -> dxu_safe``: ``dxu`` (2, N), ``x``
        (3, N), ``obstacles`` (2, M) static points treated as robots with zero
        velocity (None or an empty array for none); returns a new (2, N)
        float64 array.
    """
    safety_radius = _positive("safety_radius", safety_radius)
    barrier_gain = _positive("barrier_gain", barrier_gain)
    d = _positive("projection_distance", projection_distance)
    limit = _positive("velocity_magnitude_limit", velocity_magnitude_limit)
    boundary = _boundary("boundary_points", boundary_points, _UNI_DEFAULT_BOUNDARY)
    cert = _Certificate(BarrierSpec(safety_radius + 2 * d, barrier_gain, limit, first_row_full=False, boundary=boundary))

    def f(dxu: np.ndarray, x: np.ndarray, obstacles: np.ndarray | None = None) -> np.ndarray:
        dxu = _state_array("dxu", dxu, (2,))
        x = _state_array("x", x, (3,), dxu.shape[1])
        obs = _obstacle_array(obstacles)
        if dxu.shape[1] == 0:
            return dxu.copy()
        return _through_projection(cert, d, dxu, x, obs)

    return f


# V1 (legacy) names, importable from here as in V1 (they warn once, naming the V2 name).
from rps.compat import (  # noqa: E402
    create_single_integrator_barrier_certificate,
    create_single_integrator_barrier_certificate_with_boundary,
    create_unicycle_barrier_certificate,
    create_unicycle_barrier_certificate_with_boundary,
)
