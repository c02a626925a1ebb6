"""The testbed's certificate problem, built as the official module builds it and solved as cvxopt solves it.

The ``'testbed'`` mode of :mod:`rps.utilities.barrier_certificates` uses
this module: it states the same dense ``G u <= h`` (same rows, same order,
same floating-point values) and calls ``cvxopt.solvers.qp`` with the same
``P``, ``q`` and options as the official V2 module, so a dry run reproduces
the testbed's loose interior-point answers, not only the exact optimum.

Bit-for-bit agreement needs the same operations in the same order:

* ``h_ij = diff . diff`` goes through the same BLAS ``ddot`` as the
  official's ``np.dot`` (``np.vecdot`` on contiguous rows: which kernel,
  and whether it fuses multiply-adds, depends on the CPU, so an elementwise
  formula matches on some machines only);
* ``h_ij^3`` is the C library's ``pow``, as the official's scalar ``h**3``
  (numpy's vectorised ``np.power`` uses SIMD code on AVX-512 machines that
  rounds differently, and ``h*h*h`` rounds differently everywhere);
* the projection maps rotate with batched ``np.matmul`` of the per-robot
  ``2 x 2`` products (the official multiplies ``T @ R`` first and then the
  vector through BLAS, which fuses a multiply-add; elementwise formulas
  differ in the last bit).

The solver is cvxopt's method, by its clone :mod:`.coneqp` (the same
floating-point operations, so the same answers bit for bit, about twice as
fast) unless ``RPS_QP=cvxopt`` asks for cvxopt itself.

cvxopt's options are the module-level ``cvxopt.solvers.options``: the
official module sets four of them when it is imported, and
:func:`set_official_options` does the same here (see ``docs/barrier.md``).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from rps._environment import qp_backend
from rps.errors import ArgumentError
from rps.utilities._qp import coneqp

__all__ = [
    "OFFICIAL_OPTIONS",
    "set_official_options",
    "solve_qp",
    "si_problem",
    "si_points",
    "uni_to_si_velocities",
    "si_to_uni_velocities",
]

#: The cvxopt options the official module sets at import.
OFFICIAL_OPTIONS = {"show_progress": False, "reltol": 1e-2, "feastol": 1e-2, "maxiters": 50}

# Normals of the official's 8 speed rows, in its order (k * 45 degrees, k = 0..7).
_S = 1 / np.sqrt(2)
_POLYGON = np.array([[1.0, 0.0], [_S, _S], [0.0, 1.0], [-_S, _S], [-1.0, 0.0], [-_S, -_S], [0.0, -1.0], [_S, -_S]])
# Wall rows per robot in the official's order: +y, -y, +x, -x.
_WALLS = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]])


def set_official_options() -> None:
    """Set ``cvxopt.solvers.options`` as importing the official module does (four keys, others untouched)."""
    from cvxopt import solvers

    solvers.options.update(OFFICIAL_OPTIONS)


def solve_qp(N: int, vhat: np.ndarray, A: np.ndarray, b: np.ndarray, *, backend: str | None = None
             ) -> np.ndarray | None:
    """``min ||v - vhat||^2  s.t.  A v <= b`` as ``cvxopt.solvers.qp`` solves it, as the official ``_solve_qp``.

    The solver is :func:`rps.utilities._qp.coneqp.qp` (cvxopt's answers bit
    for bit, itself calling cvxopt where it does not model the problem or the
    options) or, with ``backend='cvxopt'`` or ``RPS_QP=cvxopt``, cvxopt itself.

    Parameters
    ----------
    N : int
        Number of agents; ``v`` has ``2 N`` entries, returned as ``(2, N)``.
    vhat : ndarray, 2 N entries
        Nominal velocities, m/s, flattened in column-major order (a ``2 x N``
        array gives ``[u_0x, u_0y, u_1x, ...]``).
    A : ndarray, shape (m, 2 N)
        Constraint rows (float64).
    b : ndarray, shape (m,)
        Right-hand sides.
    backend : {'clone', 'cvxopt'} or None, keyword-only
        None reads ``RPS_QP`` (:func:`rps._environment.qp_backend`).

    Returns
    -------
    ndarray, shape (2, N), or None
        cvxopt's answer when its status is ``'optimal'``; None for any other
        status or any exception raised while stating or solving the problem
        (cvxopt's options as they stand in ``cvxopt.solvers.options``).
    """
    from cvxopt import matrix

    if backend is None:
        backend = qp_backend()
    if backend == "cvxopt":
        from cvxopt.solvers import qp
    elif backend == "clone":
        qp = coneqp.qp
    else:
        raise ArgumentError(f"backend: expected 'clone', 'cvxopt' or None, got {backend!r}")
    # Stated outside the try, as the official: a bad N or vhat raises, a solver failure returns None.
    P = _objective(2 * N)
    q = matrix(-2.0 * vhat.reshape(-1, order="F"))
    try:
        sol = qp(P, q, matrix(A), matrix(b))
        if sol["status"] == "optimal":
            return np.reshape(sol["x"], (2, N), order="F")
    except Exception:  # noqa: BLE001 - the official treats any solver error as a failed QP
        pass
    return None


@functools.lru_cache(maxsize=16)
def _objective(size: int) -> Any:
    """The official's ``P = 2 I`` (a cvxopt ``spmatrix``), built once per size: cvxopt only reads it."""
    from cvxopt import spmatrix

    return spmatrix(2.0, range(size), range(size), (size, size))


@functools.lru_cache(maxsize=16)
def _template(n: int, walls: bool, magnitude_limit: float) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The rows of :func:`si_problem` that do not depend on the positions, built once per team size.

    Returns ``A`` and ``b`` with the wall and speed rows filled (the pair rows
    and wall bounds zero) and the pair index arrays ``(I, J, pair rows)``.
    Callers copy ``A`` and ``b`` before filling them.
    """
    I, J = np.triu_indices(n, k=1)  # noqa: E741 - the pair index arrays
    P = I.shape[0]
    k_walls = 4 if walls else 0
    rows = P + (k_walls + 8) * n
    A = np.zeros((rows, 2 * n))
    b = np.zeros(rows)
    robot = np.arange(n)
    first = P
    if walls:
        wall_rows = first + 4 * robot[:, None] + np.arange(4)
        A[wall_rows, 2 * robot[:, None] + np.array([1, 1, 0, 0])] = _WALLS.sum(axis=1)
        first += 4 * n
    for k in range(8):
        A[first + 8 * robot + k, 2 * robot] = _POLYGON[k, 0]
        A[first + 8 * robot + k, 2 * robot + 1] = _POLYGON[k, 1]
    lim = magnitude_limit * np.cos(np.pi / 8)
    bounds = np.full(8, lim)
    if not walls:
        bounds[0] = magnitude_limit
    b[first:] = np.tile(bounds, n)
    # Flat positions in A of the pair rows' four entries (-2 dx, -2 dy at robot i; 2 dx, 2 dy at robot j).
    pr = np.arange(P)
    cols = 2 * n
    flat = np.concatenate((pr * cols + 2 * I, pr * cols + 2 * I + 1, pr * cols + 2 * J, pr * cols + 2 * J + 1))
    for arr in (A, b, I, J, flat):
        arr.setflags(write=False)
    return A, b, (I, J, flat)


def si_problem(x: np.ndarray, safety_radius: float, barrier_gain: float, magnitude_limit: float,
               boundary: tuple | np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The official SI certificate's ``A`` and ``b`` for points ``x`` (2 or 3, N), vectorised.

    Rows in the official order: pairs ``i < j`` (row-major), then with a
    boundary four wall rows per agent, then eight speed rows per agent. The
    first speed row's bound is ``magnitude_limit`` without a boundary and
    ``magnitude_limit cos(pi/8)`` with one (as the official).
    """
    n = x.shape[1]
    template_A, template_b, (I, J, flat) = _template(n, boundary is not None, float(magnitude_limit))  # noqa: E741
    A = template_A.copy()
    b = template_b.copy()
    P = I.shape[0]
    diff = x[:2, I] - x[:2, J]
    rows = np.ascontiguousarray(diff.T)  # one contiguous pair difference per row, as the official's `diff`
    h = np.vecdot(rows, rows) - safety_radius**2
    # The same four products per pair as the official's row-by-row fill, written in one scatter.
    A.reshape(-1)[flat] = np.concatenate((-2 * diff, 2 * diff), axis=None)
    b[:P] = barrier_gain * _cubes(h)
    if boundary is not None:
        bp = boundary
        half = safety_radius / 2
        px, py = x[0], x[1]
        margins = np.stack([bp[3] - half - py, py - bp[2] - half, bp[1] - half - px, px - bp[0] - half], axis=1)
        b[P:P + 4 * n] = (0.4 * barrier_gain * _cubes(margins)).ravel()
    return A, b


def _cubes(v: np.ndarray) -> np.ndarray:
    """``v ** 3`` elementwise by the C library's ``pow``, as the official's scalar ``**`` (see the module docstring)."""
    return np.array([t**3 for t in v.ravel().tolist()], dtype=np.float64).reshape(v.shape)


def si_points(x: np.ndarray, d: float) -> np.ndarray:
    """The SI points ``d`` ahead of poses ``x`` (3, N), as the official ``uni_to_si_states``."""
    return x[0:2, :] + d * np.array([np.cos(x[2, :]), np.sin(x[2, :])])


def _batched(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per-robot ``M[i] @ v[:, i]`` for ``M`` (N, 2, 2) and ``v`` (2, N), as a new (2, N) array."""
    return np.matmul(M, v.T[:, :, None])[:, :, 0].T.copy()


def uni_to_si_velocities(dxu: np.ndarray, x: np.ndarray, d: float) -> np.ndarray:
    """``[v; omega]`` (2, N) to the SI points' velocities: ``(R(theta) T) dxu``, ``T = diag(1, d)``."""
    c, s = np.cos(x[2]), np.sin(x[2])
    M = np.empty((x.shape[1], 2, 2))
    M[:, 0, 0] = c
    M[:, 0, 1] = -s * d
    M[:, 1, 0] = s
    M[:, 1, 1] = c * d
    return _batched(M, dxu)


def si_to_uni_velocities(dxi: np.ndarray, x: np.ndarray, d: float) -> np.ndarray:
    """SI points' velocities (2, N) to ``[v; omega]``: ``(T R(-theta)) dxi``, ``T = diag(1, 1/d)``."""
    c, s = np.cos(x[2]), np.sin(x[2])
    inv = 1 / d
    M = np.empty((x.shape[1], 2, 2))
    M[:, 0, 0] = c
    M[:, 0, 1] = s
    M[:, 1, 0] = inv * -s
    M[:, 1, 1] = inv * c
    return _batched(M, dxi)

