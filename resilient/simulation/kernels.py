"""Which implementation computes the DoA rows of a batch: numpy, or the compiled rows of the ``fast`` extra.

Both give the same numbers, bit for bit (``tests/simulation/test_doa_kernels.py``),
so a sweep's rows never depend on which is installed. The choice is the
host's: a script's team on the testbed always runs the numpy search of
:mod:`resilient.method.detection.doa`, and numba is never imported there.
``RESILIENT_KERNEL`` (``numpy``, ``numba`` or ``auto``, the default) chooses
for :func:`resilient.simulation.batched.simulate`.
"""

from __future__ import annotations

import functools
import importlib.util
import os

import numpy as np

from resilient.method.detection.doa import DoaRows
from resilient.method.detection.doa_subsets import FIT_RIDGE

__all__ = ["KERNELS", "numba_available", "doa_kernel", "doa_rows", "lend_to_teams"]

#: Implementations of the batched DoA rows (``kernel=``, ``RESILIENT_KERNEL``).
KERNELS = ("numpy", "numba", "auto")


@functools.cache
def numba_available() -> bool:
    """Whether numba can be imported (looked up once per process: find_spec costs about 0.1 ms)."""
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # a module set to None in sys.modules (blocked)
        return False


def doa_kernel(kernel: str | None = None, *, auto: str | None = None) -> str:
    """The kernel to run: ``kernel``, or ``RESILIENT_KERNEL`` when None; ``auto`` resolved.

    ``auto`` is numba when it is installed (the ``fast`` extra), else numpy, unless the
    caller's ``auto`` names the kernel it means for its job; ``numba`` without numba
    installed is a ValueError naming the argument (or the variable).
    """
    name = "kernel"
    if kernel is None:
        name, kernel = "RESILIENT_KERNEL", os.environ.get("RESILIENT_KERNEL", "auto").strip().lower() or "auto"
    if kernel not in KERNELS:
        raise ValueError(f"{name}: expected one of {KERNELS}, got {kernel!r}")
    if kernel == "auto":
        return auto if auto is not None else "numba" if numba_available() else "numpy"
    if kernel == "numba" and not numba_available():
        raise ValueError(f"{name}: 'numba' needs numba installed (pip install 'resilient-robotarium[fast]')")
    return kernel


def doa_rows(kernel: str | None = None) -> DoaRows | None:
    """The ``rows=`` argument of :func:`~resilient.method.detection.doa.doa_evidence` for ``kernel``.

    None for numpy (the method's own search), the compiled rows for numba; ``kernel``
    as in :func:`doa_kernel`.
    """
    return _compiled_rows if doa_kernel(kernel) == "numba" else None


def lend_to_teams(kernel: str | None = None) -> str:
    """Lend the DoA rows of ``kernel`` to the script teams built from now on in this process; return its name.

    What ``resilient run`` does before it starts a script
    (:mod:`resilient.method.host_kernels`). ``kernel`` as in
    :func:`doa_kernel`, except that ``auto`` (and no ``RESILIENT_KERNEL``)
    means numpy here: numba's import and first load (about 1.1 s, paid by
    the run) equal what the compiled rows save in a 60 s experiment (0.8 ms
    of a 1.7 ms ``Team.step`` at N = 8, 1,818 steps), measured side by side
    in docs/speed.md; they pay from a few minutes of simulated time. With
    ``numba`` a script's :class:`~resilient.method.team.Team` searches its
    DoA rows compiled, with the same numbers.
    """
    from resilient.method import host_kernels

    resolved = doa_kernel(kernel, auto="numpy")
    host_kernels.install_doa_rows(doa_rows(resolved))
    return resolved


def _compiled_rows(config, dx, dy, tx, ty, adj, sp, rr, range_log_sigma, range_floor_m, vi, vj):
    """The :data:`~resilient.method.detection.doa.DoaRows` of :mod:`resilient.simulation.doa_numba`."""
    from .doa_numba import doa_rows_compiled

    c2 = config.doa_cap**2
    rows_total, n = adj.shape
    f64 = np.ascontiguousarray
    if vj is None:
        vj = np.full((rows_total, n), 2.0 * config.claim_sigma_m**2)
    dummy = np.zeros((1, 2))
    return doa_rows_compiled(
        f64(dx, float), f64(dy, float), f64(tx, float), f64(ty, float), np.ascontiguousarray(adj),
        sp is not None, dummy if sp is None else f64(sp, float),
        rr is not None, dummy if rr is None else f64(rr, float), float(range_log_sigma**2), float(range_floor_m),
        vi is not None, np.zeros(1) if vi is None else f64(vi, float), f64(vj, float),
        float(c2), float(config.doa_margin * c2), float(config.doa_sigma_rad**2),
        float(config.doa_min_separation_m**2) if config.doa_min_separation_m > 0.0 else 0.0,
        int(config.doa_iterations), float(FIT_RIDGE),
    )
