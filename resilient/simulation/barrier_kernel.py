"""The barrier certificate's QP for a batch of runs, in scalar code that runs interpreted or compiled by numba.

One QP per run, ``min |u - u_hat|^2  s.t.  A u <= b`` over the SI velocities
of its ``n`` agents, with the rows of rps's certificates
(:mod:`rps.utilities._qp.rows`, ``docs/barrier.md``): pair rows
``-2 (p_i - p_j)'(u_i - u_j) <= gain h_ij^3``, eight speed rows per agent and,
with a boundary, four wall rows per agent; the rows the speed polygon
implies are dropped as rps drops them. The method is rps's exact one, the
dual active-set method of Goldfarb and Idnani for the Hessian ``2 I``,
warm started from the run's previous active set, and every answer is
certified as rps certifies it: solved afresh on the final active rows with
their factor, every row within ``PRIMAL_TOL (1 + |b|)``, every multiplier at
least ``-DUAL_TOL``; a problem it cannot certify is reported, not guessed.
The factor of ``A_S A_S'`` is computed once per call (the start) and then
updated: a row appended on an addition, Givens rotations on a removal.

Why scalar code: every operation is a correctly rounded IEEE double
operation (``+ - * /``, ``sqrt``, comparisons) in a fixed order, with no
transcendental function, no library reduction and no fused multiply-add,
so the same code gives the same bits interpreted and compiled
(:mod:`resilient.simulation.barrier_numba`), on any machine. The two passes
over all rows have numpy twins (:func:`_candidates_np`, :func:`_slacks_np`:
the same elementwise operations in the same order over arrays), which the
interpreted path (:data:`solve_batch_numpy`) uses in their place.

Per candidate row (``M`` of them, in row-space order): ``idx`` ``(M, 4)``
and ``coef`` ``(M, 4)``, the entries of the padded flat velocity it touches
and their coefficients (``u[2 i], u[2 i + 1]`` per agent, then two dummy
entries that stay 0, which a one-agent row's last two slots point at);
``rows`` ``(M, 3)``: ``b``, ``1 / |a|`` and the tolerance; ``rix`` ``(M, 3)``:
agent ``a``, agent ``b`` (``-1`` for a one-agent row) and the row's index in
the full row space (the pairs ``i < j`` in order, eight polygon rows per
agent, four wall rows per agent).
"""

from __future__ import annotations

import math
import sys
import types
from collections.abc import Callable

import numpy as np

__all__ = ["PRIMAL_TOL", "DUAL_TOL", "FLOOR", "OK", "FAILED", "KERNEL_FUNCTIONS", "NUMPY_TWINS",
           "bind_kernel", "solve_batch", "solve_batch_numpy"]

#: Acceptance tolerances (rps's, :mod:`rps.utilities._qp.active_set`): rows within ``PRIMAL_TOL (1 + |b|)``,
#: multipliers at least ``-DUAL_TOL``.
PRIMAL_TOL = 1e-10
DUAL_TOL = 1e-10
#: Relative floor of a Cholesky diagonal: below it the active rows count as dependent (rps's rule).
FLOOR = 1e-7
#: Status of a run's solve.
OK, FAILED = 0, 1
_NORM_FACTOR = 2.0 * math.sqrt(2.0)  # a pair row's norm over |p_i - p_j|, as rps computes it


def _put(idx, coef, rows, rix, m, a, b, dummy, cax, cay, cbx, cby, rhs, norm, rid):
    """Write candidate row ``m`` (agent ``b = -1``: a one-agent row on the dummies); return ``m + 1``."""
    idx[m, 0], idx[m, 1] = 2 * a, 2 * a + 1
    if b >= 0:
        idx[m, 2], idx[m, 3] = 2 * b, 2 * b + 1
    else:
        idx[m, 2], idx[m, 3] = dummy, dummy + 1
    coef[m, 0], coef[m, 1], coef[m, 2], coef[m, 3] = cax, cay, cbx, cby
    rows[m, 0], rows[m, 1], rows[m, 2] = rhs, 1.0 / norm, PRIMAL_TOL * (1.0 + abs(rhs))
    rix[m, 0], rix[m, 1], rix[m, 2] = a, b, rid
    return m + 1


# Long: the three kinds of rows in row-space order, each with rps's test of whether the polygon implies it.
def _candidates(p, n, geo, normals, limits, has_walls, idx, coef, rows, rix):
    """The rows that can be active at the SI points ``p`` (flat, ``2 n``), in row-space order; their count.

    ``geo``: ``r^2``, the gain, the wall gain, the pair and wall keep factors
    (``4 R_max (1 + 1e-9)``, ``R_max (1 + 1e-9)``) and the four wall offsets
    (upper, lower, right, left). A pair row is kept when
    ``gain h^3 <= |d| 4 R_max (1 + 1e-9)``, a wall row when
    ``0.4 gain h^3 <= R_max (1 + 1e-9)``, as in
    :meth:`rps.utilities._qp.rows.RowSpace.candidates`. Returns -1 when two
    points coincide (a zero pair row with ``b < 0``: infeasible).
    """
    r2, gain, wgain, keep_pair, keep_wall = geo[0], geo[1], geo[2], geo[3], geo[4]
    dummy = 2 * n
    m = 0
    rid = 0
    for i in range(n):
        for j in range(i + 1, n):
            dx = p[2 * i] - p[2 * j]
            dy = p[2 * i + 1] - p[2 * j + 1]
            d2 = dx * dx + dy * dy
            h = d2 - r2
            rhs = gain * (h * h * h)
            dist = math.sqrt(d2)
            if rhs <= dist * keep_pair:
                if d2 == 0.0:
                    return -1
                m = _put(idx, coef, rows, rix, m, i, j, dummy, -2.0 * dx, -2.0 * dy, 2.0 * dx, 2.0 * dy, rhs,
                         dist * _NORM_FACTOR, rid)
            rid += 1
    for i in range(n):
        for k in range(8):
            m = _put(idx, coef, rows, rix, m, i, -1, dummy, normals[k, 0], normals[k, 1], 0.0, 0.0, limits[k], 1.0,
                     rid)
            rid += 1
    if has_walls:
        for i in range(n):
            x, y = p[2 * i], p[2 * i + 1]
            for k in range(4):
                if k == 0:
                    h, cx, cy = geo[5] - y, 0.0, 1.0
                elif k == 1:
                    h, cx, cy = geo[6] + y, 0.0, -1.0
                elif k == 2:
                    h, cx, cy = geo[7] - x, 1.0, 0.0
                else:
                    h, cx, cy = geo[8] + x, -1.0, 0.0
                rhs = wgain * (h * h * h)
                if rhs <= keep_wall:
                    m = _put(idx, coef, rows, rix, m, i, -1, dummy, cx, cy, 0.0, 0.0, rhs, 1.0, rid)
                rid += 1
    return m


def _candidates_np(p, n, geo, normals, limits, has_walls, idx, coef, rows, rix):
    """:func:`_candidates` over arrays: the same operations on each row, in the same order."""
    I, J, pair_idx, poly = _tables(n, normals, limits)  # noqa: E741 - the pair index arrays
    x, y = p[0::2], p[1::2]
    dx, dy = x[I] - x[J], y[I] - y[J]
    d2 = dx * dx + dy * dy
    h = d2 - geo[0]
    rhs_p = geo[1] * (h * h * h)
    dist = np.sqrt(d2)
    keep = rhs_p <= dist * geo[3]
    if np.any(keep & (d2 == 0.0)):
        return -1
    kp = np.flatnonzero(keep)
    mp, m1 = len(kp), len(kp) + 8 * n
    rhs = rhs_p.take(kp)
    rix[:mp, 0], rix[:mp, 1], rix[:mp, 2] = I.take(kp), J.take(kp), kp
    idx[:mp] = pair_idx.take(kp, axis=0)
    dxk, dyk = dx.take(kp), dy.take(kp)
    coef[:mp, 0], coef[:mp, 1], coef[:mp, 2], coef[:mp, 3] = -2.0 * dxk, -2.0 * dyk, 2.0 * dxk, 2.0 * dyk
    rows[:mp, 0], rows[:mp, 2] = rhs, PRIMAL_TOL * (1.0 + np.abs(rhs))
    rows[:mp, 1] = 1.0 / (dist.take(kp) * _NORM_FACTOR)
    # The polygon's rows are the same at every call: one block.
    rix[mp:m1], idx[mp:m1], coef[mp:m1], rows[mp:m1] = poly
    if not has_walls:
        return m1
    hw = np.empty((n, 4))
    hw[:, 0], hw[:, 1], hw[:, 2], hw[:, 3] = geo[5] - y, geo[6] + y, geo[7] - x, geo[8] + x
    rhs_w = geo[2] * (hw * hw * hw)
    kw = np.flatnonzero(rhs_w <= geo[4])
    m = m1 + len(kw)
    rhs, a = rhs_w.ravel().take(kw), kw // 4
    rix[m1:m, 0], rix[m1:m, 1], rix[m1:m, 2] = a, -1, len(I) + 8 * n + kw
    idx[m1:m, 0], idx[m1:m, 1], idx[m1:m, 2], idx[m1:m, 3] = 2 * a, 2 * a + 1, 2 * n, 2 * n + 1
    coef[m1:m, :2], coef[m1:m, 2:] = _WALL_NORMALS.take(kw % 4, axis=0), 0.0
    rows[m1:m, 0], rows[m1:m, 1], rows[m1:m, 2] = rhs, 1.0, PRIMAL_TOL * (1.0 + np.abs(rhs))
    return m


_WALL_NORMALS = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]])  # upper, lower, right, left
_TABLES: dict = {}


def _tables(n, normals, limits):
    """Per team size (and polygon): the pair indices, their slots and the polygon's block of rows (cached)."""
    key = (n, normals.tobytes(), limits.tobytes())
    if key not in _TABLES:
        I, J = np.triu_indices(n, 1)  # noqa: E741 - the pair index arrays
        pair_idx = np.stack([2 * I, 2 * I + 1, 2 * J, 2 * J + 1], axis=1)
        a = np.repeat(np.arange(n), 8)
        rix = np.stack([a, np.full(8 * n, -1), len(I) + np.arange(8 * n)], axis=1)
        idx = np.stack([2 * a, 2 * a + 1, np.full(8 * n, 2 * n), np.full(8 * n, 2 * n + 1)], axis=1)
        coef = np.zeros((8 * n, 4))
        coef[:, :2] = np.tile(normals, (n, 1))
        rhs = np.tile(limits, n)
        rows = np.stack([rhs, np.full(8 * n, 1.0 / 1.0), PRIMAL_TOL * (1.0 + np.abs(rhs))], axis=1)
        _TABLES.clear()  # one team size at a time in practice
        _TABLES[key] = (I, J, pair_idx, (rix, idx, coef, rows))
    return _TABLES[key]


def _slack(r, up, idx, coef, rows):
    """``a_r' u - b_r`` of candidate row ``r`` at the padded flat velocities ``up``."""
    t = (coef[r, 0] * up[idx[r, 0]] + coef[r, 1] * up[idx[r, 1]]) + (
        coef[r, 2] * up[idx[r, 2]] + coef[r, 3] * up[idx[r, 3]])
    return t - rows[r, 0]


def _slacks(m, up, s, idx, coef, rows):
    """Every candidate row's slack at ``up`` into ``s``; the most violated row (largest ``(s - tol) / |a|``,
    first of equals) if one is violated, else -1."""
    p = -1
    best = 0.0
    for r in range(m):
        t = (coef[r, 0] * up[idx[r, 0]] + coef[r, 1] * up[idx[r, 1]]) + (
            coef[r, 2] * up[idx[r, 2]] + coef[r, 3] * up[idx[r, 3]])
        s[r] = t - rows[r, 0]
        v = (s[r] - rows[r, 2]) * rows[r, 1]
        if v > best:
            best = v
            p = r
    return p


def _slacks_np(m, up, s, idx, coef, rows):
    """:func:`_slacks` over arrays: the same operations on each row, in the same order."""
    U = up.take(idx[:m])
    c = coef[:m]
    s[:m] = ((c[:, 0] * U[:, 0] + c[:, 1] * U[:, 1]) + (c[:, 2] * U[:, 2] + c[:, 3] * U[:, 3])) - rows[:m, 0]
    v = (s[:m] - rows[:m, 2]) * rows[:m, 1]
    p = int(np.argmax(v))
    return p if v[p] > 0.0 else -1


def _dot(q, r, coef, rix):
    """``a_q' a_r`` of two candidate rows (over the agents they share)."""
    aq, bq, ar, br = rix[q, 0], rix[q, 1], rix[r, 0], rix[r, 1]
    g = 0.0
    if aq == ar:
        g += coef[q, 0] * coef[r, 0] + coef[q, 1] * coef[r, 1]
    if aq == br:
        g += coef[q, 0] * coef[r, 2] + coef[q, 1] * coef[r, 3]
    if bq >= 0 and bq == ar:
        g += coef[q, 2] * coef[r, 0] + coef[q, 3] * coef[r, 1]
    if bq >= 0 and bq == br:
        g += coef[q, 2] * coef[r, 2] + coef[q, 3] * coef[r, 3]
    return g


def _add_row(r, scale, v, idx, coef):
    """``v += scale a_r`` (padded flat; the dummies get ``scale * 0``)."""
    for c in range(4):
        v[idx[r, c]] += scale * coef[r, c]


def _cholesky(S, k, coef, rix, R, t):
    """Upper factor ``R`` (``A_S A_S' = R' R``) of the rows ``S[:k]``; False when they are (nearly) dependent.

    Entry by entry ``R[j, i] = (G_ij - sum_{q < j} R[q, i] R[q, j]) / R[j, j]``,
    the sum in ascending ``q``, computed a column at a time (``t``, work of
    length ``k``: independent updates, not one long chain of sums).
    """
    big = 1.0
    small = np.inf
    for j in range(k):
        for i in range(j, k):
            t[i] = _dot(S[i], S[j], coef, rix)
        for q in range(j):
            f = R[q, j]
            for i in range(j, k):
                t[i] -= R[q, i] * f
        if not t[j] > 0.0:
            return False
        d = math.sqrt(t[j])
        R[j, j] = d
        for i in range(j + 1, k):
            R[j, i] = t[i] / d
        big = max(big, d)
        small = min(small, d)
    return k == 0 or small >= FLOOR * big


def _forward(R, k, w, y):
    """``y = R'^-1 w`` (the first ``k`` entries; each entry's sum in ascending order)."""
    for i in range(k):
        y[i] = w[i]
    for q in range(k):
        y[q] = y[q] / R[q, q]
        f = y[q]
        for i in range(q + 1, k):
            y[i] -= R[q, i] * f


def _backward(R, k, y, x):
    """``x = R^-1 y`` (the first ``k`` entries; each entry's sum in descending order)."""
    for i in range(k):
        x[i] = y[i]
    for i in range(k - 1, -1, -1):
        x[i] = x[i] / R[i, i]
        f = x[i]
        for q in range(i):
            x[q] -= R[q, i] * f


def _equality(S, k, uh, u, mu, idx, coef, rows, R, w, y):
    """Multipliers ``mu`` of the rows ``S[:k]`` held as equalities (``R`` their factor); ``u = uh - A_S' mu / 2``."""
    for i in range(k):
        w[i] = 2.0 * _slack(S[i], uh, idx, coef, rows)
    _forward(R, k, w, y)
    _backward(R, k, y, mu)
    for e in range(uh.shape[0]):
        u[e] = uh[e]
    for i in range(k):
        _add_row(S[i], -0.5 * mu[i], u, idx, coef)


def _delete(S, mu, R, k, b):
    """Remove the active row at position ``b`` of ``S[:k]`` (and its multiplier); ``R`` the factor of the others.

    Without row ``b`` (column ``b`` of ``R``), the columns after it have one
    entry below the diagonal; Givens rotations of neighbouring rows take it
    out, so the factor is updated in ``O(k^2)`` instead of refactored. False
    when the remaining rows are (nearly) dependent.
    """
    for i in range(b, k - 1):
        S[i] = S[i + 1]
        mu[i] = mu[i + 1]
        for q in range(i + 2):
            R[q, i] = R[q, i + 1]
    big = 1.0
    small = np.inf
    for j in range(k - 1):
        if j >= b:
            x, y = R[j, j], R[j + 1, j]
            r = math.sqrt(x * x + y * y)
            if not r > 0.0:
                return False
            c, s = x / r, y / r
            for i in range(j, k - 1):
                ri, rj = R[j, i], R[j + 1, i]
                R[j, i] = c * ri + s * rj
                R[j + 1, i] = c * rj - s * ri
            R[j + 1, j] = 0.0
        big = max(big, R[j, j])
        small = min(small, R[j, j])
    return k == 1 or small >= FLOOR * big


def _warm(m, uh, u, s, S, k, mu, idx, coef, rows, rix, R, w, y):
    """A valid Goldfarb-Idnani start from a guess ``S[:k]``: drop the rows with negative multipliers until none.

    An active set whose equality optimum has ``mu >= 0`` is the optimum of
    the QP over its rows (as inequalities), a valid start whatever the
    guess. Sets ``u``, ``mu``, ``R`` and the slacks ``s``; returns the
    start's size and the most violated row (-1: none, ``u`` is the answer).
    """
    if k > 0 and not _cholesky(S, k, coef, rix, R, w):
        k = 0
    while k > 0:
        _equality(S, k, uh, u, mu, idx, coef, rows, R, w, y)
        kept = k
        for i in range(k - 1, -1, -1):  # from the end: the positions still to visit do not move
            if mu[i] < 0.0:
                if not _delete(S, mu, R, kept, i):
                    kept = 0
                    break
                kept -= 1
        if kept == k:
            break
        k = kept
    if k == 0:
        for e in range(uh.shape[0]):
            u[e] = uh[e]
    return k, _slacks(m, u, s, idx, coef, rows)


def _direction(p, aa, S, k, s, mu, idx, coef, rix, R, w, y, rv, z):
    """The step of adding row ``p`` (``aa = |a_p|^2``) to ``S[:k]``: ``(r2, t1, t2, block)``.

    With ``w = A_S a_p`` and ``G = A_S A_S'``: ``r2 = aa - w' G^-1 w``, the
    part of ``a_p`` outside the span of ``A_S``; ``rv = G^-1 w``; the primal
    direction ``z = a_p - A_S' rv``. A step ``t`` in ``p``'s multiplier moves
    ``u`` by ``-t z / 2`` and the other multipliers by ``-t rv``: ``t1 = 2 s_p
    / r2`` (infinite when ``a_p`` is in the span) makes ``p`` active, ``t2``
    is where the multiplier at position ``block`` reaches zero first.
    """
    for i in range(k):
        w[i] = _dot(S[i], p, coef, rix)
    _forward(R, k, w, y)
    yy = 0.0
    for i in range(k):
        yy += y[i] * y[i]
    r2 = aa - yy
    _backward(R, k, y, rv)
    for e in range(z.shape[0]):
        z[e] = 0.0
    _add_row(p, 1.0, z, idx, coef)
    for i in range(k):
        _add_row(S[i], -rv[i], z, idx, coef)
    t1 = 2.0 * s[p] / r2 if r2 > 1e-12 * aa else np.inf
    t2 = np.inf
    block = -1
    for i in range(k):
        if rv[i] > 0.0:
            q = mu[i] / rv[i]
            if q < t2:
                t2 = q
                block = i
    return r2, t1, t2, block


def _goldfarb_idnani(m, p, uh, u, s, S, k, mu, idx, coef, rows, rix, R, w, y, rv, z):
    """From a valid start ``S[:k]`` and its most violated row ``p``, add violated rows until none is.

    ``u = uh - A_S' mu / 2`` throughout (Hessian ``2 I``), as in
    :func:`rps.utilities._qp.active_set.dual_active_set`: the full step
    (:func:`_direction`) adds ``p``; a multiplier that reaches zero first
    drops its row and the same ``p`` is tried again. Returns ``(k, steps)``,
    ``k = -1`` on an infeasible problem, dependent rows or more than
    ``4 m + 20`` steps.
    """
    max_iter = 4 * m + 20
    steps = 0
    while p >= 0:
        aa = _dot(p, p, coef, rix)
        mu_p = 0.0
        while True:
            steps += 1
            if steps > max_iter:
                return -1, steps
            r2, t1, t2, block = _direction(p, aa, S, k, s, mu, idx, coef, rix, R, w, y, rv, z)
            t = min(t1, t2)
            if t == np.inf:
                return -1, steps  # a_p is a non-negative combination of active rows: infeasible
            for e in range(uh.shape[0]):
                u[e] -= 0.5 * t * z[e]
            for i in range(k):
                mu[i] -= t * rv[i]
            mu_p += t
            nxt = _slacks(m, u, s, idx, coef, rows)
            if t1 <= t2:
                if k + 2 > R.shape[0]:
                    return -1, steps  # 2 n independent rows already: none can be added (never reached in practice)
                for i in range(k):
                    R[i, k] = y[i]
                R[k, k] = math.sqrt(r2)
                S[k] = p
                mu[k] = mu_p
                k += 1
                break
            if not _delete(S, mu, R, k, block):
                return -1, steps
            k -= 1
        p = nxt
    return k, steps


def _certify(m, uh, u, s, S, k, mu, idx, coef, rows, R, w, y):
    """The answer solved afresh on the active rows ``S[:k]`` with their factor, then the KKT check; True if it passes.

    The fresh solve removes the drift of the iteration's updates;
    stationarity and complementarity hold by construction, so what is
    checked is every row and every multiplier.
    """
    _equality(S, k, uh, u, mu, idx, coef, rows, R, w, y)
    for i in range(k):
        if mu[i] < -DUAL_TOL:
            return False
    return _slacks(m, u, s, idx, coef, rows) < 0


def _keep_active(S, k, rix, act):
    """The active rows' row-space indices into ``act``, ascending (the next call's warm start)."""
    for i in range(k):
        v = rix[S[i], 2]
        j = i - 1
        while j >= 0 and act[j] > v:
            act[j + 1] = act[j]
            j -= 1
        act[j + 1] = v


def _start(act, na, m, rix, S):
    """Positions among this call's candidates of the previous active rows (both in row-space order); their count."""
    k = 0
    r = 0
    for i in range(na):
        while r < m and rix[r, 2] < act[i]:
            r += 1
        if r < m and rix[r, 2] == act[i]:
            S[k] = r
            k += 1
            r += 1
    return k


# Long: one loop over the runs with the work arrays allocated once: each run's candidate rows, start, iteration,
# certification and warm state in order (split, a dozen work arrays would travel between the pieces).
def solve_batch(uh_all, p_all, act, nact, geo, normals, limits, has_walls, out, status):
    """Solve each run's QP: certified SI velocities for the nominal ``uh_all`` at the SI points ``p_all``.

    Parameters
    ----------
    uh_all, p_all : ndarray, shape (B, n, 2), float64
        Nominal SI velocities (m/s) and SI points (m) of each run's agents.
    act : ndarray of int64, shape (B, 2 n)
        Each run's previous active rows (row-space indices, ascending); updated.
    nact : ndarray of int64, shape (B,)
        Their counts (0: no warm start); updated (0 after a failure).
    geo : ndarray, shape (9,)
        ``r^2``, gain, wall gain, pair and wall keep factors, four wall offsets (see :func:`_candidates`).
    normals, limits : ndarray, shapes (8, 2) and (8,)
        The speed polygon.
    has_walls : bool
    out : ndarray, shape (B, n, 2)
        The answers (a failed run's left as it was).
    status : ndarray of int64, shape (B,)
        ``OK`` or ``FAILED`` per run (written).
    """
    B, n = uh_all.shape[0], uh_all.shape[1]
    n2 = 2 * n + 2
    M = n * (n - 1) // 2 + 12 * n
    K = 2 * n + 1
    idx = np.zeros((M, 4), np.int64)
    coef = np.zeros((M, 4))
    rows = np.zeros((M, 3))
    rix = np.zeros((M, 3), np.int64)
    R = np.zeros((K, K))
    S = np.zeros(K, np.int64)
    mu, w, y, rv = np.zeros(K), np.zeros(K), np.zeros(K), np.zeros(K)
    uh, p, u, z, s = np.zeros(n2), np.zeros(2 * n), np.zeros(n2), np.zeros(n2), np.zeros(M)
    for b in range(B):
        for i in range(n):
            for c in range(2):
                uh[2 * i + c] = uh_all[b, i, c]
                p[2 * i + c] = p_all[b, i, c]
        status[b] = FAILED
        na = nact[b]
        nact[b] = 0
        m = _candidates(p, n, geo, normals, limits, has_walls, idx, coef, rows, rix)
        if m < 0:
            continue
        k = _start(act[b], na, m, rix, S)
        k, worst = _warm(m, uh, u, s, S, k, mu, idx, coef, rows, rix, R, w, y)
        k, steps = _goldfarb_idnani(m, worst, uh, u, s, S, k, mu, idx, coef, rows, rix, R, w, y, rv, z)
        # Without a step the start is the answer, already solved afresh and checked.
        if k < 0 or (steps and not _certify(m, uh, u, s, S, k, mu, idx, coef, rows, R, w, y)):
            continue
        status[b] = OK
        for i in range(n):
            for c in range(2):
                out[b, i, c] = u[2 * i + c]
        _keep_active(S, k, rix, act[b])
        nact[b] = k
    return status


#: The kernel's functions, each after the ones it calls (the order they are bound and compiled in).
KERNEL_FUNCTIONS = (
    "_put", "_candidates", "_slack", "_slacks", "_dot", "_add_row", "_cholesky", "_forward", "_backward", "_equality",
    "_delete", "_warm", "_direction", "_goldfarb_idnani", "_certify", "_keep_active", "_start", "solve_batch",
)
#: The interpreted path's numpy twins of the passes over every row.
NUMPY_TWINS: dict[str, Callable] = {"_candidates": _candidates_np, "_slacks": _slacks_np}


def bind_kernel(module: types.ModuleType, names: tuple[str, ...], wrap: Callable[[str, Callable], Callable],
                replace: dict[str, Callable] | None = None) -> dict[str, Callable]:
    """The functions ``names`` of ``module`` (callees first) rebuilt over one namespace, each call bound to its callee.

    Each function is rebuilt from its code object over a copy of the
    module's globals in which ``replace`` and the functions already rebuilt
    (each passed through ``wrap(name, function)``: numba's ``njit``, or
    nothing) stand in for the module's own, so the module keeps its plain
    functions; a name in ``replace`` is not rebuilt. The code objects, hence the operations, are the module's.
    """
    namespace = dict(vars(module))
    namespace.update(replace or {})
    built: dict[str, Callable] = {}
    for name in names:
        if replace and name in replace:
            continue
        f = getattr(module, name)
        g = types.FunctionType(f.__code__, namespace, name, f.__defaults__, f.__closure__)
        g.__module__, g.__qualname__, g.__doc__ = f.__module__, f.__qualname__, f.__doc__
        built[name] = namespace[name] = wrap(name, g)
    return built


#: :func:`solve_batch` with the numpy twins in place of the two passes over every row (the interpreted path).
solve_batch_numpy = bind_kernel(sys.modules[__name__], KERNEL_FUNCTIONS, lambda _, f: f, NUMPY_TWINS)["solve_batch"]
