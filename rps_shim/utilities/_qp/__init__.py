"""The barrier-certificate QP, private to :mod:`rps.utilities.barrier_certificates`.

Modules:

* :mod:`.geometry`: the speed polygon, wall normals, :class:`BarrierSpec`;
* :mod:`.rows`: the rows in sparse form and which can be active;
* :mod:`.linalg`: LAPACK kernels of the solver;
* :mod:`.active_set`: the exact dual active-set solver and its KKT check;
* :mod:`.fallback`: the cvxpy problem (Clarabel, OSQP), its answers checked;
* :mod:`.problem`: one certificate's QP, exact solver then fallback;
* :mod:`.testbed`: the official module's cvxopt problem, value for value;
"""

from rps.utilities._qp.active_set import DUAL_TOL, PRIMAL_TOL, dual_active_set
from rps.utilities._qp.fallback import FALLBACK_TOL, kkt_check
from rps.utilities._qp.geometry import (
    POLYGON_NORMALS,
    BarrierSpec,
    polygon_limits,
    polygon_max_speed,
    polygon_vertices,
)
from rps.utilities._qp.linalg import load_lapack
from rps.utilities._qp.problem import BarrierQP, Solution
from rps.utilities._qp.rows import PointRows, RowSpace, SparseRows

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
    "RowSpace",
    "PointRows",
    "PRIMAL_TOL",
    "DUAL_TOL",
    "FALLBACK_TOL",
    "kkt_check",
]
