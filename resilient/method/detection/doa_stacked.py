"""The stacked DoA search of :func:`~resilient.method.detection.doa.doa_evidence`: few numpy calls, for small blocks.

What a script's step runs (through :mod:`resilient.method.detection.doa`). The same numbers as the subset search
(:mod:`resilient.method.detection.doa_subsets`), bit for bit: every per-pair array lives in one
buffer ``(F, R, N)`` (a row subset is one gather), and the honest fit, start 1
and start 2 run as chains stacked on a leading axis ``K`` (one fit and one cost
per level); the subset search's exits are applied to the chains' results.
"""

from __future__ import annotations

import numpy as np

from .doa_subsets import FIT_RIDGE

__all__ = ["StackedRows", "search_stacked"]


class StackedRows:
    """The per-pair arrays of the DoA check over rows ``(R, N)`` (one row per robot) for the stacked search.

    Every per-pair array is a slice of one buffer ``(F, R, N)`` so that a row subset is one
    gather. A shift is ``(K, 2, R)``: ``K`` starts (chains of fits) over the same rows at once.
    """


    def __init__(self, config, dx, dy, tx, ty, adj, rr, range_log_sigma, floor, vj):
        r, n = adj.shape
        self.ranged = rr is not None
        # Slots: the cost's products (-ty, tx | tx, ty) and offsets (eps, along), the weights, then
        # (ranged) the radial pieces; the fit's terms are appended on first use (_normal).
        nf = 16 if self.ranged else 4
        pb = np.empty((nf, r, n))
        ne = 2 if self.ranged else 1
        self._dirs = (tx, ty)  # the shift's slots are filled by complete(): the cost at 0 needs none
        ea = pb[2 * ne : 3 * ne]
        # n_ij = (-ty, tx): offset across the bearing and claimed range along it, at a = 0.
        np.multiply(tx, dy, out=ea[0])
        ea[0] -= ty * dx
        rho2 = dx * dx
        rho2 += dy * dy
        if self.ranged:
            np.multiply(tx, dx, out=ea[1])
            ea[1] += ty * dy
        if config.doa_min_separation_m > 0.0:
            adj = adj & (rho2 >= config.doa_min_separation_m**2)
        # Isolation: a pair's offset carries the neighbour's claim only (the own error is the
        # shift a, with its prior under honesty); legacy: both claims, at a common sigma.
        claim_var = 2.0 * config.claim_sigma_m**2 if vj is None else vj
        rho2 *= config.doa_sigma_rad**2
        rho2 += claim_var
        w = pb[3 * ne]
        np.divide(adj, rho2, out=w)  # 0 off the references, so every cost below is 0 there too
        if self.ranged:
            # 8: rquarter, 9: floor, 10: s2 rhat, 11: claim variance, 12: use_r, 13: rhat, 14: along - rhat
            use_r = adj & (rr > 0.0)
            rhat = pb[13]
            np.copyto(rhat, 1.0)
            np.copyto(rhat, rr, where=use_r)
            np.multiply(rhat, 0.25, out=pb[8])
            pb[9] = floor
            np.multiply(rhat, range_log_sigma**2, out=pb[10])
            pb[11] = claim_var
            pb[12] = use_r
        self._set(pb, ne)

    def complete(self):
        """Fill the slots the shifted cost and the fit need (before any :meth:`take`)."""
        if self._dirs is None:
            return
        tx, ty = self._dirs
        pb = self.pb
        np.negative(ty, out=pb[0])
        pb[1] = tx
        if self.ranged:
            pb[2] = tx
            pb[3] = ty
            np.subtract(pb[5], pb[13], out=pb[14])  # along - rhat
        self._dirs = None

    def _set(self, pb, ne):
        self.pb, self.ne = pb, ne
        r, n = pb.shape[1:]
        self.v = pb[: 2 * ne].reshape(2, ne, r, n)
        self.ea = pb[2 * ne : 3 * ne]
        self.w = pb[3 * ne]
        if self.ranged:
            self.rqf = pb[8:10]
            self.s2rhat, self.claim_var, self.use_r, self.rhat = pb[10], pb[11], pb[12], pb[13]
        nb = 16 if self.ranged else 4
        self.normal = pb[nb:] if pb.shape[0] > nb else None

    def take(self, idx):
        """The same arrays for the rows ``idx`` only."""
        self.complete()
        new = StackedRows.__new__(StackedRows)
        new.ranged = self.ranged
        new._dirs = None
        new._set(self.pb[:, idx], self.ne)
        return new

    def _normal_terms(self):
        # Shift-independent pieces of the normal equations (n = (-ty, tx)), made on first use:
        # (w ty) ty, (w ty) tx, (w tx) tx, (w eps) ty, (w eps) tx, and (ranged) the radial
        # factors tx, tx, ty, er, er and tx, ty, ty, tx, ty (er = along - rhat).
        if self.normal is None:
            pb, ne = self.pb, self.ne
            r, n = pb.shape[1:]
            ty, tx, eps = (pb[3] if self.ranged else -pb[0]), pb[1], self.ea[0]  # -(-ty) is ty exactly
            nt = 15 if self.ranged else 5
            grown = np.empty((pb.shape[0] + nt, r, n))
            grown[: pb.shape[0]] = pb
            nb = pb.shape[0]
            t = grown[nb : nb + 5]
            w = grown[3 * ne]
            wt, we, wx = w * ty, w * eps, w * tx
            np.multiply(wt, ty, out=t[0])
            np.multiply(wt, tx, out=t[1])
            np.multiply(wx, tx, out=t[2])
            np.multiply(we, ty, out=t[3])
            np.multiply(we, tx, out=t[4])
            if self.ranged:
                gy = grown[nb + 5 : nb + 15]
                gy[0] = tx
                gy[1] = tx
                gy[2] = ty
                gy[3] = grown[14]
                gy[4] = grown[14]
                gy[5] = tx
                gy[6] = ty
                gy[7] = ty
                gy[8] = tx
                gy[9] = ty
            self._set(grown, ne)
        return self.normal

    def cost(self, a, c2, total=True):
        """Capped cost ``J (K, R)`` (``None`` unless ``total``), uncapped terms ``q (K, R, N)``, radial weights.

        ``a (K, 2, R)``: the shifts of ``K`` starts.
        """
        p = self.v * a[:, :, None, :, None]  # (K, 2, ne, R, N): ax (-ty, tx), ay (tx, ty)
        e = np.add(self.ea, p[:, 0])  # e = eps - ty ax + tx ay, al = along + tx ax + ty ay
        e += p[:, 1]
        q = self.w * e[:, 0]
        q *= e[:, 0]
        wr = None
        if self.ranged:
            m = np.maximum(e[:, 1, None], self.rqf)  # max(al, rhat / 4), max(al, floor)
            den = m[:, 0]
            den *= self.s2rhat
            den += self.claim_var
            wr = np.divide(self.use_r, den, out=den)
            al = m[:, 1]
            al -= self.rhat
            al *= al
            al *= wr
            q += al
        return (np.minimum(q, c2).sum(-1) if total else None), q, wr

    def cost_at_zero(self, c2):
        """:meth:`cost` at ``a = 0`` for one start: ``J (R,)``, ``q (R, N)``, ``wr`` (the same numbers, fewer passes).

        At zero shift ``e`` is ``eps`` and ``al`` is ``along`` but for the sign of a zero, which
        ``q = (w e) e`` squares away and the maxima with the positive ``rhat / 4`` and floor ignore.
        """
        eps = self.ea[0]
        q = self.w * eps
        q *= eps
        wr = None
        if self.ranged:
            m = np.maximum(self.ea[1], self.rqf)
            den = m[0]
            den *= self.s2rhat
            den += self.claim_var
            wr = np.divide(self.use_r, den, out=den)
            al = m[1]
            al -= self.rhat
            al *= al
            al *= wr
            q += al
        return np.minimum(q, c2).sum(-1), q, wr

    def fit(self, mask, wr, ridge):
        """Weighted least-squares shifts ``(K, 2, R)`` over the neighbours in ``mask (K, R, N)``; radial weights ``wr``.

        ``ridge``: :func:`_ridge_terms` of the prior ``|a|^2 ridge`` on the shift (1/m^2).
        """
        nrm = self._normal_terms()
        m = mask.astype(float)  # float x float passes are several times faster than float x bool
        # (M00, M01, M11, v0, v1) = the sums with the signs (+, -, +, +, -), plus the ridge (-0.0
        # adds nothing, not even to a zero's sign), then the radial sums with (+, +, +, -, -).
        s = np.multiply(nrm[:5], m[:, None]).sum(-1)
        s *= _NORMAL_SIGNS
        s += ridge
        if self.ranged:
            z = np.multiply(nrm[5:10], (wr * m)[:, None])
            z *= nrm[10:15]
            z = z.sum(-1)
            z *= _RADIAL_SIGNS
            s += z
        # (M00 M11, M11 v0, M00 v1) - (M01 M01, M01 v1, M01 v0): det and the numerators of x, y.
        pr = s[:, _SOLVE_INDEX]
        d = pr[:, :6] * pr[:, 6:]
        d = d[:, :3] - d[:, 3:]
        return d[:, 1:] / d[:, :1]


# s = (M00, M01, M11, v0, v1) in StackedRows.fit: the factors of its six products, left then right.
_SOLVE_INDEX = np.array([0, 2, 0, 1, 1, 1, 2, 3, 4, 1, 4, 3])
_NORMAL_SIGNS = np.array([1.0, -1.0, 1.0, 1.0, -1.0])[:, None]
_RADIAL_SIGNS = np.array([1.0, 1.0, 1.0, -1.0, -1.0])[:, None]


def _ridge_terms(ridge):
    """What the fit adds to its five sums for a ridge ``(K, R)``: ``(K, 5, R)``, the ridge on M00 and M11."""
    out = np.full((ridge.shape[0], 5, ridge.shape[1]), -0.0)
    out[:, 0] = ridge
    out[:, 2] = ridge
    return out


def _prior_cost(j, a, prior):
    """``J + prior |a|^2`` for one start: ``j (R,)``, ``a (2, R)``."""
    sq = a * a
    sq = np.add(sq[0], sq[1])
    sq *= prior
    sq += j
    return sq


def search_stacked(config, rows, shift_prev, vi, c2, j0, q0, wr0):
    """The search on rows that all need it, the starts stacked as chains (:func:`doa_rows_subsets`'s numbers).

    ``j0 (R,)`` (every one above the margin), ``q0``, ``wr0``: the cost at zero shift. Chains:
    the honest fit from ``a = 0`` (isolation), start 1 and start 2 (from ``shift_prev``) run on
    every row at once, their fits and costs one pass each per level; the gates of the subset
    search (honest cost within the margin, no candidate) are applied to the results, exactly.
    """
    r, n = q0.shape
    margin = config.doa_margin * c2
    iters = config.doa_iterations
    iso = vi is not None
    ranged = wr0 is not None
    # Slots: [honest (isolation)], start 1, [start 2]; start 2 is last (it has one fit fewer).
    h = 0 if iso else -1
    s1 = h + 1
    s2 = s1 + 1 if shift_prev is not None and iters >= 1 else -1
    k = s1 + 1 + (s2 >= 0)
    mask = np.empty((k, r, n), bool)
    wrs = np.empty((k, r, n)) if ranged else None
    if iso:
        np.less(q0, c2, out=mask[h])
    np.greater_equal(rows.w, 0.0, out=mask[s1])
    if ranged:
        wrs[: s1 + 1] = wr0
    j2 = None
    if shift_prev is not None:
        a2 = shift_prev.T
        jp, qp, wrp = _cost_at_prev(rows, shift_prev, c2, j0, q0, wr0)
        if s2 < 0:  # no fits: start 2 stays at the previous shift
            j2, q2, wr2 = jp, qp, wrp
        else:
            _put_start(mask, wrs, s2, qp, wrp, c2)
    ridge = np.empty((k, r))
    ridge.fill(FIT_RIDGE)
    if iso:
        prior = 1.0 / vi
        ridge[h] = prior
    ridge = _ridge_terms(ridge)
    for step in range(iters + 1):
        a = rows.fit(mask, wrs, ridge)
        j, q, wr = rows.cost(a, c2)
        if iso:
            jt = _prior_cost(j[h], a[h], prior)
            if step == 0:
                np.minimum(jt, j0, out=jt)
                jh = jt
                if not (jh > margin).any():
                    return np.zeros(r), np.zeros((r, 2))
                best = jh.copy()
            else:
                np.minimum(best, jt, out=best)
        if s2 >= 0 and step == iters - 1:
            j2, q2, wr2, a2 = j[s2], q[s2], None if wr is None else wr[s2], a[s2]
            ridge, j, q, wr, a = ridge[:s2], j[:s2], q[:s2], None if wr is None else wr[:s2], a[:s2]
        mask = q < c2
        wrs = wr
    j1, a1 = j[s1], a[s1]
    if j2 is not None:
        better = j2 < j1
        j1 = np.where(better, j2, j1)
        a1 = np.where(better, a2, a1)
    if not iso:
        gs = np.maximum(0.0, j0 - j1 - margin)
    else:
        cand = (jh > margin) & (jh - j1 > margin)
        if not cand.any():
            return np.zeros(r), np.zeros((r, 2))
        q1, wr1 = q[s1], None if wr is None else wr[s1]
        if j2 is not None:
            q1 = np.where(better[:, None], q2, q1)
            wr1 = None if wr1 is None else np.where(better[:, None], wr2, wr1)
        _honest_from(rows, q1, wr1, best, prior, c2, iters + 1)
        gs = np.maximum(0.0, best - j1 - margin)
        gs = np.where(cand, gs, 0.0)
    pos = gs > 0.0
    return gs, np.where(pos[:, None], a1.T, 0.0)


def _put_start(mask, wrs, slot, q, wr, c2):
    """A chain's first fit inputs: its trim ``q < c2`` and radial weights into ``slot``."""
    np.less(q, c2, out=mask[slot])
    if wrs is not None:
        wrs[slot] = wr


def _cost_at_prev(rows, shift_prev, c2, j0, q0, wr0):
    """Start 2's first cost, at the previous shift ``(R, 2)`` (all 0: the cost at 0, the same numbers)."""
    if not (shift_prev != 0.0).any():
        return j0, q0, wr0
    jp, qp, wrp = rows.cost(shift_prev.T[None], c2)
    return jp[0], qp[0], None if wrp is None else wrp[0]


def _honest_from(rows, q, wr, best, prior, c2, fits):
    """``fits`` honest fits (ridge ``prior``) from the cost terms ``q``, ``wr``; ``best`` min'ed in place."""
    mask, wrs, pr = (q < c2)[None], None if wr is None else wr[None], _ridge_terms(prior[None])
    for _ in range(fits):
        a = rows.fit(mask, wrs, pr)
        j, q3, wr3 = rows.cost(a, c2)
        np.minimum(best, _prior_cost(j[0], a[0], prior), out=best)
        mask, wrs = q3 < c2, wr3
