"""Graph Laplacians and neighbour queries of the Robotarium V2 API.

Laplacians are ``n x n`` float arrays ``L = D - A`` of undirected graphs
(symmetric, rows summing to zero). Random graphs draw from numpy's global
random state (``np.random``) exactly as the official V2 does (same calls, same
order), so after the same ``np.random.seed(s)`` they give the official's
graphs and leave the same state.

V1 name kept for old scripts (warns once): ``cycle_GL``.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from rps._checks import check_matrix, check_real_number, describe
from rps.errors import ArgumentError

__all__ = [
    "completeGL",
    "cycleGL",
    "lineGL",
    "random_connectedGL",
    "randomGL",
    "delta_disk_neighbors",
    "topological_neighbors",
    # V1 (legacy) name, re-exported from rps.compat
    "cycle_GL",
]


def _int_at_least(name: str, value: Any, low: int) -> int:
    """The official's test: a Python ``int`` (numpy integers not) ``>= low``; bools, on which it fails later, too."""
    if isinstance(value, bool) or not (isinstance(value, int) and value >= low):
        raise ArgumentError(f"{name}: expected a Python int >= {low}, got {describe(value)}")
    return int(value)


def _join(L: np.ndarray, pairs: np.ndarray) -> None:
    """Add (in place) the edges ``pairs`` (``E x 2``, distinct, not yet in the graph) to the Laplacian ``L``."""
    i, j = pairs[:, 0], pairs[:, 1]
    L[i, j] = -1.0
    L[j, i] = -1.0
    np.add.at(L, (i, i), 1.0)
    np.add.at(L, (j, j), 1.0)


def _add_random_edges(L: np.ndarray, candidates: np.ndarray, e: int) -> None:
    """Shuffle the candidate pairs (one ``np.random.shuffle`` when any is taken) and join the first ``e``."""
    count = min(e, len(candidates))
    if count > 0:
        np.random.shuffle(candidates)
        _join(L, candidates[:count])


def completeGL(n) -> np.ndarray:
    """Laplacian of the complete graph on ``n >= 1`` nodes: ``n I - 1 1'``.

    Parameters
    ----------
    n : int
        Number of nodes (a Python int, as the official requires).

    Returns
    -------
    numpy.ndarray
        ``n x n`` float64.
    """
    n = _int_at_least("n", n, 1)
    return n * np.eye(n) - np.ones((n, n))


def _path(n: int) -> np.ndarray:
    """``2 I`` minus the first off-diagonals: the path's Laplacian before its end-point corrections."""
    return 2 * np.eye(n) - np.diag(np.ones(n - 1), 1) - np.diag(np.ones(n - 1), -1)


def cycleGL(n) -> np.ndarray:
    """Laplacian of the cycle ``0 - 1 - ... - (n-1) - 0`` on ``n >= 3`` nodes.

    Returns
    -------
    numpy.ndarray
        ``n x n`` float64.
    """
    n = _int_at_least("n", n, 3)
    L = _path(n)
    L[0, n - 1] = L[n - 1, 0] = -1.0
    return L


def lineGL(n) -> np.ndarray:
    """Laplacian of the path ``0 - 1 - ... - (n-1)`` on ``n >= 2`` nodes.

    Returns
    -------
    numpy.ndarray
        ``n x n`` float64.
    """
    n = _int_at_least("n", n, 2)
    L = _path(n)
    L[0, 0] = L[n - 1, n - 1] = 1.0
    return L


def randomGL(v, e) -> np.ndarray:
    """Laplacian of a random graph on ``v`` nodes with ``min(e, v(v-1)/2)`` distinct edges.

    The pairs ``i < j`` in row-major order are shuffled with one
    ``np.random.shuffle`` (none when no edge is taken) and the first ``e`` joined.

    Parameters
    ----------
    v : int
        Number of nodes, >= 1 (a Python int).
    e : int
        Number of edges wanted, >= 0 (a Python int).

    Returns
    -------
    numpy.ndarray
        ``v x v`` float64 (possibly disconnected).
    """
    v = _int_at_least("v", v, 1)
    e = _int_at_least("e", e, 0)
    L = np.zeros((v, v))
    _add_random_edges(L, np.argwhere(np.triu(np.ones((v, v)), 1)), e)
    return L


def random_connectedGL(v, e) -> np.ndarray:
    """Laplacian of a random connected graph: a random tree plus up to ``e`` extra edges.

    Node ``i = 1 .. v-1`` joins node ``np.random.randint(0, i)`` (one call per
    node, in order); then the pairs ``i < j`` not yet joined, in row-major
    order, are shuffled with one ``np.random.shuffle`` (none when ``e`` is 0
    or the graph is complete) and the first ``e`` joined.

    Parameters
    ----------
    v : int
        Number of nodes, >= 1 (a Python int).
    e : int
        Extra edges beyond the ``v - 1`` of the tree, >= 0 (fewer if the graph fills up).

    Returns
    -------
    numpy.ndarray
        ``v x v`` float64, connected.
    """
    v = _int_at_least("v", v, 1)
    e = _int_at_least("e", e, 0)
    L = np.zeros((v, v))
    if v > 1:
        # One scalar draw per node, in order: the draws (and the state after them) are the official's.
        parents = [np.random.randint(0, i) for i in range(1, v)]
        _join(L, np.column_stack((np.arange(1, v), parents)))
    _add_random_edges(L, np.argwhere(np.triu(L == 0, 1)), e)
    return L


def _agent(value: Any, n: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or not 0 <= int(value) < n:
        raise ArgumentError(f"agent: expected an int in 0..{n - 1}, got {describe(value)}")
    return int(value)


def delta_disk_neighbors(poses, agent, delta) -> np.ndarray:
    """Indices of the robots within ``delta`` of robot ``agent`` (itself excluded).

    Parameters
    ----------
    poses : numpy.ndarray
        ``2 x N`` positions or ``3 x N`` poses (m); only the first two rows are read.
    agent : int
        Robot index in ``0..N-1``.
    delta : float
        Disk radius (m); a robot exactly ``delta`` away counts.

    Returns
    -------
    numpy.ndarray
        1-D int64 indices, ascending.
    """
    poses = check_matrix("poses", poses, min_rows=2)
    n = poses.shape[1]
    agent = _agent(agent, n)
    delta = check_real_number("delta", delta)
    others = np.delete(np.arange(n), agent)
    if others.size == 0:
        return others
    d = np.linalg.norm(poses[:2, others] - poses[:2, agent : agent + 1], axis=0)
    return others[d <= delta]


def topological_neighbors(L, agent) -> np.ndarray:
    """Neighbours of ``agent`` in the graph of Laplacian ``L`` (non-zero off-diagonal entries of its row).

    Parameters
    ----------
    L : numpy.ndarray
        ``N x N`` Laplacian (or any weighted adjacency-like matrix); ``N`` is
        its number of rows.
    agent : int
        Node index in ``0..N-1``.

    Returns
    -------
    numpy.ndarray
        1-D int64 indices, ascending.
    """
    if not isinstance(L, np.ndarray) or L.ndim != 2:
        raise ArgumentError(f"L: expected a 2-D ndarray of shape (N, N), got {describe(L)}")
    agent = _agent(agent, L.shape[0])
    if agent >= L.shape[1]:
        raise ArgumentError(f"L: expected at least {agent + 1} columns, got {describe(L)}")
    row = L[agent] != 0
    row[agent] = False
    return np.flatnonzero(row)


from rps.compat import cycle_GL  # noqa: E402  (V1 name, importable from here as in V1)
