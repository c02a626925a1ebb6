"""Compiled rows of the DoA evidence (:func:`~resilient.method.detection.doa.doa_evidence`), bit-identical to numpy.

Optional (``pip install '.[fast]'``): imported only by :mod:`resilient.simulation.kernels` for batched
inputs when numba is installed and ``RESILIENT_KERNEL`` allows it, never by a script's team.

Every number is the numpy path's, operation by operation: the same IEEE double operations in
the same order (no fastmath, no contraction into fused multiply-adds), numpy's ``minimum`` /
``maximum`` (the second argument on ties, NaN propagated), and numpy's sum over a contiguous
row (:func:`row_sum`: pairwise with eight accumulators, as ``np.add.reduce`` does for float64).
The search is the subset search of :func:`resilient.method.detection.doa_subsets.doa_rows_subsets` row by row, with its
exact shortcuts.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["doa_rows_compiled", "row_sum"]

#: numpy's pairwise-summation block (``PW_BLOCKSIZE``): rows longer than this are split in two.
_PW_BLOCK = 128


@njit(cache=True, nogil=True)
def _pairwise_block(a, lo, n):
    # numpy's pairwise_sum up to its block size: below 8 terms one running sum from -0.0, else
    # eight interleaved accumulators combined as a tree, then the remainder one by one.
    if n < 8:
        res = -0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    stop = n - n % 8
    while i < stop:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def _pairwise(a, lo, n):
    # Longer than a block: numpy halves (the split rounded down to a multiple of 8) and adds the
    # halves' sums. Numba's cache does not keep recursive functions, so the recursion runs on an
    # explicit stack: frame k holds its span and, once known, its left half's sum.
    if n <= _PW_BLOCK:
        return _pairwise_block(a, lo, n)
    depth = 64
    f_lo = np.empty(depth, np.int64)
    f_n = np.empty(depth, np.int64)
    f_state = np.empty(depth, np.int64)  # 0: left half next, 1: right half next
    f_left = np.empty(depth)
    top = 0
    f_lo[0], f_n[0], f_state[0] = lo, n, 0
    val = 0.0
    have = False  # val holds the sum of the child just finished
    while top >= 0:
        m = f_n[top]
        if m <= _PW_BLOCK:
            val = _pairwise_block(a, f_lo[top], m)
            have = True
            top -= 1
            continue
        half = m // 2
        half -= half % 8
        if have:
            have = False
            if f_state[top] == 1:
                f_left[top] = val
                f_state[top] = 2
                top += 1
                f_lo[top], f_n[top], f_state[top] = f_lo[top - 1] + half, m - half, 0
                continue
            val = f_left[top] + val
            have = True
            top -= 1
            continue
        f_state[top] = 1
        top += 1
        f_lo[top], f_n[top], f_state[top] = f_lo[top - 1], half, 0
    return val


@njit(cache=True, nogil=True)
def row_sum(a):
    """``a.sum()`` of a contiguous float64 row, bit for bit (the reduction starts from +0.0)."""
    return 0.0 + _pairwise(a, 0, a.shape[0])


@njit(cache=True, nogil=True)
def _row_sums(a, nrows, n, acc, out):
    # row_sum(a[r, :n]) of the first nrows rows into out, bit for bit. A block's eight
    # accumulators are held as a row of acc, so that each eight terms take one vector add
    # instead of eight scalar ones; the additions are the same, in the same order.
    if n < 8 or n > _PW_BLOCK:
        for r in range(nrows):
            out[r] = row_sum(a[r, :n])
        return
    stop = n - n % 8
    for r in range(nrows):
        ar, ac = a[r], acc[r]
        for k in range(8):
            ac[k] = ar[k]
        for i in range(8, stop, 8):
            for k in range(8):
                ac[k] += ar[i + k]
        res = ((ac[0] + ac[1]) + (ac[2] + ac[3])) + ((ac[4] + ac[5]) + (ac[6] + ac[7]))
        for i in range(stop, n):
            res += ar[i]
        out[r] = 0.0 + res


@njit(cache=True, nogil=True)
def _min(x, y):
    # np.minimum: NaN if either is NaN, else the second argument unless the first is smaller
    # (selects, not branches: the pair loops stay vectorisable).
    r = x if x < y else y
    r = y if y != y else r
    return x if x != x else r


@njit(cache=True, nogil=True)
def _max(x, y):
    r = x if x > y else y
    r = y if y != y else r
    return x if x != x else r


# Rows of the per-pair array P (9, N) of one robot: its pairs' pieces, as the numpy path names them.
_EPS, _ALONG, _W, _RQ, _S2RHAT, _CV, _USE_R, _RHAT, _ER = range(9)


@njit(cache=True, nogil=True)
def _cost(ax, ay, tx, ty, P, ranged, fl, c2, q, wr, tmp):
    # J at (ax, ay) for one row; fills q and wr (the cost's terms and radial weights). tmp (3, >= n):
    # the capped terms, then the sum's accumulators and its output (rows of their own: no aliasing).
    n = tx.shape[0]
    capped = tmp[0]
    if ranged:
        for j in range(n):
            al = P[_ALONG, j] + tx[j] * ax
            al = al + ty[j] * ay
            den = _max(al, P[_RQ, j])
            den = den * P[_S2RHAT, j]
            den = den + P[_CV, j]
            wr[j] = P[_USE_R, j] / den
        for j in range(n):
            e = P[_EPS, j] - ty[j] * ax
            e = e + tx[j] * ay
            qj = P[_W, j] * e
            qj = qj * e
            # al again (the same bits) rather than kept from the loop above: a loop with fewer
            # arrays is one the compiler vectorises, and that pays more than the recomputation.
            al = P[_ALONG, j] + tx[j] * ax
            al = al + ty[j] * ay
            t = _max(al, fl) - P[_RHAT, j]
            t = t * t
            t = t * wr[j]
            q[j] = qj + t
        for j in range(n):
            capped[j] = _min(q[j], c2)
    else:
        for j in range(n):
            e = P[_EPS, j] - ty[j] * ax
            e = e + tx[j] * ay
            qj = P[_W, j] * e
            qj = qj * e
            q[j] = qj
            capped[j] = _min(qj, c2)
    _row_sums(tmp, 1, n, tmp[1:2], tmp[2])
    return tmp[2, 0]


@njit(cache=True, nogil=True)
def _fit(mask_q, c2, all_in, wr, ridge, ranged, nrm, tx, ty, P, tmp, out):
    # Weighted least squares over the neighbours with q < c2 (or every entry with w >= 0 when
    # all_in): the five normal sums, then the radial ones, in the numpy path's order.
    # One pass per output row: few arrays per loop, so that the compiler vectorises each
    # (the same products as one pass would make; the inclusion weight m is row 10).
    n = tx.shape[0]
    mrow = tmp[10]
    if all_in:
        for j in range(n):
            mrow[j] = 1.0 if P[_W, j] >= 0.0 else 0.0
    else:
        for j in range(n):
            mrow[j] = 1.0 if mask_q[j] < c2 else 0.0
    for k in range(5):
        row, src = tmp[k], nrm[k]
        for j in range(n):
            row[j] = src[j] * mrow[j]
    if ranged:
        for j in range(n):
            wrm = wr[j] * mrow[j]
            p = wrm * tx[j]
            tmp[5, j] = p * tx[j]
            tmp[6, j] = p * ty[j]
            tmp[7, j] = (wrm * ty[j]) * ty[j]
            wre = wrm * P[_ER, j]
            tmp[8, j] = wre * tx[j]
            tmp[9, j] = wre * ty[j]
    sums = tmp[11]
    _row_sums(tmp, 10 if ranged else 5, n, tmp[12:], sums)
    m00 = sums[0] + ridge
    m01 = -sums[1]
    m11 = sums[2] + ridge
    v0 = sums[3]
    v1 = -sums[4]
    if ranged:
        m00 = m00 + sums[5]
        m01 = m01 + sums[6]
        m11 = m11 + sums[7]
        v0 = v0 - sums[8]
        v1 = v1 - sums[9]
    det = m00 * m11 - m01 * m01
    out[0] = (m11 * v0 - m01 * v1) / det
    out[1] = (m00 * v1 - m01 * v0) / det


@njit(cache=True, nogil=True)
def _row_pairs(dx, dy, tx, ty, adj, ranged, rr, s2, cv, s2rad, minsep2, P, nrm):
    # The pairs' pieces of one robot (numpy path: _doa_subsets.SubsetRows and its _normal_terms).
    n = tx.shape[0]
    for j in range(n):
        e = tx[j] * dy[j]
        eps = e - ty[j] * dx[j]
        al = tx[j] * dx[j]
        along = al + ty[j] * dy[j]
        rho2 = dx[j] * dx[j]
        rho2 = rho2 + dy[j] * dy[j]
        aij = adj[j]
        if minsep2 > 0.0:
            aij = aij and rho2 >= minsep2
        rho2 = rho2 * s2rad
        rho2 = rho2 + cv[j]
        w = (1.0 if aij else 0.0) / rho2
        P[_EPS, j], P[_ALONG, j], P[_W, j], P[_CV, j] = eps, along, w, cv[j]
        if ranged:
            ur = aij and rr[j] > 0.0
            rh = rr[j] if ur else 1.0
            P[_USE_R, j] = 1.0 if ur else 0.0
            P[_RHAT, j] = rh
            P[_RQ, j] = 0.25 * rh
            P[_S2RHAT, j] = s2 * rh
            P[_ER, j] = along - rh
        wt = w * ty[j]
        we = w * eps
        wx = w * tx[j]
        nrm[0, j] = wt * ty[j]
        nrm[1, j] = wt * tx[j]
        nrm[2, j] = wx * tx[j]
        nrm[3, j] = we * ty[j]
        nrm[4, j] = we * tx[j]


@njit(cache=True, nogil=True)
def _start2(px, py, q0, wr0, pre, iters, tx, ty, P, nrm, ranged, fl, c2, ridge0, q, wr, tmp, tmp10, a):
    # Start 2 from the previous shift: (J, x, y). Where that is 0 and no reference is an outlier
    # at zero shift, its passes are start 1's minus the last one (pre = start 1's (J, x, y) there).
    n = tx.shape[0]
    same = iters >= 1 and px == 0.0 and py == 0.0
    if same:
        for j in range(n):
            if not q0[j] < c2:
                same = False
                break
    if same:
        return pre[0], pre[1], pre[2]
    a[0], a[1] = px, py
    for it in range(iters):
        if it == 0 and px == 0.0 and py == 0.0:
            _fit(q0, c2, False, wr0, ridge0, ranged, nrm, tx, ty, P, tmp10, a)
        else:
            _cost(a[0], a[1], tx, ty, P, ranged, fl, c2, q, wr, tmp)
            _fit(q, c2, False, wr, ridge0, ranged, nrm, tx, ty, P, tmp10, a)
    j2 = _cost(a[0], a[1], tx, ty, P, ranged, fl, c2, q, wr, tmp)
    return j2, a[0], a[1]


@njit(cache=True, nogil=True)
def _honest_min(jh, qh, wrh, q1, wr1, prior, iters, tx, ty, P, nrm, ranged, fl, c2, q, wr, tmp, tmp10, a):
    # The rest of the honest search (numpy path: _honest_gap): iters fits from the first honest
    # fit's terms (qh, wrh), iters + 1 from the own-fault shift's (q1, wr1); the least cost seen.
    best = jh
    for start in range(2):
        fits = iters if start == 0 else iters + 1
        for k in range(fits):
            if k == 0 and start == 0:
                _fit(qh, c2, False, wrh, prior, ranged, nrm, tx, ty, P, tmp10, a)
            elif k == 0:
                _fit(q1, c2, False, wr1, prior, ranged, nrm, tx, ty, P, tmp10, a)
            else:
                _fit(q, c2, False, wr, prior, ranged, nrm, tx, ty, P, tmp10, a)
            jt = _cost(a[0], a[1], tx, ty, P, ranged, fl, c2, q, wr, tmp)
            jt = jt + prior * (a[0] * a[0] + a[1] * a[1])
            best = _min(best, jt)
    return best


@njit(cache=True, nogil=True)
def doa_rows_compiled(
    dx, dy, tx, ty, adj, has_prev, shift_prev, ranged, rr, s2, fl, iso, vi, vj,
    c2, margin, s2rad, minsep2, iters, ridge0,
):
    """Evidence ``g (R,)`` and shift ``(R, 2)`` of rows ``(R, N)``: the subset search (``doa_rows_subsets``) compiled.

    ``vj (R, N)``: the pair variance of each neighbour's claim (legacy: ``2 claim_sigma^2`` everywhere);
    ``shift_prev``, ``rr`` and ``vi`` are read only when ``has_prev``, ``ranged``, ``iso``.
    ``fl``: the range floor (m); ``margin``: ``doa_margin c^2``; ``s2rad``: ``doa_sigma_rad^2``;
    ``minsep2``: the squared minimum separation (0: none); ``ridge0``: the fit's default ridge.
    """
    nrows, n = adj.shape
    g = np.zeros(nrows)
    shift = np.zeros((nrows, 2))
    P = np.zeros((9, n))
    nrm = np.empty((5, n))
    q0, wr0, qh, wrh = np.empty(n), np.zeros(n), np.empty(n), np.zeros(n)
    q, wr, q1, wr1 = np.empty(n), np.zeros(n), np.empty(n), np.zeros(n)
    tmp = np.empty((3, max(n, 8)))
    tmp10 = np.empty((22, max(n, 10)))  # 10 terms, the weights, the sums, 10 rows of accumulators
    a = np.empty(2)
    pre = np.zeros(3)
    rr_row = rr[0]
    for i in range(nrows):
        txi, tyi = tx[i], ty[i]
        if ranged:
            rr_row = rr[i]
        _row_pairs(dx[i], dy[i], txi, tyi, adj[i], ranged, rr_row, s2, vj[i], s2rad, minsep2, P, nrm)
        j0 = _cost(0.0, 0.0, txi, tyi, P, ranged, fl, c2, q0, wr0, tmp)
        if not j0 > margin:
            continue
        prior = 0.0
        jh = 0.0
        if iso:
            prior = 1.0 / vi[i]
            _fit(q0, c2, False, wr0, prior, ranged, nrm, txi, tyi, P, tmp10, a)
            jh = _cost(a[0], a[1], txi, tyi, P, ranged, fl, c2, qh, wrh, tmp)
            jh = jh + prior * (a[0] * a[0] + a[1] * a[1])
            jh = _min(jh, j0)
            if not jh > margin:
                continue
        # Start 1: every reference, then the trimmed passes.
        _fit(q0, c2, True, wr0, ridge0, ranged, nrm, txi, tyi, P, tmp10, a)
        for it in range(iters):
            jl = _cost(a[0], a[1], txi, tyi, P, ranged, fl, c2, q, wr, tmp)
            if it == iters - 1:
                pre[0], pre[1], pre[2] = jl, a[0], a[1]
            _fit(q, c2, False, wr, ridge0, ranged, nrm, txi, tyi, P, tmp10, a)
        best_j = _cost(a[0], a[1], txi, tyi, P, ranged, fl, c2, q1, wr1, tmp)
        sx, sy = a[0], a[1]
        from2 = False
        if has_prev:
            j2, x2, y2 = _start2(shift_prev[i, 0], shift_prev[i, 1], q0, wr0, pre, iters, txi, tyi, P, nrm, ranged,
                                 fl, c2, ridge0, q, wr, tmp, tmp10, a)
            if j2 < best_j:
                best_j, sx, sy = j2, x2, y2
                from2 = True
        if not iso:
            gs = _max(0.0, (j0 - best_j) - margin)
        elif jh - best_j > margin:
            if from2:  # the honest chain from the own-fault shift starts from its terms
                _cost(sx, sy, txi, tyi, P, ranged, fl, c2, q1, wr1, tmp)
            best = _honest_min(jh, qh, wrh, q1, wr1, prior, iters, txi, tyi, P, nrm, ranged, fl, c2, q, wr, tmp,
                               tmp10, a)
            gs = _max(0.0, (best - best_j) - margin)
        else:
            gs = 0.0
        g[i] = gs
        if gs > 0.0:
            shift[i, 0] = sx
            shift[i, 1] = sy
    return g, shift
