"""Neighbourhoods and messages: the 0.8 m disk graph, packet delivery, one-hop spread.

Every function works over arrays with robots on axis -2 (pairwise ``[i, j]`` =
robot *i* about robot *j*) and an optional leading batch axis, so the same
code serves an experiment script (shape ``(N, N)``) and the Monte Carlo engine
(shape ``(B, N, N)``).

The disk graph is *physical*: it is computed from the true positions (what a
robot's radio and direction-of-arrival antenna can reach), never from the
estimates being exchanged, so a deception attack cannot fake a neighbourhood.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import numpy as np

from .streams import Streams
from .validation import as_float_array, check_probability, check_real

__all__ = [
    "DEFAULT_RADIUS_M",
    "pairwise_distances",
    "disk_adjacency",
    "disk_adjacency_kernel",
    "deliver",
    "deliver_kernel",
    "spread",
    "reachable_from",
    "is_connected",
]

#: Sensing and communication range of the paper's experiments (m).
DEFAULT_RADIUS_M = 0.8


def _check_square_bool(name: str, value: np.ndarray) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype != np.bool_:
        raise TypeError(f"{name}: expected a bool array (..., N, N), got dtype {arr.dtype}")
    if arr.ndim < 2 or arr.shape[-1] != arr.shape[-2]:
        raise ValueError(f"{name}: expected shape (..., N, N), got {arr.shape}")
    return arr


def pairwise_distances(x: np.ndarray) -> np.ndarray:
    """Euclidean distances between all pairs of robots.

    Parameters
    ----------
    x : array_like, shape (..., N, d)
        Positions (m).

    Returns
    -------
    numpy.ndarray, shape (..., N, N)
        ``[i, j] = ||x_j - x_i||`` (m), zero on the diagonal.
    """
    x = as_float_array("x", x, min_ndim=2)
    diff = x[..., None, :, :] - x[..., :, None, :]
    return np.sqrt(np.einsum("...ijk,...ijk->...ij", diff, diff))


def disk_adjacency(x_true: np.ndarray, radius: float = DEFAULT_RADIUS_M) -> np.ndarray:
    """The disk graph: robots within ``radius`` of each other are neighbours.

    Parameters
    ----------
    x_true : array_like, shape (..., N, 2)
        True positions (m); the physical range, not the claimed positions.
    radius : float
        Range (m), > 0. A pair exactly at ``radius`` is connected.

    Returns
    -------
    numpy.ndarray of bool, shape (..., N, N)
        Symmetric, no self loops.
    """
    x_true = as_float_array("x_true", x_true, min_ndim=2, trailing=(None, 2))
    radius = check_real("radius", radius, low=0.0, low_open=True)
    return disk_adjacency_kernel(x_true, radius)


def disk_adjacency_kernel(x_true: np.ndarray, radius: float) -> np.ndarray:
    """:func:`disk_adjacency` on a checked float64 ``x_true`` and radius (the team step's form)."""
    # |x_i|^2 + |x_j|^2 - 2 x_i.x_j through one matmul: far cheaper than an (N, N, 2) difference
    # array; the rounding (~1e-15 m^2) only matters for a pair exactly at the range.
    sq = np.einsum("...ik,...ik->...i", x_true, x_true)
    d2 = sq[..., :, None] + sq[..., None, :] - 2.0 * np.matmul(x_true, np.swapaxes(x_true, -1, -2))
    adj = d2 <= radius * radius
    n = x_true.shape[-2]
    adj[..., np.arange(n), np.arange(n)] = False
    return adj


def deliver(adjacency: np.ndarray, streams: Streams | None = None, loss_prob: float = 0.0) -> np.ndarray:
    """Which messages arrive this step: each directed link drops its packet with ``loss_prob``.

    Parameters
    ----------
    adjacency : numpy.ndarray of bool, shape (..., N, N)
        Links in range this step.
    streams : Streams, optional
        Random streams (stream ``"packet_loss"``, uniform draws of shape
        ``(N, N)`` per run). Needed only when ``loss_prob > 0``; with no loss
        nothing is drawn, so adding loss later never shifts other streams.
    loss_prob : float
        Nominal probability in [0, 1] that a packet is lost (no attack needed).

    Returns
    -------
    numpy.ndarray of bool, shape (..., N, N)
        ``[i, j]`` True when robot *i* received robot *j*'s message.
    """
    adjacency = _check_square_bool("adjacency", adjacency)
    loss_prob = check_probability("loss_prob", loss_prob)
    if loss_prob == 0.0:
        return adjacency.copy()
    if not isinstance(streams, Streams):
        raise TypeError(f"streams: expected a Streams when loss_prob > 0, got {type(streams).__name__}")
    n = adjacency.shape[-1]
    want = (n, n) if streams.batch is None else (streams.batch, n, n)
    if want != adjacency.shape:
        raise ValueError(f"streams: draws of shape {want} do not match adjacency {adjacency.shape}")
    return deliver_kernel(adjacency, streams, loss_prob)


def deliver_kernel(adjacency: np.ndarray, streams: Streams, loss_prob: float) -> np.ndarray:
    """:func:`deliver` on checked arguments (the team step's form): a new array, never ``adjacency`` itself."""
    if loss_prob == 0.0:
        return adjacency.copy()
    n = adjacency.shape[-1]
    return adjacency & (streams.uniform("packet_loss", (n, n)) >= loss_prob)


def spread(knowledge: np.ndarray, adjacency: np.ndarray) -> np.ndarray:
    """One hop of boolean knowledge: a robot learns what any neighbour knew.

    Parameters
    ----------
    knowledge : numpy.ndarray of bool, shape (..., N) or (..., N, K)
        What each robot knows (K independent items on the last axis).
    adjacency : numpy.ndarray of bool, shape (..., N, N)
        ``[i, j]`` True when *i* hears *j* this step.

    Returns
    -------
    numpy.ndarray of bool
        Same shape as ``knowledge``: ``known_i or any_j (adj_ij and known_j)``.
    """
    adjacency = _check_square_bool("adjacency", adjacency)
    k = np.asarray(knowledge)
    if k.dtype != np.bool_:
        raise TypeError(f"knowledge: expected a bool array, got dtype {k.dtype}")
    n = adjacency.shape[-1]
    vector = k.ndim == adjacency.ndim - 1
    kk = k[..., None] if vector else k
    if kk.shape[-2] != n:
        raise ValueError(f"knowledge: expected {n} robots on axis -2 (or -1), got shape {k.shape}")
    # Boolean matrix product through float matmul (BLAS) is far faster than any().
    heard = np.matmul(adjacency.astype(np.float32), kk.astype(np.float32)) > 0.5
    out = kk | heard
    return out[..., 0] if vector else out


def reachable_from(sources: np.ndarray, adjacency: np.ndarray) -> np.ndarray:
    """Robots with a path (any number of hops) to at least one source robot.

    Parameters
    ----------
    sources : numpy.ndarray of bool, shape (..., N)
        The source set (for example the P2 leaders).
    adjacency : numpy.ndarray of bool, shape (..., N, N)
        The graph (paths follow ``[i, j]`` links from *i* to *j*).

    Returns
    -------
    numpy.ndarray of bool, shape (..., N)
        True for sources and for every robot that can reach one.
    """
    adjacency = _check_square_bool("adjacency", adjacency)
    reach = np.asarray(sources)
    if reach.dtype != np.bool_ or reach.shape != adjacency.shape[:-1]:
        raise ValueError(f"sources: expected a bool array of shape {adjacency.shape[:-1]}, got {reach.shape}")
    a = adjacency.astype(np.float32)
    for _ in range(adjacency.shape[-1]):
        nxt = reach | (np.matmul(a, reach[..., None].astype(np.float32))[..., 0] > 0.5)
        if np.array_equal(nxt, reach):
            break
        reach = nxt
    return reach


def is_connected(adjacency: np.ndarray) -> np.ndarray:
    """Whether each graph of a (batch of) adjacency matrices is connected.

    Parameters
    ----------
    adjacency : numpy.ndarray of bool, shape (..., N, N)
        Symmetric adjacency.

    Returns
    -------
    numpy.ndarray of bool, shape (...)
        True when every robot reaches robot 0 (a single robot counts as connected).
    """
    adjacency = _check_square_bool("adjacency", adjacency)
    src = np.zeros(adjacency.shape[:-1], dtype=bool)
    src[..., 0] = True
    return np.all(reachable_from(src, adjacency), axis=-1)
