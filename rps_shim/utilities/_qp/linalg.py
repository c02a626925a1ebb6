"""Small dense linear algebra of the active-set solver, through LAPACK/BLAS directly.

At these sizes (tens of rows) a numpy call costs 1-2 us whatever it computes,
so the kernels are called without numpy's wrappers: ``dtrtrs`` takes ~2 us
for 44 rows where ``numpy.linalg.solve`` takes ~21 us, ``dpotrf`` 4 us where
``numpy.linalg.cholesky`` takes 10 us (measured here, ``docs/barrier.md``).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

__all__ = ["lapack", "load_lapack", "tri", "cho_solve", "cholesky_lower"]


class _Lapack:
    """LAPACK/BLAS kernels of ``scipy.linalg`` (:func:`_scipy_kernels`), loaded on first use."""

    _NAMES = ("dsyrk", "dgemm", "dpotrf", "dpotrs", "dtrtrs")

    def __init__(self) -> None:
        self.loaded = False

    def load(self) -> None:
        fblas, flapack = _scipy_kernels()
        self.dsyrk, self.dgemm = fblas.dsyrk, fblas.dgemm
        self.dpotrf, self.dpotrs, self.dtrtrs = flapack.dpotrf, flapack.dpotrs, flapack.dtrtrs
        self.loaded = True

    def __getattr__(self, name: str) -> Any:
        # Only reached before load(): the kernels are plain attributes afterwards.
        if name in self._NAMES:
            self.load()
            return getattr(self, name)
        raise AttributeError(name)


def _scipy_kernels() -> tuple[Any, Any]:
    """scipy.linalg's compiled BLAS and LAPACK modules (``_fblas``, ``_flapack``).

    Loaded as the extension modules they are, under their own names, without
    running ``scipy/linalg/__init__.py``: that package import costs ~0.3 s
    (its array-API layer pulls in numpy.testing and f2py), more than a short
    example's whole loop, where the two modules load in ~15 ms. They are the
    same objects a later ``import scipy.linalg`` finds in ``sys.modules``. Any
    surprise in the layout falls back to the package import.
    """
    names = ("scipy.linalg._fblas", "scipy.linalg._flapack")
    try:
        return tuple(sys.modules.get(name) or _load_extension(name) for name in names)  # type: ignore[return-value]
    except Exception:  # noqa: BLE001 - any layout we do not know: the ordinary import
        from scipy.linalg import _fblas, _flapack

        return _fblas, _flapack


def _load_extension(name: str) -> ModuleType:
    """Load the compiled module ``name`` from its file, without importing its parent packages."""
    top = importlib.util.find_spec(name.split(".")[0])  # finds scipy without importing it
    if top is None or top.submodule_search_locations is None:
        raise ImportError(name)
    folder = Path(next(iter(top.submodule_search_locations)), *name.split(".")[1:-1])
    leaf = name.rsplit(".", 1)[1]
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = folder / (leaf + suffix)
        if path.is_file():
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None or spec.loader is None:
                break
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            sys.modules[name] = module
            return module
    raise ImportError(name)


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
