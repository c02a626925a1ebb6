"""The direction-of-arrival consistency evidence of the deception detector.

Part of :mod:`resilient.detection` (which re-exports :func:`doa_evidence`; the
method is in that module's docstring and in docs/detection.md): each robot
compares the bearings it measures to its neighbours with the bearings the
neighbours' claimed positions imply, and finds the shift of its own claim that
best explains them.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import os
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .detection_config import DetectionConfig
    from .model import LTIModel

__all__ = ["doa_evidence", "ClaimVariance", "claim_variance", "DOA_BLOCK_ELEMENTS", "KERNELS", "doa_kernel"]

#: Pairwise entries per block of rows (256 KiB of float64 per array: L2-sized).
DOA_BLOCK_ELEMENTS = 32768


@dataclasses.dataclass(frozen=True, eq=False)
class ClaimVariance:
    """Variance per axis of a broadcast estimate after ``s`` consecutive stale samples (m^2).

    The filter skips its update on a stale sample, so its covariance after
    ``s`` of them is ``P_s = A P_{s-1} A' + Q`` from ``P_0 = P_post`` (the
    steady-state posterior); :meth:`of` returns its largest eigenvalue (an
    isotropic bound: one number per claim keeps the pairwise work at one
    addition). Made by :func:`claim_variance`; not batched.

    Attributes
    ----------
    table : ndarray, shape (L,)
        ``lambda_max(P_s)`` for ``s = 0 .. L - 1`` (m^2).
    slope : float
        Growth per stale step beyond the table (m^2), ``table[-1] - table[-2]``.
    """

    table: np.ndarray
    slope: float

    def of(self, stale_run: np.ndarray) -> np.ndarray:
        """Variances ``(...)`` for consecutive-stale counts ``stale_run (...)`` (int, >= 0)."""
        last = self.table.size - 1
        s = np.minimum(stale_run, last)
        v = self.table[s]
        if self.slope > 0.0:
            v = v + np.maximum(stale_run - last, 0) * self.slope
        return v


#: Implementations of :func:`doa_evidence` (``kernel=``, ``RESILIENT_KERNEL``).
KERNELS = ("numpy", "numba", "auto")


@functools.cache
def _numba_available() -> bool:
    # Looked up once per process: find_spec costs ~0.1 ms, more than a small batch's whole DoA step.
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # a module set to None in sys.modules (blocked)
        return False


def doa_kernel() -> str:
    """The batched DoA kernel chosen by ``RESILIENT_KERNEL`` (numpy, numba or auto; default auto).

    ``auto`` is numba when it is installed (the ``fast`` extra), else numpy; ``numba`` without
    numba installed is an error. Scripts' single-team steps always use numpy.
    """
    choice = os.environ.get("RESILIENT_KERNEL", "auto").strip().lower() or "auto"
    if choice not in KERNELS:
        raise ValueError(f"RESILIENT_KERNEL: expected one of {KERNELS}, got {choice!r}")
    if choice == "auto":
        return "numba" if _numba_available() else "numpy"
    if choice == "numba" and not _numba_available():
        raise ValueError("RESILIENT_KERNEL: numba is not installed (pip install 'resilient-robotarium[fast]')")
    return choice


def _doa_compiled(config, dx, dy, tx, ty, adj, sp, rr, range_log_sigma, range_floor_m, vi, vj, lead):
    """:func:`doa_evidence` through the compiled rows (:mod:`resilient._doa_numba`)."""
    from ._doa_numba import doa_rows_compiled  # optional dependency: imported on first use only

    c2 = config.doa_cap**2
    rows_total, n = adj.shape
    f64 = np.ascontiguousarray
    if vj is None:
        vj = np.full((rows_total, n), 2.0 * config.claim_sigma_m**2)
    dummy = np.zeros((1, 2))
    g, shift = doa_rows_compiled(
        f64(dx, float), f64(dy, float), f64(tx, float), f64(ty, float), np.ascontiguousarray(adj),
        sp is not None, dummy if sp is None else f64(sp, float),
        rr is not None, dummy if rr is None else f64(rr, float), float(range_log_sigma**2), float(range_floor_m),
        vi is not None, np.zeros(1) if vi is None else f64(vi, float), f64(vj, float),
        float(c2), float(config.doa_margin * c2), float(config.doa_sigma_rad**2),
        float(config.doa_min_separation_m**2) if config.doa_min_separation_m > 0.0 else 0.0,
        int(config.doa_iterations), float(_StackedRows._RIDGE),
    )
    return g.reshape(lead), shift.reshape(lead + (2,))


def claim_variance(model: LTIModel, length: int = 1024) -> ClaimVariance:
    """The :class:`ClaimVariance` of a model's steady-state filter (``length`` tabled stale counts)."""
    steady = model.steady_state()
    A, Q = np.asarray(model.A, float), np.asarray(model.Q, float)
    P = np.asarray(steady.P_post, float)
    out = np.empty(length)
    for s in range(length):
        out[s] = float(np.linalg.eigvalsh(0.5 * (P + P.T))[-1])
        P = A @ P @ A.T + Q
    slope = float(out[-1] - out[-2]) if length >= 2 else 0.0
    return ClaimVariance(table=out, slope=max(slope, 0.0))


def doa_evidence(
    config: DetectionConfig,
    bearings: np.ndarray,
    claimed: np.ndarray,
    adjacency: np.ndarray,
    shift_prev: np.ndarray | None = None,
    *,
    ranges: np.ndarray | None = None,
    range_log_sigma: float = 0.307,
    range_floor_m: float = 0.02,
    directions: tuple[np.ndarray, np.ndarray] | None = None,
    claim_var: np.ndarray | None = None,
    kernel: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step DoA evidence ``g`` that each robot's own claim is off (module docstring).

    Parameters
    ----------
    config : DetectionConfig
    bearings : ndarray, shape (..., N, N)
        Measured bearing from i to j (rad).
    claimed : ndarray, shape (..., N, 2)
        Broadcast positions (m).
    adjacency : ndarray of bool, shape (..., N, N)
        ``[i, j]``: i measured j's bearing and received its claim this step.
    shift_prev : ndarray, shape (..., N, 2), optional
        Previous shift, a second starting point of the search.
    ranges : ndarray, shape (..., N, N), optional
        Ranges from received power (m, :func:`resilient.sensing.range_from_power`);
        adds the radial residual ``max(t_ij . (c_j - c_i + a), floor) - rho_ij`` along the
        measured bearing ``t_ij`` to each neighbour's cost, with standard deviation
        ``range_log_sigma sqrt(rho_ij max(t_ij . (c_j - c_i + a), rho_ij / 4))`` (the log-normal
        shadowing, symmetric in log range) combined with the claims' noise.
    range_log_sigma : float
        Standard deviation of ``ln rho`` (``ChannelConfig.log_range_sigma``).
    range_floor_m : float
        Shortest distance the path-loss model resolves (m; ``1 / distance_scale``).
    directions : (ndarray, ndarray), each shape (..., N, N), optional
        ``cos(bearings)`` and ``sin(bearings)`` when the caller has them
        (``PhysicalMeasurements.cos``, ``.sin``): saves two trigonometric passes.
    claim_var : ndarray, shape (..., N), optional
        Variance per axis of each robot's claim (m^2; what its message
        carries: :meth:`ClaimVariance.of` its stale count). Default
        ``claim_sigma_m^2`` for every claim. Ignored by ``doa_model="legacy"``.
    kernel : {"numpy", "numba", "auto"}, optional
        Implementation (:data:`KERNELS`; the same numbers from each, bit for bit). Default:
        numpy for one team (``claimed`` of shape ``(N, 2)``: a script's step never imports
        numba), :func:`doa_kernel` (environment variable ``RESILIENT_KERNEL``) for batches.

    Returns
    -------
    g : ndarray, shape (..., N)
        Evidence (dimensionless, >= 0).
    shift : ndarray, shape (..., N, 2)
        Best own shift ``a`` (m); 0 where no shift beats honesty.
    """
    lead = claimed.shape[:-1]  # (..., N)
    n = claimed.shape[-2]
    if kernel is None:
        kernel = "numpy" if claimed.ndim == 2 else doa_kernel()
    elif kernel not in KERNELS:
        raise ValueError(f"kernel: expected one of {KERNELS}, got {kernel!r}")
    elif kernel == "auto":
        kernel = "numba" if _numba_available() else "numpy"
    # Every robot's evidence depends on its own row [i, :] only, so the work runs on
    # rows (R = batch x N, N), in blocks of rows whose arrays stay in cache (measured
    # 1.5-2x faster than whole batches at N = 24), and robots that cannot have evidence
    # leave early.
    cx, cy = claimed[..., 0], claimed[..., 1]
    dx = (cx[..., None, :] - cx[..., :, None]).reshape(-1, n)  # [i, j] = c_j - c_i
    dy = (cy[..., None, :] - cy[..., :, None]).reshape(-1, n)
    beta = np.asarray(bearings).reshape(-1, n)
    adj = np.asarray(adjacency).reshape(-1, n)
    rr = None if ranges is None else np.asarray(ranges).reshape(-1, n)
    if directions is None:
        tx, ty = np.cos(beta), np.sin(beta)
    else:
        tx, ty = (np.asarray(v).reshape(-1, n) for v in directions)
    if shift_prev is not None:
        sp = np.asarray(shift_prev).reshape(-1, 2)
    legacy = config.doa_model == "legacy"
    if legacy:
        vi = vj = None
    else:
        cv = np.full(lead, config.claim_sigma_m**2) if claim_var is None else np.asarray(claim_var, float)
        vi = cv.reshape(-1)  # own claim, row by row
        vj = np.repeat(cv[..., None, :], n, axis=-2).reshape(-1, n)  # [i, j]: neighbour j's claim
    rows_total = adj.shape[0]
    if kernel == "numba" and adj.dtype == bool:
        return _doa_compiled(config, dx, dy, tx, ty, adj, sp if shift_prev is not None else None, rr,
                             range_log_sigma, range_floor_m, vi, vj, lead)
    g = np.empty(rows_total)
    shift = np.empty((rows_total, 2))
    block = max(1, DOA_BLOCK_ELEMENTS // n)
    for lo in range(0, rows_total, block):
        sl = slice(lo, min(rows_total, lo + block))
        g[sl], shift[sl] = _doa_rows(
            config, dx[sl], dy[sl], tx[sl], ty[sl], adj[sl], None if shift_prev is None else sp[sl],
            None if rr is None else rr[sl], range_log_sigma, range_floor_m,
            None if vi is None else vi[sl], None if vj is None else vj[sl],
        )
    return g.reshape(lead), shift.reshape(lead + (2,))


#: Blocks of up to this many pairwise entries (a script's team: N = 8 is 64) run the stacked search
#: (:func:`_search_stacked`: the fewest numpy calls, what a small step pays for); larger blocks
#: (batches) run the subset search (:func:`_doa_rows_subsets`: the fewest operations and bytes).
DOA_STACKED_ELEMENTS = 2048


def _doa_rows(config, dx, dy, tx, ty, adj, shift_prev, rr, range_log_sigma, range_floor_m, vi=None, vj=None):
    """:func:`doa_evidence` over rows ``(R, N)``: evidence ``(R,)`` and shift ``(R, 2)``.

    ``vi (R,)``, ``vj (R, N)``: own and neighbours' claim variances (``"isolation"``);
    ``None`` for the legacy model.
    """
    if adj.size > DOA_STACKED_ELEMENTS:
        return _doa_rows_subsets(config, dx, dy, tx, ty, adj, shift_prev, rr, range_log_sigma, range_floor_m, vi, vj)
    c2 = config.doa_cap**2
    rows = _StackedRows(config, dx, dy, tx, ty, adj, rr, range_log_sigma, range_floor_m, vj)
    j0, q0, wr0 = rows.cost_at_zero(c2)
    # Exact early exit: the evidence j0 - min_a J(a) - margin c^2 is 0 wherever j0 itself
    # is at most margin c^2 (J >= 0), whatever the search would find.
    live = np.nonzero(j0 > config.doa_margin * c2)[0]
    nrows = adj.shape[0]
    g, shift = np.zeros(nrows), np.zeros((nrows, 2))
    if live.size == 0:
        return g, shift
    rows.complete()
    if live.size < nrows:
        rows = rows.take(live)
        j0, q0, wr0 = j0[live], q0[live], None if wr0 is None else wr0[live]
        shift_prev = None if shift_prev is None else shift_prev[live]
        vi = None if vi is None else vi[live]
    g[live], shift[live] = _search_stacked(config, rows, shift_prev, vi, c2, j0, q0, wr0)
    return g, shift


class _StackedRows:
    """The per-pair arrays of the DoA check over rows ``(R, N)`` (one row per robot) for the stacked search.

    Every per-pair array is a slice of one buffer ``(F, R, N)`` so that a row subset is one
    gather. A shift is ``(K, 2, R)``: ``K`` starts (chains of fits) over the same rows at once.
    """

    _RIDGE = 1.0  # 1/m^2, tiny against one neighbour's ~200/m^2: keeps a single line or none solvable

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
        new = _StackedRows.__new__(_StackedRows)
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


# s = (M00, M01, M11, v0, v1) in _StackedRows.fit: the factors of its six products, left then right.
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


def _search_stacked(config, rows, shift_prev, vi, c2, j0, q0, wr0):
    """The search on rows that all need it, the starts stacked as chains (:func:`_doa_rows_subsets`'s numbers).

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
    ridge.fill(_StackedRows._RIDGE)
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


def _solve2(M00, M01, M11, v0, v1):
    det = M00 * M11 - M01 * M01
    return (M11 * v0 - M01 * v1) / det, (M00 * v1 - M01 * v0) / det


def _doa_rows_subsets(config, dx, dy, tx, ty, adj, shift_prev, rr, range_log_sigma, range_floor_m, vi=None, vj=None):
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
    rows = _SubsetRows(tx=tx, ty=ty, eps=eps, w=w)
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


class _SubsetRows:
    """The per-pair arrays of the DoA check over rows ``(R, N)`` (one per robot), with row subsets (large blocks)."""

    _RIDGE = 1.0  # 1/m^2, tiny against one neighbour's ~200/m^2: keeps a single line or none solvable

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
        new = _SubsetRows.__new__(_SubsetRows)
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
