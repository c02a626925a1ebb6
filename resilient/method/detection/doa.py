"""The direction-of-arrival consistency evidence of the deception detector.

Used by :mod:`resilient.method.detection.detectors` (the method is in that
module's docstring and in docs/detection.md): each robot
compares the bearings it measures to its neighbours with the bearings the
neighbours' claimed positions imply, and finds the shift of its own claim that
best explains them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .doa_stacked import StackedRows, search_stacked
from .doa_subsets import doa_rows_subsets

if TYPE_CHECKING:
    from ..model import LTIModel
    from .config import DetectionConfig

__all__ = ["doa_evidence", "ClaimVariance", "claim_variance", "DOA_BLOCK_ELEMENTS", "DoaRows"]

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


#: An implementation of the DoA rows: ``rows(config, dx, dy, tx, ty, adjacency, shift_prev, ranges,
#: range_log_sigma, range_floor_m, claim_var_own, claim_var_pairs) -> (g (R,), shift (R, 2))`` over
#: ``R`` flattened rows of ``N`` pairs (``adjacency`` bool; the optional arrays None when absent).
#: :func:`doa_evidence` runs its numpy blocks unless given one; the host's compiled rows
#: (:func:`resilient.simulation.kernels.doa_rows`) give the same numbers, bit for bit.
DoaRows = Callable[..., tuple[np.ndarray, np.ndarray]]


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


# Long: half of it is the docstring of every argument; the body flattens the inputs to rows once and
# runs them in cache-sized blocks (the searches themselves are in doa_stacked / doa_subsets).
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
    rows: DoaRows | None = None,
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
        Ranges from received power (m, :func:`resilient.method.sensing.range_from_power`);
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
    rows : callable, optional
        Another implementation of the rows (:data:`DoaRows`), used when ``adjacency`` is bool;
        default the numpy search of this package (what a script's team always runs).
    Returns
    -------
    g : ndarray, shape (..., N)
        Evidence (dimensionless, >= 0).
    shift : ndarray, shape (..., N, 2)
        Best own shift ``a`` (m); 0 where no shift beats honesty.
    """
    lead = claimed.shape[:-1]  # (..., N)
    n = claimed.shape[-2]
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
    if rows is not None and adj.dtype == bool:
        g, shift = rows(config, dx, dy, tx, ty, adj, sp if shift_prev is not None else None, rr,
                        range_log_sigma, range_floor_m, vi, vj)
        return g.reshape(lead), shift.reshape(lead + (2,))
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
#: (:mod:`resilient.method.detection.doa_stacked`: the fewest numpy calls, what a small step pays for); larger blocks
#: (batches) run the subset search (:mod:`resilient.method.detection.doa_subsets`: the fewest operations and bytes).
DOA_STACKED_ELEMENTS = 2048


def _doa_rows(config, dx, dy, tx, ty, adj, shift_prev, rr, range_log_sigma, range_floor_m, vi=None, vj=None):
    """:func:`doa_evidence` over rows ``(R, N)``: evidence ``(R,)`` and shift ``(R, 2)``.

    ``vi (R,)``, ``vj (R, N)``: own and neighbours' claim variances (``"isolation"``);
    ``None`` for the legacy model.
    """
    if adj.size > DOA_STACKED_ELEMENTS:
        return doa_rows_subsets(config, dx, dy, tx, ty, adj, shift_prev, rr, range_log_sigma, range_floor_m, vi, vj)
    c2 = config.doa_cap**2
    rows = StackedRows(config, dx, dy, tx, ty, adj, rr, range_log_sigma, range_floor_m, vj)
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
    g[live], shift[live] = search_stacked(config, rows, shift_prev, vi, c2, j0, q0, wr0)
    return g, shift
