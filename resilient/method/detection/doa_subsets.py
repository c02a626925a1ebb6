"""The subset DoA search of :func:`~resilient.method.detection.doa.doa_evidence`: few operations, for batches.

Run through :mod:`resilient.method.detection.doa`: the search on the rows that can still have
evidence, subset by subset (the code of 1b4a665, unchanged but for names).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FIT_RIDGE", "SubsetRows", "doa_rows_subsets"]

#: The fit's default ridge (1/m^2), tiny against one neighbour's ~200/m^2: keeps a single line or none solvable.
FIT_RIDGE = 1.0


def _solve2(M00, M01, M11, v0, v1):
    det = M00 * M11 - M01 * M01
    return (M11 * v0 - M01 * v1) / det, (M00 * v1 - M01 * v0) / det


# Long: the subset search of one block of rows, with its exact early exits in the order they save work;
# split, the dozen per-row arrays it narrows step by step would pass through every piece.
def doa_rows_subsets(config, dx, dy, tx, ty, adj, shift_prev, rr, range_log_sigma, range_floor_m, vi=None, vj=None):
    """:func:`doa_evidence` over rows ``(R, N)`` on shrinking row subsets: evidence ``(R,)`` and shift ``(R, 2)``.

    ``vi (R,)``, ``vj (R, N)``: own and neighbours' claim variances (``"isolation"``);
    ``None`` for the legacy model.
    """
    c2 = config.doa_cap**2
    # n_ij = (-ty, tx): offset across the bearing and claimed range along it, at a = 0.
    eps = tx * dy
    eps -= ty * dx
    along = tx * dx
    along += ty * dy
    rho2 = dx * dx
    rho2 += dy * dy
    if config.doa_min_separation_m > 0.0:
        adj = adj & (rho2 >= config.doa_min_separation_m**2)
    # Isolation: a pair's offset carries the neighbour's claim only (the own error is the
    # shift a, with its prior under honesty); legacy: both claims, at a common sigma.
    claim_var = 2.0 * config.claim_sigma_m**2 if vj is None else vj
    rho2 *= config.doa_sigma_rad**2
    rho2 += claim_var
    w = np.divide(adj, rho2)  # 0 off the references, so every cost below is 0 there too
    rows = SubsetRows(tx=tx, ty=ty, eps=eps, w=w)
    if rr is not None:
        use_r = adj & (rr > 0.0)
        rhat = np.where(use_r, rr, 1.0)
        rows.add_range(use_r, rhat, along, range_log_sigma**2, claim_var, range_floor_m)
    zero = np.zeros(adj.shape[0])
    j0, q0, wr0 = rows.cost(zero, zero, c2)
    g = np.zeros(adj.shape[0])
    bx, by = np.zeros_like(g), np.zeros_like(g)
    # Exact early exit: the evidence j0 - min_a J(a) - margin c^2 is 0 wherever j0 itself
    # is at most margin c^2 (J >= 0), whatever the search would find.
    live = np.nonzero(j0 > config.doa_margin * c2)[0]
    pre = None
    if vi is not None and live.size:
        # Isolation: the honest cost J_h <= J(a) + |a|^2 / v_i for any a, so the first honest
        # fit already clears (exactly) every robot whose honest explanation costs at most the
        # margin: most honest robots, before the own-fault search.
        pre = rows.take(live) if live.size < g.size else rows
        prior = 1.0 / vi[live]
        ax, ay = pre.fit(q0[live] < c2, None if wr0 is None else wr0[live], ridge=prior)
        jh, qh, wrh = pre.cost(ax, ay, c2)
        jh += prior * (ax * ax + ay * ay)
        np.minimum(jh, j0[live], out=jh)
        keep = np.nonzero(jh > config.doa_margin * c2)[0]
        live = live[keep]
        h_start = (jh[keep], qh[keep], None if wrh is None else wrh[keep])
    if live.size:
        if pre is None:
            sub = rows.take(live) if live.size < g.size else rows
        else:
            sub = pre.take(keep) if keep.size < pre.w.shape[0] else pre
        q0s, wr0s = (q0[live], None if wr0 is None else wr0[live]) if sub is not rows else (q0, wr0)
        j0s = j0[live]
        iters = config.doa_iterations
        # Start 1: the least-squares fit over every reference, then the trimmed passes.
        ax, ay = sub.fit(sub.w >= 0.0, wr0s)
        for it in range(iters):
            j_last, q, wr = sub.cost(ax, ay, c2, total=it == iters - 1)
            if it == iters - 1:
                pre_j, pre_x, pre_y = j_last, ax, ay
            ax, ay = sub.fit(q < c2, wr)
        best_j, _, _ = sub.cost(ax, ay, c2)
        sx, sy = ax, ay
        if shift_prev is not None:
            # Start 2: from the previous shift. Where that is 0 and no reference is an
            # outlier at a = 0, its first trimmed fit *is* start 1's first fit, so its
            # passes are start 1's minus the last one: its result is known (exactly) and
            # only the other robots run it.
            px, py = shift_prev[live, 0], shift_prev[live, 1]
            j2, x2, y2 = best_j.copy(), sx.copy(), sy.copy()
            if iters >= 1:
                same = (px == 0.0) & (py == 0.0) & (q0s < c2).all(axis=-1)
                j2[same], x2[same], y2[same] = pre_j[same], pre_x[same], pre_y[same]
                todo = np.nonzero(~same)[0]
            else:
                todo = np.arange(px.size)
            if todo.size:
                part = sub.take(todo) if todo.size < px.size else sub
                ax, ay = px[todo], py[todo]
                q0t = q0s[todo]
                wr0t = None if wr0s is None else wr0s[todo]
                for it in range(iters):
                    if it == 0:
                        # Where the previous shift is 0 the first cost is the one at a = 0.
                        q, wr = _cost_from(part, ax, ay, c2, q0t, wr0t)
                    else:
                        _, q, wr = part.cost(ax, ay, c2, total=False)  # the trim needs the terms only
                    ax, ay = part.fit(q < c2, wr)
                j2[todo], _, _ = part.cost(ax, ay, c2)
                x2[todo], y2[todo] = ax, ay
            better = j2 < best_j
            best_j = np.where(better, j2, best_j)
            sx, sy = np.where(better, x2, sx), np.where(better, y2, sy)
        if vi is None:
            gs = np.maximum(0.0, j0s - best_j - config.doa_margin * c2)
        else:
            gs = _honest_gap(sub, h_start, best_j, (sx, sy), vi[live], config.doa_margin * c2, c2, iters)
        pos = gs > 0.0
        g[live] = gs
        bx[live] = np.where(pos, sx, 0.0)
        by[live] = np.where(pos, sy, 0.0)
    return g, np.stack([bx, by], axis=-1)


class SubsetRows:
    """The per-pair arrays of the DoA check over rows ``(R, N)`` (one per robot), with row subsets (large blocks)."""

    _RIDGE = FIT_RIDGE

    def __init__(self, tx, ty, eps, w):
        self.tx, self.ty, self.eps, self.w = tx, ty, eps, w
        self.ranged = False
        self._normal = None

    # Gathered by take(); everything else is derived from them on the subset.
    _FIELDS = ("tx", "ty", "eps", "w")
    _RANGE_FIELDS = ("use_r", "rhat", "along")

    def add_range(self, use_r, rhat, along, s2, claim_var, floor):
        self.ranged = True
        self.use_r = use_r.astype(float)
        self.rhat, self.along = rhat, along
        self.s2, self.claim_var, self.floor = s2, claim_var, floor
        self._derive_range()

    def _derive_range(self):
        self.s2rhat = self.s2 * self.rhat
        self.rquarter = 0.25 * self.rhat

    def take(self, idx):
        """The same arrays for the rows ``idx`` only."""
        new = SubsetRows.__new__(SubsetRows)
        new.ranged = self.ranged
        new._normal = None
        for f in self._FIELDS + (self._RANGE_FIELDS if self.ranged else ()):
            setattr(new, f, getattr(self, f)[idx])
        if self.ranged:
            cv = self.claim_var
            new.s2, new.claim_var, new.floor = self.s2, cv[idx] if isinstance(cv, np.ndarray) else cv, self.floor
            new._derive_range()
        return new

    def _normal_terms(self):
        # Shift-independent pieces of the normal equations (n = (-ty, tx)), made on first use.
        if self._normal is None:
            wt = self.w * self.ty
            we = self.w * self.eps
            wx = self.w * self.tx
            terms = [wt * self.ty, wt * self.tx, wx * self.tx, we * self.ty, we * self.tx]
            if self.ranged:
                terms.append(self.along - self.rhat)
            self._normal = terms
        return self._normal

    def cost(self, ax, ay, c2, total=True):
        """Capped cost ``J(a)`` per row (``None`` unless ``total``), uncapped terms ``q``, radial weights at ``a``."""
        ax, ay = ax[:, None], ay[:, None]
        e = self.ty * ax
        np.subtract(self.eps, e, out=e)
        e += self.tx * ay
        q = self.w * e
        q *= e
        wr = None
        if self.ranged:
            al = self.tx * ax
            np.add(self.along, al, out=al)
            al += self.ty * ay
            den = np.maximum(al, self.rquarter)
            den *= self.s2rhat
            den += self.claim_var
            wr = np.divide(self.use_r, den, out=den)
            np.maximum(al, self.floor, out=al)
            al -= self.rhat
            al *= al
            al *= wr
            q += al
        return (np.minimum(q, c2).sum(-1) if total else None), q, wr

    def fit(self, mask, wr, ridge=None):
        """Weighted least-squares shift over the neighbours in ``mask``; radial weights ``wr`` (IRLS).

        ``ridge (R,)``: a prior ``|a|^2 ridge`` on the shift (1/m^2); default the tiny ``_RIDGE``.
        """
        m = mask.astype(float)
        if ridge is None:
            ridge = self._RIDGE
        a00, a01, a11, e0, e1, *er = self._normal_terms()
        M00 = (a00 * m).sum(-1) + ridge
        M01 = -(a01 * m).sum(-1)
        M11 = (a11 * m).sum(-1) + ridge
        v0 = (e0 * m).sum(-1)
        v1 = -(e1 * m).sum(-1)
        if self.ranged:
            wrm = wr * m
            p = wrm * self.tx
            M00 = M00 + (p * self.tx).sum(-1)
            M01 = M01 + (p * self.ty).sum(-1)
            M11 = M11 + ((wrm * self.ty) * self.ty).sum(-1)
            wre = wrm * er[0]
            v0 = v0 - (wre * self.tx).sum(-1)
            v1 = v1 - (wre * self.ty).sum(-1)
        return _solve2(M00, M01, M11, v0, v1)


def _honest_gap(rows, h_start, j1, a1, v_own, margin, c2, iters):
    """``max(0, J_honest - J1 - margin)`` per row, ``J_honest = min_a J(a) + |a|^2 / v_own``.

    ``h_start = (J_h, q, wr)``: the honest cost after the first fit from ``a = 0`` (at most
    ``J(0)``) and that fit's terms. Only the rows with ``J_h - J1 > margin`` can have
    evidence, and only they pay for the rest of the honest search: trimmed least squares
    with the prior as ridge, ``iters`` more fits from there and ``iters + 1`` from the
    own-fault shift ``a1`` (``(x, y)`` arrays; from there the inliers of a claim whose error
    is large but within its prior are found, which ``a = 0`` alone misses when every
    neighbour is an outlier at zero shift). The smallest cost seen is kept: each is an
    upper bound of the minimum.
    """
    jh, qh, wrh = h_start
    g = np.zeros_like(jh)
    cand = np.nonzero(jh - j1 > margin)[0]
    if cand.size == 0:
        return g
    part = rows.take(cand) if cand.size < jh.size else rows
    prior = 1.0 / v_own[cand]
    best = jh[cand].copy()
    ax1, ay1 = a1[0][cand], a1[1][cand]
    _, q1, wr1 = part.cost(ax1, ay1, c2, total=False)
    for (q, wr), fits in (((qh[cand], None if wrh is None else wrh[cand]), iters), ((q1, wr1), iters + 1)):
        for _ in range(fits):
            ax, ay = part.fit(q < c2, wr, ridge=prior)
            jt, q, wr = part.cost(ax, ay, c2)
            jt += prior * (ax * ax + ay * ay)
            np.minimum(best, jt, out=best)
    g[cand] = np.maximum(0.0, best - j1[cand] - margin)
    return g


def _cost_from(rows, ax, ay, c2, q0, wr0):
    """``cost`` at ``a``, reusing the terms at ``a = 0`` for the rows whose ``a`` is 0 (exact)."""
    nz = np.nonzero((ax != 0.0) | (ay != 0.0))[0]
    if nz.size == 0:
        return q0, wr0
    if nz.size == ax.size:
        return rows.cost(ax, ay, c2, total=False)[1:]
    _, qn, wrn = rows.take(nz).cost(ax[nz], ay[nz], c2, total=False)
    q = q0.copy()
    q[nz] = qn
    wr = None
    if wr0 is not None:
        wr = wr0.copy()
        wr[nz] = wrn
    return q, wr
