"""Barrier certificates of the Robotarium V2 API.

Each ``create_*`` factory returns a function that replaces a nominal velocity
by the closest velocity (in the Euclidean norm of the single-integrator
velocities) that keeps the robots apart, inside their speed polygon and, for
the ``_with_boundary`` versions, inside the arena:

    min_u ||u - u_hat||^2  s.t.  pair rows, speed polygon, walls

with the rows of the official V2 module, in its order (``docs/barrier.md``).
Obstacles given to the unicycle certificate with boundary join the QP as
agents with nominal velocity zero, whose velocities are solved and dropped.

Two solvers, chosen per factory by the keyword-only argument ``solver``
(only our rps has it) or the environment variable ``RPS_CERTIFICATE``:

* ``'exact'`` (default): our dual active-set solver; the answer is the exact
  optimum, its KKT conditions checked to 1e-10 (:mod:`rps.utilities._qp`).
* ``'testbed'``: the official problem (same matrices, same values) solved by
  ``cvxopt.solvers.qp`` with the official options, so the answers are the
  testbed's, loose tolerances (``reltol = feastol = 1e-2``) included.

A failed QP warns with :class:`rps.errors.BarrierCertificateWarning` (the
official's message) and commands zero velocity; bad arguments raise
:class:`rps.errors.ArgumentError` naming the argument (and the robot, for
non-finite values). With fewer than two robots a certificate returns its
``dx`` argument itself, as the official.

Importing this module sets four of ``cvxopt.solvers.options``
(``show_progress``, ``reltol``, ``feastol``, ``maxiters``), as importing the
official module does, so a script's own cvxopt calls behave as on the testbed.
"""

from __future__ import annotations

import logging
import math
import os
import warnings
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np
from cvxopt import matrix, sparse
from cvxopt.solvers import options, qp
from rps._checks import check_real, describe
from rps.errors import ArgumentError, BarrierCertificateWarning
from rps.utilities._projection import Frame, robot_major
from rps.utilities._qp import BarrierQP, BarrierSpec, load_lapack
from rps.utilities._qp import testbed as _testbed
from rps.utilities.transformations import create_si_to_uni_mapping, create_uni_to_si_mapping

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
    # What `import *` of the official module (which has no __all__) also binds: scripts may rely on them.
    "warnings",
    "math",
    "np",
    "matrix",
    "sparse",
    "qp",
    "options",
    "create_si_to_uni_mapping",
    "create_uni_to_si_mapping",
]

#: Default arena of the SI certificate with boundary, [x_min, x_max, y_min, y_max] in m.
_SI_DEFAULT_BOUNDARY = (-1.7, 1.7, -1.1, 1.1)
#: Default arena of the unicycle certificate with boundary (ARobotarium.BOUNDARIES).
_UNI_DEFAULT_BOUNDARY = (-1.6, 1.6, -1.0, 1.0)
#: Values of the ``solver`` argument and of ``RPS_CERTIFICATE``.
SOLVERS = ("exact", "testbed")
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


# ------------------------------------------------------------- solver choice
def _solver(value: Any) -> str:
    """The solver name: ``value``, or ``RPS_CERTIFICATE`` when None (default ``'exact'``)."""
    if value is None:
        raw = os.environ.get("RPS_CERTIFICATE", "").strip()
        if not raw:
            return "exact"
        if raw not in SOLVERS:
            raise ArgumentError(f"RPS_CERTIFICATE: expected 'exact' or 'testbed' (or unset), got {raw!r}")
        return raw
    if not isinstance(value, str) or value not in SOLVERS:
        raise ArgumentError(
            f"solver: expected 'exact', 'testbed' or None (None reads RPS_CERTIFICATE), got {describe(value)}"
        )
    return value


# Warnings of a failed QP: the official module's texts.
_FAILED = {
    "si": "create_si_barrier_certificate: QP failed. Commanding zero velocities.",
    "si_boundary": "create_si_barrier_certificate_with_boundary: QP failed. Commanding zero velocities.",
    "uni": "create_uni_barrier_certificate: Safety QP failed. Commanding zero velocities.",
    "uni_boundary": "create_uni_barrier_certificate_with_boundary: Safety QP failed. Commanding zero velocities.",
}
_log = logging.getLogger(__name__)


def _failed(kind: str, n: int) -> np.ndarray:
    warnings.warn(_FAILED[kind], BarrierCertificateWarning, stacklevel=3)
    return np.zeros((2, n))


# ------------------------------------------------------------------ exact
class _Exact:
    """The exact solver of one certificate: its QPs, one per agent count, built on first use."""

    def __init__(self, spec: BarrierSpec) -> None:
        self.spec = spec
        self._qps: OrderedDict = OrderedDict()
        load_lapack()

    def qp(self, n: int) -> BarrierQP:
        qp = self._qps.get(n)
        if qp is None:
            qp = BarrierQP(self.spec, n)
            self._qps[n] = qp
            while len(self._qps) > _CACHE_SIZE:
                self._qps.popitem(last=False)
        else:
            self._qps.move_to_end(n)
        return qp

    def __call__(self, u_hat: np.ndarray, p: np.ndarray) -> np.ndarray | None:
        """Certified SI velocities (n, 2) for nominal ``u_hat`` (n, 2) at points ``p`` (n, 2); None if failed."""
        # Robot-major (n, 2) C order: the QP gathers rows (the SI factories pass transposed views).
        u_hat, p = np.ascontiguousarray(u_hat), np.ascontiguousarray(p)
        sol = self.qp(u_hat.shape[0]).solve(u_hat, p)
        if sol.u is None:
            _log.info("barrier certificate QP failed: %s", sol.message)
        return sol.u


class _Testbed:
    """The official problem of one SI certificate, solved by cvxopt with the official options."""

    def __init__(self, spec: BarrierSpec) -> None:
        self.spec = spec

    def __call__(self, dxi: np.ndarray, x: np.ndarray) -> np.ndarray | None:
        """Answer (2, N) for nominal ``dxi`` (2, N) at points ``x`` (2 or 3, N); None if cvxopt failed."""
        s = self.spec
        A, b = _testbed.si_problem(x, s.safety_radius, s.barrier_gain, s.magnitude_limit, s.boundary)
        return _testbed.solve_qp(dxi.shape[1], np.copy(dxi), A, b)


def _with_obstacles(u_hat: np.ndarray, p: np.ndarray, obstacles: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Obstacles (M, 2) appended to the agents (robot-major): nominal velocity zero."""
    if obstacles is None:
        return u_hat, p
    return (np.concatenate((u_hat, np.zeros_like(obstacles))), np.concatenate((p, obstacles)))


# ------------------------------------------------------------------ SI
def _si_certificate(spec: BarrierSpec, solver: str, kind: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The SI certificate function: checks, ``dxi`` itself below two robots, then the chosen solver."""
    if solver == "testbed":
        tb = _Testbed(spec)

        def f(dxi: np.ndarray, x: np.ndarray) -> np.ndarray:
            given = dxi
            dxi = _state_array("dxi", dxi, (2,))
            x = _state_array("x", x, (2, 3), dxi.shape[1])
            if dxi.shape[1] < 2:
                return given
            v = tb(dxi, x)
            return _failed(kind, dxi.shape[1]) if v is None else v

        return f

    cert = _Exact(spec)

    def g(dxi: np.ndarray, x: np.ndarray) -> np.ndarray:
        given = dxi
        dxi = _state_array("dxi", dxi, (2,))
        x = _state_array("x", x, (2, 3), dxi.shape[1])
        if dxi.shape[1] < 2:
            return given
        u = cert(dxi.T, x[:2].T)
        return _failed(kind, dxi.shape[1]) if u is None else u.T.copy()

    return g


def _si_spec(safety_radius: Any, barrier_gain: Any, magnitude_limit: Any, first_row_full: bool,
             boundary: tuple | None) -> BarrierSpec:
    return BarrierSpec(
        _positive("safety_radius", safety_radius),
        _positive("barrier_gain", barrier_gain),
        _positive("magnitude_limit", magnitude_limit),
        first_row_full=first_row_full,
        boundary=boundary,
    )


_SOLVER_DOC = """solver : {'exact', 'testbed'} or None, keyword-only
        Only our rps has it. ``'exact'``: our exact active-set solver (KKT
        checked). ``'testbed'``: the official cvxopt problem and options,
        answer for answer. None reads the environment variable
        ``RPS_CERTIFICATE`` (unset: ``'exact'``)."""


def create_si_barrier_certificate(
    safety_radius: float = 0.15, barrier_gain: float = 100.0, magnitude_limit: float = 0.2, *,
    solver: str | None = None,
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
    {solver}

    Returns
    -------
    callable
        ``f(dxi, x) -> dxi_safe``: ``dxi`` (2, N) nominal velocities in m/s,
        ``x`` (2, N) positions or (3, N) poses in m; returns a new (2, N)
        float64 array. With N < 2 it returns ``dxi`` itself (as the official).

    Raises
    ------
    rps.errors.ArgumentError
        Bad factory or call arguments (named), non-finite values (robot named).
    """
    spec = _si_spec(safety_radius, barrier_gain, magnitude_limit, True, None)
    return _si_certificate(spec, _solver(solver), "si")


def create_si_barrier_certificate_with_boundary(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = 0.2,
    boundary_points: np.ndarray | None = None,
    *,
    solver: str | None = None,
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
    {solver}

    Returns
    -------
    callable
        ``f(dxi, x) -> dxi_safe`` with ``dxi`` (2, N) and ``x`` (2, N) or
        (3, N); returns a new (2, N) float64 array. With N < 2 it returns
        ``dxi`` itself, walls unchecked (as the official).
    """
    boundary = _boundary("boundary_points", boundary_points, _SI_DEFAULT_BOUNDARY)
    spec = _si_spec(safety_radius, barrier_gain, magnitude_limit, False, boundary)
    return _si_certificate(spec, _solver(solver), "si_boundary")


# ------------------------------------------------------------------ unicycle
def _uni_arguments(dxu: Any, x: Any, obstacles: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """A unicycle certificate's checked arguments: ``dxu`` (2, N), ``x`` (3, N), obstacles (2, M) or None."""
    checked = _state_array("dxu", dxu, (2,))
    return checked, _state_array("x", x, (3,), checked.shape[1]), _obstacle_array(obstacles)


def _uni_certificate(spec: BarrierSpec, d: float, solver: str, kind: str) -> Callable[..., np.ndarray]:
    """The unicycle certificate: SI points ``d`` ahead, the SI QP (obstacles as extra agents), mapped back."""
    if solver == "testbed":
        tb = _Testbed(spec)

        def f(dxu: np.ndarray, x: np.ndarray, obstacles: np.ndarray | None = None) -> np.ndarray:
            checked, x, obs = _uni_arguments(dxu, x, obstacles)
            n = checked.shape[1]
            if n < 2:
                return dxu  # the very input, as the official returns it
            dxu = checked
            xi = _testbed.si_points(x, d)
            dxi = _testbed.uni_to_si_velocities(dxu, x, d)
            if obs is not None:
                xi = np.hstack((xi, obs))
                dxi = np.hstack((dxi, np.zeros((2, obs.shape[1]))))
            v = tb(dxi, xi)
            if v is None:
                return _failed(kind, n)
            return _testbed.si_to_uni_velocities(v[:, :n], x, d)

        return f

    cert = _Exact(spec)

    def g(dxu: np.ndarray, x: np.ndarray, obstacles: np.ndarray | None = None) -> np.ndarray:
        checked, x, obs = _uni_arguments(dxu, x, obstacles)
        n = checked.shape[1]
        if n < 2:
            return dxu  # the very input, as the official returns it
        dxu = checked
        frame = Frame(x, d)
        u_hat, p = _with_obstacles(robot_major(frame.to_si(dxu)), robot_major(frame.si_points()),
                                   None if obs is None else obs.T)
        u = cert(u_hat, p)
        if u is None:
            return _failed(kind, n)
        return frame.to_uni(np.ascontiguousarray(u[:n]).view(np.complex128).ravel())

    return g


def create_uni_barrier_certificate(
    barrier_gain: float = 100.0,
    safety_radius: float = 0.15,
    projection_distance: float = 0.05,
    velocity_magnitude_limit: float = 0.2,
    *,
    solver: str | None = None,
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
    {solver}

    Returns
    -------
    callable
        ``f(dxu, x) -> dxu_safe``: ``dxu`` (2, N) ``[v; omega]`` in m/s and
        rad/s, ``x`` (3, N) poses; returns a new (2, N) float64 array. With
        N < 2 it returns ``dxu`` itself (as the official).
    """
    barrier_gain = _positive("barrier_gain", barrier_gain)
    safety_radius = _positive("safety_radius", safety_radius)
    d = _positive("projection_distance", projection_distance)
    limit = _positive("velocity_magnitude_limit", velocity_magnitude_limit)
    spec = BarrierSpec(safety_radius + 2 * d, barrier_gain, limit, first_row_full=True)
    f = _uni_certificate(spec, d, _solver(solver), "uni")

    def h(dxu: np.ndarray, x: np.ndarray) -> np.ndarray:
        return f(dxu, x)

    return h


def create_uni_barrier_certificate_with_boundary(
    safety_radius: float = 0.12,
    barrier_gain: float = 150.0,
    projection_distance: float = 0.03,
    velocity_magnitude_limit: float = 0.2,
    boundary_points: np.ndarray | None = None,
    *,
    solver: str | None = None,
) -> Callable[..., np.ndarray]:
    """Barrier certificate for unicycle robots inside the arena, with static obstacles.

    Maps each robot to the single-integrator point ``projection_distance``
    ahead of it, applies the SI certificate with boundary with safety radius
    ``safety_radius + 2 projection_distance`` (walls included: the SI points
    stay half that radius inside the boundary) and maps back. Obstacles join
    the QP as extra agents with nominal velocity zero: their pair, wall and
    speed rows are the robots', their velocities are solved too and dropped
    (as the official), so a robot may pass closer to an obstacle than the
    radius when the QP moves the obstacle's virtual point away.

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
    {solver}

    Returns
    -------
    callable
        ``f(dxu, x, obstacles=None) -> dxu_safe``: ``dxu`` (2, N), ``x``
        (3, N), ``obstacles`` (2, M) points (None or an empty array for
        none); returns a new (2, N) float64 array. With N < 2 it returns
        ``dxu`` itself (as the official, obstacles and walls unchecked).
    """
    safety_radius = _positive("safety_radius", safety_radius)
    barrier_gain = _positive("barrier_gain", barrier_gain)
    d = _positive("projection_distance", projection_distance)
    limit = _positive("velocity_magnitude_limit", velocity_magnitude_limit)
    boundary = _boundary("boundary_points", boundary_points, _UNI_DEFAULT_BOUNDARY)
    spec = BarrierSpec(safety_radius + 2 * d, barrier_gain, limit, first_row_full=False, boundary=boundary)
    return _uni_certificate(spec, d, _solver(solver), "uni_boundary")


def _solve_qp(N: int, vhat: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """``min ||v - vhat||^2  s.t.  A v <= b`` by cvxopt, as the official module's ``_solve_qp``.

    Parameters
    ----------
    N : int
        Number of agents (``2 N`` unknowns).
    vhat : ndarray, 2 N entries
        Nominal velocities, m/s, flattened column-major (a ``(2, N)`` array,
        or ``(2,)`` for one agent).
    A : ndarray, shape (m, 2 N), float64
    b : ndarray, shape (m,)

    Returns
    -------
    ndarray, shape (2, N), or None
        cvxopt's answer when its status is ``'optimal'`` (options as set at
        import, see the module docstring), None otherwise or when cvxopt
        raises while solving.
    """
    return _testbed.solve_qp(N, vhat, A, b)


for _f in (create_si_barrier_certificate, create_si_barrier_certificate_with_boundary,
           create_uni_barrier_certificate, create_uni_barrier_certificate_with_boundary):
    _f.__doc__ = (_f.__doc__ or "").replace("{solver}", _SOLVER_DOC)
del _f

# As the official module does when imported (see the module docstring and docs/barrier.md).
_testbed.set_official_options()


# V1 (legacy) names, importable from here as in V1 (they warn once, naming the V2 name).
from rps.compat import (  # noqa: E402
    create_single_integrator_barrier_certificate,
    create_single_integrator_barrier_certificate_with_boundary,
    create_unicycle_barrier_certificate,
    create_unicycle_barrier_certificate_with_boundary,
)
