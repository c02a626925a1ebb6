"""Graph Laplacians and neighbour queries of the Robotarium V2 API.

Laplacians are ``n x n`` float arrays ``L = D - A`` of undirected graphs
(symmetric, rows summing to zero). Random graphs draw from numpy's global
random state (``np.random``) like the official code, so ``np.random.seed(s)``
makes a script reproducible.

V1 name kept for old scripts (warns once): ``cycle_GL``.
"""

from __future__ import annotations

import numpy as np
from rps._checks import check_array, check_int, check_real, describe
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


def _laplacian(n: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Laplacian of the undirected graph on ``n`` nodes with edges ``(rows[k], cols[k])``."""
    A = np.zeros((n, n))
    A[rows, cols] = 1.0
    A[cols, rows] = 1.0
    np.fill_diagonal(A, 0.0)
    return np.diag(A.sum(axis=1)) - A


def completeGL(n) -> np.ndarray:
    """Laplacian of the complete graph on ``n >= 1`` nodes: ``n I - 1 1'``.

    Returns
    -------
    numpy.ndarray
        ``n x n`` float64.
    """
    n = check_int("n", n, 1)
    return n * np.eye(n) - np.ones((n, n))


def cycleGL(n) -> np.ndarray:
    """Laplacian of the cycle ``0 - 1 - ... - (n-1) - 0`` on ``n >= 3`` nodes.

    Returns
    -------
    numpy.ndarray
        ``n x n`` float64.
    """
    n = check_int("n", n, 3)
    i = np.arange(n)
    return _laplacian(n, i, (i + 1) % n)


def lineGL(n) -> np.ndarray:
    """Laplacian of the path ``0 - 1 - ... - (n-1)`` on ``n >= 2`` nodes.

    Returns
    -------
    numpy.ndarray
        ``n x n`` float64.
    """
    n = check_int("n", n, 2)
    i = np.arange(n - 1)
    return _laplacian(n, i, i + 1)


def _upper_pairs(v: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(v, k=1)


def randomGL(v, e) -> np.ndarray:
    """Laplacian of a random graph on ``v`` nodes with ``min(e, v(v-1)/2)`` distinct edges (uniformly chosen).

    Parameters
    ----------
    v : int
        Number of nodes, >= 1.
    e : int
        Number of edges wanted, >= 0.

    Returns
    -------
    numpy.ndarray
        ``v x v`` float64 (possibly disconnected).
    """
    v = check_int("v", v, 1)
    e = check_int("e", e, 0)
    rows, cols = _upper_pairs(v)
    pick = np.random.permutation(rows.size)[: min(e, rows.size)]
    return _laplacian(v, rows[pick], cols[pick])


def random_connectedGL(v, e) -> np.ndarray:
    """Laplacian of a random connected graph: a random spanning tree plus up to ``e`` extra edges.

    The tree joins each node of a random order to a uniformly chosen earlier
    one; the extra edges are drawn uniformly among the pairs not yet joined.

    Parameters
    ----------
    v : int
        Number of nodes, >= 1.
    e : int
        Extra edges beyond the ``v - 1`` of the tree, >= 0 (fewer if the graph fills up).

    Returns
    -------
    numpy.ndarray
        ``v x v`` float64, connected.
    """
    v = check_int("v", v, 1)
    e = check_int("e", e, 0)
    order = np.random.permutation(v)
    if v > 1:
        parents = (np.random.random_sample(v - 1) * np.arange(1, v)).astype(np.int64)
        tree_a, tree_b = order[1:], order[parents]
    else:
        tree_a = tree_b = np.zeros(0, dtype=np.int64)
    A = np.zeros((v, v), dtype=bool)
    A[tree_a, tree_b] = A[tree_b, tree_a] = True
    rows, cols = _upper_pairs(v)
    free = ~A[rows, cols]
    rows, cols = rows[free], cols[free]
    pick = np.random.permutation(rows.size)[: min(e, rows.size)]
    return _laplacian(v, np.concatenate((tree_a, rows[pick])), np.concatenate((tree_b, cols[pick])))


def delta_disk_neighbors(poses, agent, delta) -> np.ndarray:
    """Indices of the robots within ``delta`` of robot ``agent`` (itself excluded).

    Parameters
    ----------
    poses : numpy.ndarray
        ``2 x N`` positions or ``3 x N`` poses (m).
    agent : int
        Robot index in ``0..N-1``.
    delta : float
        Disk radius (m), >= 0; a robot exactly ``delta`` away counts.

    Returns
    -------
    numpy.ndarray
        1-D int64 indices, ascending.
    """
    if not isinstance(poses, np.ndarray) or poses.ndim != 2 or poses.shape[0] not in (2, 3):
        raise ArgumentError(f"poses: expected an ndarray of shape (2 or 3, N), got {describe(poses)}")
    poses = check_array("poses", poses, (poses.shape[0], None))
    agent = check_int("agent", agent, 0, poses.shape[1] - 1)
    delta = check_real("delta", delta, 0.0)
    d = np.hypot(poses[0] - poses[0, agent], poses[1] - poses[1, agent])
    close = d <= delta
    close[agent] = False
    return np.flatnonzero(close)


def topological_neighbors(L, agent) -> np.ndarray:
    """Neighbours of ``agent`` in the graph of Laplacian ``L`` (non-zero off-diagonal entries of its row).

    Parameters
    ----------
    L : numpy.ndarray
        ``N x N`` Laplacian (or any weighted adjacency-like matrix).
    agent : int
        Node index in ``0..N-1``.

    Returns
    -------
    numpy.ndarray
        1-D int64 indices, ascending.
    """
    if not isinstance(L, np.ndarray) or L.ndim != 2 or L.shape[0] != L.shape[1]:
        raise ArgumentError(f"L: expected a square ndarray of shape (N, N), got {describe(L)}")
    L = check_array("L", L, (L.shape[0], L.shape[0]))
    agent = check_int("agent", agent, 0, L.shape[0] - 1)
    row = L[agent] != 0
    row[agent] = False
    return np.flatnonzero(row)


from rps.compat import cycle_GL  # noqa: E402  (V1 name, importable from here as in V1)
