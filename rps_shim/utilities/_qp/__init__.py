"""The barrier-certificate QP, private to :mod:`rps.utilities.barrier_certificates`.

Modules: :mod:`.problem` (the exact QP and its dispatch), :mod:`.testbed`
(the official's cvxopt problem), :mod:`.projection` (the unicycle maps of the
exact mode).
"""

from rps.utilities._qp.problem import (
    DUAL_TOL,
    POLYGON_NORMALS,
    PRIMAL_TOL,
    BarrierQP,
    BarrierSpec,
    Solution,
    SparseRows,
    dual_active_set,
    load_lapack,
    polygon_limits,
    polygon_max_speed,
    polygon_vertices,
)

__all__ = [
    "BarrierSpec",
    "BarrierQP",
    "Solution",
    "polygon_limits",
    "polygon_max_speed",
    "polygon_vertices",
    "POLYGON_NORMALS",
    "dual_active_set",
    "load_lapack",
    "SparseRows",
    "PRIMAL_TOL",
    "DUAL_TOL",
]
