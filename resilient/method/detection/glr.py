"""The bias GLR of the deception detector: how a constant bias shows in the residuals, and the test.

Used by :mod:`resilient.method.detection.detectors` (the method is
in that module's docstring): a constant deception bias that starts at step
``k0`` leaves the signature ``G_j`` in the filter's residual ``j`` steps later
(:func:`bias_signature`), and :func:`glr_update` tests the last ``window``
residuals for the best-fitting bias of that shape.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..model import LTIModel
from ..validation import as_float_array, check_int
from .doa import DOA_BLOCK_ELEMENTS

__all__ = ["BiasSignature", "bias_signature", "glr_update"]


@dataclasses.dataclass(frozen=True, eq=False)
class BiasSignature:
    """How the steady-state filter's residual answers a constant measurement bias.

    A bias ``alpha`` added to every sample from step ``k0`` on changes the
    residual at ``k0 + j`` by ``G_j alpha`` (for any control input: the plant
    and the prediction see the same ``u``). Made by :func:`bias_signature`.

    Attributes
    ----------
    G : ndarray, shape (W, m, m)
        ``G_0 = I``, ``G_j = I - C Phi_j`` with ``Phi_0 = 0``,
        ``Phi_{j+1} = A (Phi_j + K G_j)``; ``(1 - K)^j I`` for the default model.
    H : ndarray, shape (W, m, m)
        ``G_j' S^-1``: the matched-filter weights of a residual of age ``j``.
    M_inv : ndarray, shape (W, m, m)
        ``(sum_{i <= j} G_i' S^-1 G_i)^-1``: inverse Fisher information of
        ``alpha`` after ``j + 1`` samples.
    S_inv : ndarray, shape (m, m)
        The innovation covariance inverse it was built for.
    """

    G: np.ndarray
    H: np.ndarray
    M_inv: np.ndarray
    S_inv: np.ndarray

    @property
    def window(self) -> int:
        """W (steps)."""
        return int(self.G.shape[0])

    @functools.cached_property
    def diagonal(self) -> bool:
        """Every ``H_j`` and ``M_inv_j`` is diagonal (exactly), as for the default model."""
        off = ~np.eye(self.H.shape[-1], dtype=bool)
        return bool(not self.H[:, off].any() and not self.M_inv[:, off].any())

    def snr(self, alpha: np.ndarray) -> float:
        """Total noncentrality ``alpha' M_{W-1} alpha`` a bias ``alpha`` (m) can give the GLR."""
        a = as_float_array("alpha", alpha, shape=(self.G.shape[1],))
        return float(a @ np.linalg.solve(self.M_inv[-1], a))


@functools.lru_cache(maxsize=32)
def _bias_signature(model: LTIModel, window: int) -> BiasSignature:
    st = model.steady_state()
    m = model.m
    G = np.empty((window, m, m))
    Phi = np.zeros((model.n, m))
    for j in range(window):
        G[j] = np.eye(m) - model.C @ Phi
        Phi = model.A @ (Phi + st.K @ G[j])
    H = np.einsum("jba,bc->jac", G, st.S_inv)  # G_j' S^-1
    M = np.cumsum(H @ G, axis=0)
    M_inv = np.linalg.inv(M)
    M_inv = 0.5 * (M_inv + np.swapaxes(M_inv, -1, -2))
    for a in (G, H, M_inv):
        a.flags.writeable = False
    S_inv = np.array(st.S_inv)
    S_inv.flags.writeable = False
    return BiasSignature(G=G, H=H, M_inv=M_inv, S_inv=S_inv)


def bias_signature(model: LTIModel, window: int = 40) -> BiasSignature:
    """Residual signature of a constant measurement bias for ``model``'s steady-state filter.

    Parameters
    ----------
    model : LTIModel
    window : int
        Number of steps ``W`` after the onset (steps).

    Returns
    -------
    BiasSignature
        Cached per (model, window); arrays are read-only.

    Notes
    -----
    The recursion follows the filter over *fresh* samples; the GLR freezes on
    stale samples (no update), which is exact when ``A = I`` (the default and
    the Robotarium model: a skipped update leaves the estimate error unchanged).
    """
    if not isinstance(model, LTIModel):
        raise TypeError(f"model: expected an LTIModel, got {type(model).__name__}")
    window = check_int("window", window, low=1, high=1000)
    return _bias_signature(model, window)


def glr_update(
    signature: BiasSignature,
    sums: np.ndarray,
    r: np.ndarray,
    threshold: float,
    active: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One step of the bias GLR (windowed generalised likelihood ratio, Willsky & Jones 1976).

    For an onset ``k0`` and an unknown bias ``alpha`` the log-likelihood ratio of
    the residuals ``r_{k0..k}`` is maximised by ``alpha_hat = M^-1 b`` with
    ``b = sum_j G_j' S^-1 r_{k0+j}``, ``M = sum_j G_j' S^-1 G_j``, and
    ``2 ln Lambda(k0) = b' M^-1 b`` (chi-square with m degrees of freedom per
    candidate without attack). The statistic is the maximum over the last
    ``W`` onset candidates; an alarm resets every candidate.

    Parameters
    ----------
    signature : BiasSignature
    sums : ndarray, shape (..., N, W, m)
        ``b`` per onset candidate, by age (index 0: onset at this step).
    r : ndarray, shape (..., N, m)
        Residuals of this step (m).
    threshold : float or ndarray broadcasting to ``(..., N)``
        ``h_glr``.
    active : ndarray of bool, shape (..., N), optional
        Fresh samples; where False nothing changes and nothing alarms.

    Returns
    -------
    sums : ndarray, shape (..., N, W, m)
    statistic : ndarray, shape (..., N)
        ``max_k0 2 ln Lambda(k0)`` (before a reset).
    alarm : ndarray of bool, shape (..., N)
    """
    H, M_inv = signature.H, signature.M_inv
    if r.shape[-1] == 2:
        # Planar residuals (the team's case): the same sums written out per component,
        # without einsum's generic loops (several times faster on large batches), over
        # blocks of robots whose temporaries stay in cache. Terms with an exactly zero
        # coefficient (a diagonal signature: the default model) are skipped: adding them
        # changes nothing.
        lead = sums.shape[:-2]
        w_, m_ = sums.shape[-2:]
        flat_sums = sums.reshape(-1, w_, m_)
        flat_r = r.reshape(-1, m_)
        new: np.ndarray = np.empty(flat_sums.shape)
        stat: np.ndarray = np.empty(flat_r.shape[0])
        block = max(1, DOA_BLOCK_ELEMENTS // (w_ * m_))
        for lo in range(0, flat_r.shape[0], block):
            sl = slice(lo, lo + block)
            stat[sl] = _glr_planar(signature, flat_sums[sl], flat_r[sl], new[sl])
        new = new.reshape(sums.shape)
        stat = stat.reshape(lead)
    else:
        new = np.einsum("jab,...b->...ja", H, r)
        new[..., 1:, :] += sums[..., :-1, :]
        stat = np.einsum("...ja,jab,...jb->...j", new, M_inv, new).max(axis=-1)
    if active is not None and not active.all():
        idle = ~active
        new[idle] = sums[idle]
        stat = np.where(active, stat, 0.0)
    alarm = stat > threshold
    if alarm.any():
        new[alarm] = 0.0
    return new, stat, alarm


def _glr_planar(signature: BiasSignature, sums: np.ndarray, r: np.ndarray, new: np.ndarray) -> np.ndarray:
    """GLR sums (into ``new``) and statistic of rows ``(R, W, 2)`` of planar residuals ``(R, 2)``."""
    H, M_inv = signature.H, signature.M_inv
    diag = signature.diagonal
    r0, r1 = r[..., 0, None], r[..., 1, None]
    n0, n1 = new[..., 0], new[..., 1]
    np.multiply(r0, H[:, 0, 0], out=n0)
    np.multiply(r1, H[:, 1, 1], out=n1)
    if not diag:
        n0 += r1 * H[:, 0, 1]
        n1 += r0 * H[:, 1, 0]
    new[..., 1:, :] += sums[..., :-1, :]
    t = M_inv[:, 0, 0] * n0
    if not diag:
        t += M_inv[:, 0, 1] * n1
    t *= n0
    u = M_inv[:, 1, 1] * n1
    if not diag:
        u = M_inv[:, 1, 0] * n0
        u += M_inv[:, 1, 1] * n1
    u *= n1
    t += u
    return t.max(axis=-1)
