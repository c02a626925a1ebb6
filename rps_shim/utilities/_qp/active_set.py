"""The exact solver: a dual active-set method (Goldfarb-Idnani) for ``min |u - u_hat|^2 s.t. A u <= b``.

The objective's Hessian is ``2 I``, so the problem is the Euclidean
projection of ``u_hat`` on a polyhedron: strictly convex, a unique answer.
An answer is returned only after a KKT check (:func:`dual_active_set`):
a fresh solve on the final active set (stationarity and complementarity by
construction), every row satisfied within ``PRIMAL_TOL (1 + |b|)`` and every
multiplier at least ``-DUAL_TOL``.
"""

from __future__ import annotations

import math

import numpy as np
from rps.utilities._qp.linalg import cho_solve, cholesky_lower, tri
from rps.utilities._qp.rows import Active, SparseRows

__all__ = ["PRIMAL_TOL", "DUAL_TOL", "dual_active_set"]

# Acceptance tolerances of an answer (KKT check), in the units of the rows
# (m^2/s for the pair rows) and of the multipliers.
PRIMAL_TOL = 1e-10
DUAL_TOL = 1e-10



def _factor(act: Active) -> np.ndarray | None:
    """Lower Cholesky factor of ``A_S A_S'``, or None when the rows are (nearly) dependent."""
    if act.idx.shape[0] == 0:
        return np.zeros((0, 0))
    return cholesky_lower(act.gram_lower())


def _unique(rows, m: int) -> np.ndarray:
    """``rows`` (indices below ``m``) as an index array, first occurrences kept in order."""
    S = np.asarray(rows, dtype=np.intp).ravel()
    if len(S) > 1:
        seen = np.zeros(m, dtype=bool)
        seen[S] = True
        if np.count_nonzero(seen) < len(S):  # rare: only a caller's own list can repeat rows
            _, first = np.unique(S, return_index=True)
            S = S[np.sort(first)]
    return S


# Rounds of the warm start before Goldfarb-Idnani takes over (each round: one factorization).
_WARM_ROUNDS = 3


def _warm_start(R: SparseRows, up_hat: np.ndarray, S: np.ndarray, tol: np.ndarray):
    """A valid Goldfarb-Idnani start near the answer, from a guess ``S`` of the active rows.

    An active set whose equality optimum has ``lam >= 0`` is the optimum of
    the QP over those rows, a valid starting point. From the previous step's
    active set, a few rounds of "keep the rows with lam >= 0, add every
    violated row" usually land on the answer in one or two factorizations
    instead of one Goldfarb-Idnani step per changed row.

    A row counts as violated when its slack ``A u - b`` exceeds ``tol``
    (``inf`` for rows that must never be added).

    Returns ``(S, L, lam, up, s, done)``: rows, factor, multipliers, padded
    velocities, every row's slack (``S`` empty when no start was found; then
    ``up`` is ``up_hat``) and whether no row is violated (the answer).
    """
    b = R.b
    act = R.active(S)
    L = _factor(act) if len(S) else None
    rounds = 0
    while L is not None and len(S):
        lam = cho_solve(L, 2.0 * (act.times(up_hat) - act.b))
        if lam.min() < 0.0:
            # Drop every row with a negative multiplier at once (fewer
            # refactorings than one at a time).
            S = S[lam >= 0.0]
            act = R.active(S)
            L = _factor(act)
            continue
        up = up_hat - 0.5 * act.times_t(lam)
        s = R.times(up) - b
        rounds += 1
        viol = np.flatnonzero(s > tol)
        if rounds > _WARM_ROUNDS or len(viol) == 0:
            return S, L, lam, up, s, len(viol) == 0
        in_s = np.zeros(b.shape[0], dtype=bool)  # a mask, not np.isin: its np.unique imports numpy.ma, and costs more
        in_s[S] = True
        S_try = np.concatenate([S, viol[~in_s[viol]]])
        act_try = R.active(S_try)
        L_try = _factor(act_try)
        if L_try is None:
            return S, L, lam, up, s, False  # keep the valid start S; Goldfarb-Idnani adds the rest
        # The next round drops the rows of S_try whose multipliers come out negative.
        S, act, L = S_try, act_try, L_try
    s = R.times(up_hat) - b
    return np.zeros(0, dtype=np.intp), np.zeros((0, 0)), np.zeros(0), up_hat.copy(), s, not np.any(s > tol)


# Long: Goldfarb-Idnani's iteration (add the most violated row, drop rows whose multiplier reaches zero) with
# the Cholesky factor's growth and refactoring in one place; split, the factor's updates would scatter.
def dual_active_set(R: SparseRows, u_hat: np.ndarray, start, max_iter: int | None = None, *,
                    start_unique: bool = False):
    """Projection of ``u_hat`` on ``{u : A u <= b}`` (Goldfarb-Idnani, Hessian ``2 I``).

    The method keeps a set ``S`` of active rows with multipliers
    ``lam >= 0`` and ``u = u_hat - A_S' lam / 2`` optimal for the rows of
    ``S`` alone; it adds the most violated row (after dividing by the row
    norm), moving ``u`` in the null space of ``A_S`` and dropping rows whose
    multiplier reaches zero first. The Cholesky factor of ``A_S A_S'`` grows
    by one row per addition (``O(|S|^2)``) and is refactored on a drop.

    Parameters
    ----------
    R : SparseRows
        The rows (``m`` of them).
    u_hat : ndarray, shape (n, 2)
    start : sequence of int
        Rows to try as the initial active set (warm start); any list is
        valid: rows are dropped until the multipliers are non-negative.
    max_iter : int, optional
        Cap on added/dropped rows (default ``4 m + 20``).
    start_unique : bool
        ``start`` is an index array without repeats (the caller knows; skips
        the check).

    Returns
    -------
    (u, active) or None
        The optimum (n, 2) and its active rows, after an independent re-solve
        on the active set and a check of primal feasibility (every row to
        ``PRIMAL_TOL (1 + |b|)``) and dual feasibility; None when the problem
        is infeasible or no answer passes the check.
    """
    b, norms = R.b, R.norms
    m = len(b)
    if m == 0:
        return u_hat.copy(), np.zeros(0, dtype=np.intp)
    if max_iter is None:
        max_iter = 4 * m + 20
    tol = PRIMAL_TOL * (1.0 + np.abs(b))
    inv_norms = tol_add = None
    if norms.min() <= 0.0:
        # A zero row (two coincident points) is 0 <= b: infeasible when b < 0,
        # and never worth adding otherwise.
        zero_rows = norms <= 0.0
        if np.any(zero_rows & (b < 0.0)):
            return None
        inv_norms = np.where(zero_rows, 0.0, 1.0 / np.where(zero_rows, 1.0, norms))
        tol_add = np.where(zero_rows, np.inf, tol)
    up_hat = R.pad(u_hat)
    S = start if start_unique else _unique(start, m)
    S, L, lam, up, s, done = _warm_start(R, up_hat, S, tol if tol_add is None else tol_add)
    if done:
        # The warm start's answer: lam >= 0 and no row violated, checked there.
        return up[:-2].reshape(R.n, 2), S

    # Goldfarb-Idnani from there: add the most violated row (scaled by its
    # norm), moving in the null space of the active rows.
    if inv_norms is None:
        inv_norms = 1.0 / norms
    viol = (s - tol) * inv_norms
    p = int(np.argmax(viol))
    S = S.tolist()
    it = 0
    while viol[p] > 0.0:
        aa = float(norms[p] ** 2)
        lam_p = 0.0
        while True:
            it += 1
            if it > max_iter:
                return None
            if S:
                w = R.gram_col(S, p)
                w_l = tri(L, w)
                r2 = aa - float(w_l @ w_l)
                delta = -tri(L, w_l, trans=1)
                z = -0.5 * R.active(np.asarray(S + [p], dtype=np.intp)).times_t(np.append(delta, 1.0))
            else:
                w_l = delta = np.zeros(0)
                r2 = aa
                z = -0.5 * R.row(p)
            # a_p' z = -r2 / 2, r2 = |a_p|^2 - w' G^-1 w: the part of a_p outside span(A_S).
            t1 = 2.0 * s[p] / r2 if r2 > 1e-12 * aa else np.inf
            neg = np.flatnonzero(delta < 0.0)
            if len(neg):
                ratios = lam[neg] / -delta[neg]
                kmin = int(np.argmin(ratios))
                t2, block = float(ratios[kmin]), int(neg[kmin])
            else:
                t2, block = np.inf, -1
            t = min(t1, t2)
            if not np.isfinite(t):
                return None  # a_p is a non-negative combination of active rows: infeasible
            up = up + t * z
            s = s + t * R.times(z)
            lam = lam + t * delta
            lam_p += t
            if t1 <= t2:
                k = len(S)
                L_new = np.zeros((k + 1, k + 1))
                L_new[:k, :k] = L
                L_new[k, :k] = w_l
                L_new[k, k] = math.sqrt(r2)
                L = L_new
                S.append(p)
                lam = np.append(lam, lam_p)
                break
            del S[block]
            lam = np.delete(lam, block)
            L = _factor(R.active(np.asarray(S, dtype=np.intp)))
            if L is None:
                return None
        viol = (s - tol) * inv_norms
        p = int(np.argmax(viol))
    return _certified(R, up_hat, np.asarray(S, dtype=np.intp), L, tol)


def _certified(R, up_hat, S, L, tol):
    """Re-solve on the active rows ``S`` with their factor ``L``, then the KKT check.

    The re-solve removes the drift of the incremental updates; stationarity
    holds by construction and complementarity on ``S`` by the solve, so what
    is left to check is the sign of the multipliers and primal feasibility.
    """
    if len(S):
        act = R.active(S)
        lam = cho_solve(L, 2.0 * (act.times(up_hat) - act.b))
        up = up_hat - 0.5 * act.times_t(lam)
    else:
        up, lam = up_hat.copy(), np.zeros(0)
    s = R.times(up) - R.b
    if len(lam) and lam.min() < -DUAL_TOL:
        return None
    if np.any(s > tol):
        return None
    return up[:-2].reshape(R.n, 2), S
