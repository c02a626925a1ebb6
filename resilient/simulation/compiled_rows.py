"""The adaptor of a compiled DoA rows function to the ``rows=`` of :func:`~resilient.method.detection.doa.doa_evidence`.

One adaptor for both compiled forms: numba's just-in-time
:func:`resilient.simulation.doa_numba.doa_rows_compiled` and the same function
built ahead of time (:mod:`resilient.simulation.doa_ahead`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from resilient.method.detection.doa import DoaRows
from resilient.method.detection.doa_subsets import FIT_RIDGE

__all__ = ["rows_of"]


def rows_of(fn: Callable[..., Any]) -> DoaRows:
    """The :data:`~resilient.method.detection.doa.DoaRows` of a compiled rows function.

    ``fn`` has :func:`resilient.simulation.doa_numba.doa_rows_compiled`'s
    signature (the just-in-time function or the one built ahead of time);
    the adaptor passes it C-contiguous float64 arrays and plain scalars.
    """
    return functools.partial(_call_rows, fn)


def _call_rows(fn, config, dx, dy, tx, ty, adj, sp, rr, range_log_sigma, range_floor_m, vi, vj):
    c2 = config.doa_cap**2
    rows_total, n = adj.shape
    f64 = np.ascontiguousarray
    if vj is None:
        vj = np.full((rows_total, n), 2.0 * config.claim_sigma_m**2)
    dummy = np.zeros((1, 2))
    return fn(
        f64(dx, float), f64(dy, float), f64(tx, float), f64(ty, float), np.ascontiguousarray(adj),
        sp is not None, dummy if sp is None else f64(sp, float),
        rr is not None, dummy if rr is None else f64(rr, float), float(range_log_sigma**2), float(range_floor_m),
        vi is not None, np.zeros(1) if vi is None else f64(vi, float), f64(vj, float),
        float(c2), float(config.doa_margin * c2), float(config.doa_sigma_rad**2),
        float(config.doa_min_separation_m**2) if config.doa_min_separation_m > 0.0 else 0.0,
        int(config.doa_iterations), float(FIT_RIDGE),
    )
