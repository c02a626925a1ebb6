"""The rows of the certificate QP in sparse form, and which of them can be active.

The full row space, in this order: one pair row per ``i < j``
(``-2 (p_i - p_j)' (u_i - u_j) <= gain h_ij^3``, ``h_ij = |p_i - p_j|^2 - r^2``),
eight speed rows per agent, and with a boundary four wall rows per agent
(``u_y <= 0.4 gain (y_max - r/2 - y_i)^3`` and likewise). Every row touches
one agent or two, so :class:`SparseRows` stores four ``(index, coefficient)``
slots per row and products with ``A`` are one gather or one bincount: no
dense ``A`` and no BLAS matrix-vector product (multithreaded BLAS on small
matrices was measured 10-50 times slower on a loaded machine).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rps.utilities._qp.geometry import PAIR_SIGNS, POLYGON_NORMALS, WALL_NORMALS, BarrierSpec, polygon_max_speed
from rps.utilities._qp.linalg import lapack

__all__ = ["SparseRows", "Active", "PointRows", "RowSpace"]

_DUMMIES = np.zeros(2)  # the two padding entries of a flat velocity (always 0)
_ROWS = np.arange(256, dtype=np.intp)[:, None]


def _row_numbers(k: int) -> np.ndarray:
    """``arange(k)[:, None]`` (a cached view for the usual sizes)."""
    global _ROWS
    if k > _ROWS.shape[0]:
        _ROWS = np.arange(2 * k, dtype=np.intp)[:, None]
    return _ROWS[:k]


@dataclass
class SparseRows:
    """Rows ``sum_a coef[r, a] u[idx[r, a]] <= b[r]`` of the QP, ``u`` flattened robot-major (2 n,).

    A single-agent row has two coefficients and two zero-coefficient slots on
    the dummy entries ``2 n, 2 n + 1``. The solver works on *padded* flat
    velocities ``(2 n + 2,)``, the two dummies last and always 0
    (:meth:`pad`); :meth:`apply` takes an ``(n, 2)`` array.

    Attributes
    ----------
    n : int
        Number of agents.
    idx : ndarray of int, shape (m, 4)
        Entries of ``u`` (with the two dummies appended) each row touches.
    coef : ndarray, shape (m, 4)
        Their coefficients.
    b : ndarray, shape (m,)
    norms : ndarray, shape (m,)
        Euclidean norms of the rows.
    ids : ndarray of int, shape (m,)
        Index of each row in the full row space (pairs, polygon, walls).
    """

    n: int
    idx: np.ndarray
    coef: np.ndarray
    b: np.ndarray
    norms: np.ndarray
    ids: np.ndarray

    def pad(self, u: np.ndarray) -> np.ndarray:
        """``u`` (n, 2) as a padded flat vector (2 n + 2,)."""
        return np.concatenate((u.ravel(), _DUMMIES))

    def active(self, S: np.ndarray) -> Active:
        """The rows ``S`` (index array), gathered once for repeated products."""
        # take(): several times faster than fancy indexing for row gathers of these sizes.
        return Active(self.idx.take(S, axis=0), self.coef.take(S, axis=0), self.b.take(S), 2 * self.n + 2)

    def times(self, up: np.ndarray) -> np.ndarray:
        """``A u`` for a padded ``u``."""
        return np.einsum("ij,ij->i", self.coef, up.take(self.idx))

    def apply(self, u: np.ndarray) -> np.ndarray:
        """``A u`` for ``u`` (n, 2)."""
        return self.times(self.pad(u))

    def gram_col(self, S, p: int) -> np.ndarray:
        """``A_S a_p`` (k,)."""
        idx, coef = self.idx[S], self.coef[S]
        same = idx[:, :, None] == self.idx[p][None, None, :]
        return np.einsum("rab,ra,b->r", same, coef, self.coef[p])

    def row(self, p: int) -> np.ndarray:
        """Row ``p`` of ``A`` as a padded flat vector (2 n + 2,); the dummies stay 0."""
        g = np.zeros(2 * self.n + 2)
        np.add.at(g, self.idx[p], self.coef[p])
        g[-2:] = 0.0
        return g

    def dense(self) -> np.ndarray:
        """``A`` as a dense (m, 2 n) array (the fallback's KKT check only)."""
        g = np.zeros((len(self.b), 2 * self.n + 2))
        np.add.at(g, (np.arange(len(self.b))[:, None], self.idx), self.coef)
        return g[:, :-2]


class Active:
    """A subset of rows gathered once: ``A_S u``, ``A_S' lam`` and ``A_S A_S'`` without re-indexing."""

    __slots__ = ("idx", "coef", "b", "width")

    def __init__(self, idx: np.ndarray, coef: np.ndarray, b: np.ndarray, width: int) -> None:
        self.idx, self.coef, self.b, self.width = idx, coef, b, width

    def times(self, up: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", self.coef, up.take(self.idx))

    def times_t(self, lam: np.ndarray) -> np.ndarray:
        """``A_S' lam`` padded (the dummies' coefficients are 0, so they stay 0)."""
        return np.bincount(self.idx.ravel(), (self.coef * lam[:, None]).ravel(), self.width)

    def gram_lower(self) -> np.ndarray:
        """Lower triangle of ``A_S A_S'`` (Fortran order; the upper part is not referenced).

        ``A_S`` is scattered densely, its rows in C order, which is ``A_S'``
        in Fortran order: one ``dsyrk`` without a copy (5 us for 33 rows of 24
        robots, against 18 us for ``einsum``). Beyond ``_BLOCK`` rows OpenBLAS
        runs ``dsyrk`` on several threads, which on a loaded machine took
        20-28 ms instead of 0.06-0.5 ms (measured here at 96-300 rows), so
        larger sets go in blocks of ``_BLOCK`` rows: ``dsyrk`` on the diagonal
        blocks, ``dgemm`` below them, each small enough to stay on one thread.
        """
        k = self.idx.shape[0]
        dense = np.zeros((k, self.width))
        dense[_row_numbers(k), self.idx] = self.coef  # the slots of a row are distinct
        if k <= _BLOCK:
            return lapack.dsyrk(1.0, dense.T, trans=1, lower=1)
        G = np.zeros((k, k), order="F")
        for i in range(0, k, _BLOCK):
            Di = dense[i:i + _BLOCK].T
            G[i:i + _BLOCK, i:i + _BLOCK] = lapack.dsyrk(1.0, Di, trans=1, lower=1)
            for j in range(i + _BLOCK, k, _BLOCK):
                G[j:j + _BLOCK, i:i + _BLOCK] = lapack.dgemm(1.0, dense[j:j + _BLOCK].T, Di, trans_a=1)
        return G


# Rows per BLAS call in the Gram matrix: up to 64 rows (of up to 102 columns) OpenBLAS stays on one thread.
_BLOCK = 64


@dataclass
class PointRows:
    """The data of the rows that depend on the SI points, for one call.

    Attributes
    ----------
    d_pair : ndarray, shape (P, 2)
        ``p_i - p_j`` per pair, m.
    b_pair : ndarray, shape (P,)
        ``gain h^3``.
    dist2_pair : ndarray, shape (P,)
        Squared distances, m^2.
    b_wall : ndarray, shape (n, 4) or None
        Wall right-hand sides (upper, lower, right, left), m/s.
    """

    d_pair: np.ndarray
    b_pair: np.ndarray
    dist2_pair: np.ndarray
    b_wall: np.ndarray | None


class RowSpace:
    """Index data of the full row space for ``n`` agents and its candidate rows per call.

    Parameters
    ----------
    spec : BarrierSpec
        Certificate parameters.
    n : int
        Number of agents (robots, and obstacles appended as agents), >= 1.
    """

    def __init__(self, spec: BarrierSpec, n: int) -> None:
        self.spec, self.n = spec, n
        I, J = np.triu_indices(n, k=1)  # noqa: E741 - the pair index arrays
        self.I, self.J = I.astype(np.intp), J.astype(np.intp)
        self.n_pairs = len(self.I)
        self.limits = spec.limits
        self.r_max = polygon_max_speed(self.limits)
        self.n_walls = 4 if spec.boundary is not None else 0
        #: Size of the full row space (pairs, polygon, walls).
        self.n_rows = self.n_pairs + n * (8 + self.n_walls)
        if spec.boundary is not None:
            x_min, x_max, y_min, y_max = spec.boundary
            half = spec.safety_radius / 2
            self._wall_offset = np.array([y_max - half, -(y_min + half), x_max - half, -(x_min + half)])
        # Entries of u each pair row touches (agent i's two, then agent j's).
        self._pair_slots = np.stack([2 * self.I, 2 * self.I + 1, 2 * self.J, 2 * self.J + 1], axis=1)
        self._full: SparseRows | None = None
        self._always = np.zeros(0, dtype=bool)

    def point_rows(self, p: np.ndarray) -> PointRows:
        """Pair and wall data at the SI points ``p`` (n, 2), m."""
        s = self.spec
        d_pair = p.take(self.I, axis=0)
        d_pair -= p.take(self.J, axis=0)
        dx, dy = d_pair[:, 0], d_pair[:, 1]
        dist2 = dx * dx + dy * dy
        h = dist2 - s.safety_radius**2
        b_pair = s.barrier_gain * (h * h * h)
        b_wall = None
        if s.boundary is not None:
            # Distances to the four wall margins (upper, lower, right, left): offset - n'p.
            hw = self._wall_offset - p @ WALL_NORMALS.T
            b_wall = (0.4 * s.barrier_gain) * (hw * hw * hw)
        return PointRows(d_pair, b_pair, dist2, b_wall)

    def full(self) -> SparseRows:
        """Every row of the full row space, cached; per call only the pair coefficients, the
        right sides and the pair norms are rewritten (by :meth:`candidates`)."""
        if self._full is None:
            n, P = self.n, self.n_pairs
            dummies = (2 * n, 2 * n + 1)
            idx = [self._pair_slots]
            coef = [np.zeros((P, 4))]
            b = [np.zeros(P)]
            for normals, rhs in ((POLYGON_NORMALS, self.limits), (WALL_NORMALS, None)):
                if rhs is None and not self.n_walls:
                    continue
                k = normals.shape[0]
                agent = np.repeat(np.arange(n, dtype=np.intp), k)
                idx.append(np.stack([2 * agent, 2 * agent + 1, np.full(n * k, dummies[0]),
                                     np.full(n * k, dummies[1])], axis=1))
                c = np.zeros((n * k, 4))
                c[:, :2] = np.tile(normals, (n, 1))
                coef.append(c)
                b.append(np.zeros(n * k) if rhs is None else np.tile(rhs, n))
            self._full = SparseRows(n, np.concatenate(idx), np.concatenate(coef), np.concatenate(b),
                                    np.ones(self.n_rows), np.arange(self.n_rows))
            # Rows that are candidates whatever the points: the polygon's.
            self._always = np.zeros(self.n_rows, dtype=bool)
            self._always[P:P + 8 * n] = True
        return self._full

    def candidates(self, rows: PointRows, drop: bool = True) -> SparseRows:
        """The rows that can be active, in sparse form, in the order of the full row space.

        A pair row is implied by the two polygons (so dropped) when
        ``4 |p_i - p_j| R_max <= gain h^3``: its left side is at most
        ``2 |d| (|u_i| + |u_j|) <= 4 |d| R_max``; a wall row when its right
        side is at least ``R_max``. The feasible set, hence the answer, is
        unchanged (a 1e-9 relative margin keeps rows redundant only up to
        rounding). ``drop=False`` keeps every row.
        """
        full = self.full()
        n, P = self.n, self.n_pairs
        margin = 1.0 + 1e-9
        keep = self._always.copy() if drop else np.ones(self.n_rows, dtype=bool)
        if P:
            # -2 d'(u_i - u_j): coefficients -2d on agent i, +2d on agent j.
            d, bp = rows.d_pair, rows.b_pair
            dist = np.sqrt(rows.dist2_pair)
            np.multiply(d[:, None, :], PAIR_SIGNS, out=full.coef[:P].reshape(P, 2, 2))
            full.b[:P] = bp
            np.multiply(dist, 2.0 * math.sqrt(2.0), out=full.norms[:P])
            if drop:
                np.less_equal(bp, dist * (4.0 * self.r_max * margin), out=keep[:P])
        if self.n_walls:
            # A wall row n'u_i <= b with b >= R_max is implied by the polygon
            # (|n| = 1): agents more than ~0.15 m from a wall margin drop it.
            assert rows.b_wall is not None  # internal invariant: a boundary gives wall rows
            bw = rows.b_wall.ravel()
            first = P + 8 * n
            full.b[first:] = bw
            if drop:
                np.less_equal(bw, self.r_max * margin, out=keep[first:])
        k = np.flatnonzero(keep)
        return SparseRows(n, full.idx.take(k, axis=0), full.coef.take(k, axis=0), full.b.take(k),
                          full.norms.take(k), k)
