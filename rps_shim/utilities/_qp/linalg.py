"""Small dense linear algebra of the active-set solver, through LAPACK/BLAS directly.

At these sizes (tens of rows) a numpy call costs 1-2 us whatever it computes,
so the kernels are called without numpy's wrappers: ``dtrtrs`` takes ~2 us
for 44 rows where ``numpy.linalg.solve`` takes ~21 us, ``dpotrf`` 4 us where
``numpy.linalg.cholesky`` takes 10 us (measured here, ``docs/barrier.md``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["lapack", "load_lapack", "tri", "cho_solve", "cholesky_lower"]


class _Lapack:
    """LAPACK/BLAS kernels from ``scipy.linalg`` (~1 s to import cold), loaded on first use."""

    _NAMES = ("dsyrk", "dgemm", "dpotrf", "dpotrs", "dtrtrs")

    def __init__(self) -> None:
        self.loaded = False

    def load(self) -> None:
        from scipy.linalg.blas import dgemm, dsyrk
        from scipy.linalg.lapack import dpotrf, dpotrs, dtrtrs

        self.dsyrk, self.dgemm, self.dpotrf, self.dpotrs, self.dtrtrs = dsyrk, dgemm, dpotrf, dpotrs, dtrtrs
        self.loaded = True

    def __getattr__(self, name: str) -> Any:
        # Only reached before load(): the kernels are plain attributes afterwards.
        if name in self._NAMES:
            self.load()
            return getattr(self, name)
        raise AttributeError(name)


#: The loaded kernels (``lapack.dsyrk`` etc.).
lapack = _Lapack()


def load_lapack() -> None:
    """Import the LAPACK kernels now rather than in the first solve.

    Called by the certificate factories, so a script pays the import when it
    builds its certificate, not inside its first control step.
    """
    if not lapack.loaded:
        lapack.load()


def tri(L: np.ndarray, v: np.ndarray, trans: int = 0) -> np.ndarray:
    """Solve ``L x = v`` (``trans=0``) or ``L' x = v`` (``trans=1``), ``L`` lower triangular (``dtrtrs``)."""
    x, info = lapack.dtrtrs(L, v, lower=1, trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError("singular triangular factor")
    return x


def cho_solve(L: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Solve ``L L' x = v`` with the lower Cholesky factor ``L`` (one ``dpotrs``)."""
    x, info = lapack.dpotrs(L, v, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError("bad Cholesky factor")
    return x


def cholesky_lower(gram_lower: np.ndarray) -> np.ndarray | None:
    """Lower Cholesky factor of a Gram matrix given by its lower triangle, or None when (nearly) singular.

    The relative floor ``1e-7`` on the diagonal rejects nearly dependent
    active rows, whose multipliers would be meaningless.
    """
    if gram_lower.shape[0] == 0:
        return np.zeros((0, 0))
    L, info = lapack.dpotrf(gram_lower, lower=1, clean=1, overwrite_a=1)
    if info != 0:
        return None
    diag = L.diagonal()
    if diag.min() < 1e-7 * max(1.0, diag.max()):
        return None
    return L
