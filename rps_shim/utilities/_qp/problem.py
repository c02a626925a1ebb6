"""One certificate's QP for ``n`` agents: the exact solver first, the checked cvxpy fallback second.

Every certificate solves ``min_u ||u - u_hat||^2  s.t.  A u <= b`` over the
stacked single-integrator velocities (``2 n`` unknowns, robot major), with the
rows of :mod:`rps.utilities._qp.rows`. Obstacles of the unicycle certificate
with boundary are agents here (appended by the caller, nominal velocity 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rps.utilities._qp.active_set import dual_active_set
from rps.utilities._qp.fallback import CvxpyProblem, solve_fallback
from rps.utilities._qp.geometry import BarrierSpec
from rps.utilities._qp.rows import PointRows, RowSpace

__all__ = ["Solution", "BarrierQP"]


@dataclass
class Solution:
    """Result of one QP solve.

    Attributes
    ----------
    u : ndarray, shape (n, 2) or None
        Optimal SI velocities, or None when the QP failed.
    method : str
        ``"active-set"``, ``"clarabel+kkt"``, ``"osqp+kkt"``, ``"clarabel"``,
        ``"osqp"`` or ``"failed"``.
    message : str
        Why it failed, or the fallback solver's status (empty otherwise).
    """

    u: np.ndarray | None
    method: str
    message: str = ""


class BarrierQP:
    """The QP of one certificate for ``n`` agents, built once and reused across calls.

    Parameters
    ----------
    spec : BarrierSpec
        Certificate parameters.
    n : int
        Number of agents (>= 1).
    """

    def __init__(self, spec: BarrierSpec, n: int) -> None:
        self.spec = spec
        self.n = n
        self.space = RowSpace(spec, n)
        self.n_pairs = self.space.n_pairs
        self.n_rows = self.space.n_rows
        self.cvxpy = CvxpyProblem(self.space)
        self._last_active: np.ndarray | None = None
        #: Start each solve from the previous call's active set (speed only:
        #: the answer is unique and checked either way).
        self.warm_start = True

    def rows(self, p: np.ndarray) -> PointRows:
        """Pair and wall data at the SI points ``p`` (n, 2)."""
        return self.space.point_rows(p)

    def solve_active_set(self, u_hat: np.ndarray, rows: PointRows) -> Solution:
        """Exact solve by the dual active-set method, warm started, KKT-verified."""
        R = self.space.candidates(rows)
        start = np.zeros(0, dtype=np.intp)
        if self.warm_start and self._last_active is not None and len(self._last_active):
            # Positions, among this call's candidate rows (ids sorted), of the rows active
            # last call that are still candidates.
            last = self._last_active
            pos = np.searchsorted(R.ids, last)
            start = pos[R.ids.take(pos, mode="clip") == last]
        res = dual_active_set(R, u_hat, start, start_unique=True)  # distinct positions of distinct ids
        if res is None:
            return Solution(None, "failed", "active set: no certified answer")
        u, active = res
        self._last_active = R.ids[active]
        return Solution(u, "active-set")

    def solve_cvxpy(self, u_hat: np.ndarray, rows: PointRows) -> Solution:
        """The checked fallback alone (Clarabel, then OSQP; see :mod:`rps.utilities._qp.fallback`)."""
        u, method, message = solve_fallback(self.cvxpy, rows, u_hat)
        return Solution(u, method, message)

    def solve(self, u_hat: np.ndarray, p: np.ndarray) -> Solution:
        """Certified SI velocities for nominal ``u_hat`` (n, 2) at points ``p`` (n, 2).

        The exact active-set solver first; if it cannot certify an answer
        (infeasible, degenerate or iteration cap), the checked cvxpy fallback.
        """
        rows = self.rows(p)
        sol = self.solve_active_set(u_hat, rows)
        if sol.u is not None:
            return sol
        self._last_active = None
        alt = self.solve_cvxpy(u_hat, rows)
        if alt.u is None:
            return Solution(None, "failed", f"{sol.message}; {alt.message}")
        return alt
