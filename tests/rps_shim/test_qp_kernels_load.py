"""The active-set solver's LAPACK/BLAS kernels load without scipy.linalg's package import, and are scipy's own."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

PROBE = """
import sys
import numpy as np
from rps.utilities import barrier_certificates as bc
si = bc.create_single_integrator_barrier_certificate()
dxi = si(np.array([[0.1, -0.1], [0.0, 0.0]]), np.array([[-0.05, 0.05], [0.0, 0.0]]))
print("scipy.linalg" in sys.modules, sorted(k for k in sys.modules if k.startswith("scipy")))
import scipy.linalg
from rps.utilities._qp import linalg
print(linalg.lapack.dpotrf is scipy.linalg.lapack.dpotrf, linalg.lapack.dsyrk is scipy.linalg.blas.dsyrk)
"""


def test_kernels_load_without_the_scipy_linalg_package():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True)
    first, second = out.stdout.splitlines()
    assert first == "False ['scipy.linalg._fblas', 'scipy.linalg._flapack']", out.stdout
    assert second == "True True"


def test_an_unknown_layout_falls_back_to_the_package_import(monkeypatch):
    from rps.utilities._qp import linalg

    def refuse(name):
        raise ImportError(name)

    monkeypatch.setattr(linalg, "_load_extension", refuse)
    for name in ("scipy.linalg._fblas", "scipy.linalg._flapack"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    fblas, flapack = linalg._scipy_kernels()
    import scipy.linalg

    assert flapack.dpotrf is scipy.linalg.lapack.dpotrf and fblas.dgemm is scipy.linalg.blas.dgemm
    c, info = flapack.dpotrf(np.array([[4.0, 2.0], [2.0, 5.0]]), lower=1)
    assert info == 0 and np.allclose(np.tril(c) @ np.tril(c).T, [[4.0, 2.0], [2.0, 5.0]])
