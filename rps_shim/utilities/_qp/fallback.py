"""The fallback of the exact solver: the QP stated in cvxpy, solved by Clarabel or OSQP, then checked.

Used only when the active-set method cannot certify an answer (infeasible,
nearly dependent active rows, iteration cap). The DPP problem is built once
per certificate and agent count; its parameters are the nominal velocity
``u_hat`` (n, 2), the pair differences ``d_pair`` (P, 2) with
``b_pair = gain h^3`` (P,) and the wall right-hand sides (n, 4); the polygon
is constant. The pair rows are
``-2 * sum(multiply(d_pair, U[I] - U[J]), axis=1) <= b_pair``: an
elementwise parameter times an affine expression, so ``A`` keeps its
sparsity (four entries per row) and there is no dense parameter matrix.

Every answer a solver returns, ``OPTIMAL`` or ``OPTIMAL_INACCURATE``, is
refined by the active-set method started from its near-active rows and kept
only if it passes that method's KKT check; failing that, the solver's own
answer is kept only if it passes :func:`kkt_check` at ``FALLBACK_TOL``.
Otherwise the solve counts as failed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rps.utilities._qp.active_set import dual_active_set
from rps.utilities._qp.geometry import POLYGON_NORMALS, WALL_NORMALS
from rps.utilities._qp.rows import PointRows, RowSpace

__all__ = ["FALLBACK_TOL", "CvxpyProblem", "kkt_check"]

#: Tolerance of :func:`kkt_check` on an unrefined solver answer: primal
#: violation per row in units of ``1 + |b|``, stationarity residual in m/s.
FALLBACK_TOL = 1e-6


def kkt_check(space: RowSpace, rows: PointRows, u_hat: np.ndarray, u: np.ndarray, tol: float = FALLBACK_TOL) -> bool:
    """Whether ``u`` (n, 2) solves the QP to ``tol``: feasibility, then stationarity with ``lam >= 0``.

    Primal: every row (all of them, none dropped) within ``tol (1 + |b|)``.
    Dual: ``min_{lam >= 0} |2 (u - u_hat) + A_S' lam| <= tol`` over the rows
    ``S`` within ``sqrt(tol) (1 + |b|)`` of equality (non-negative least
    squares, scipy); complementarity holds to that activity tolerance.
    """
    from scipy.optimize import nnls

    R = space.candidates(rows, drop=False)
    slack = R.apply(u) - R.b
    scale = 1.0 + np.abs(R.b)
    if not np.all(np.isfinite(u)) or np.any(slack > tol * scale):
        return False
    S = np.flatnonzero(slack > -np.sqrt(tol) * scale)
    g = -2.0 * (u - u_hat).ravel()
    if len(S) == 0:
        return bool(np.linalg.norm(g) <= tol)
    _, residual = nnls(R.dense()[S].T, g)
    return bool(residual <= tol)


class CvxpyProblem:
    """The cached DPP problem of one :class:`RowSpace` (built on first use: cvxpy takes ~1 s to import)."""

    def __init__(self, space: RowSpace) -> None:
        self.space = space
        self._problem: tuple | None = None

    def build(self) -> tuple:
        """``(problem, U, params, constraints)``; ``problem.is_dpp()`` is asserted."""
        if self._problem is not None:
            return self._problem
        import cvxpy as cp

        sp = self.space
        n = sp.n
        U = cp.Variable((n, 2), name="u")
        u_hat = cp.Parameter((n, 2), name="u_hat")
        params: dict[str, Any] = {"u_hat": u_hat}
        cons = []
        if sp.n_pairs:
            D = cp.Parameter((sp.n_pairs, 2), name="d_pair")
            bp = cp.Parameter(sp.n_pairs, name="b_pair")
            cons.append(-2 * cp.sum(cp.multiply(D, U[sp.I, :] - U[sp.J, :]), axis=1) <= bp)
            params["d_pair"], params["b_pair"] = D, bp
        cons.append(U @ POLYGON_NORMALS.T <= np.broadcast_to(sp.limits, (n, 8)))
        if sp.n_walls:
            bw = cp.Parameter((n, 4), name="b_wall")
            cons.append(U @ WALL_NORMALS.T <= bw)
            params["b_wall"] = bw
        prob = cp.Problem(cp.Minimize(cp.sum_squares(U - u_hat)), cons)
        assert prob.is_dpp()  # internal invariant, not an argument check
        self._problem = (prob, U, params, cons)
        return self._problem

    def solve(self, u_hat: np.ndarray, rows: PointRows, solver: str = "CLARABEL") -> tuple[np.ndarray | None, str]:
        """The solver's raw answer (n, 2) with every row, or None, and a status message.

        ``OPTIMAL`` and ``OPTIMAL_INACCURATE`` answers are returned unchecked
        here; :func:`solve_fallback` checks them.
        """
        import cvxpy as cp

        prob, U, params, _ = self.build()
        params["u_hat"].value = u_hat
        if self.space.n_pairs:
            params["d_pair"].value = rows.d_pair
            params["b_pair"].value = rows.b_pair
        if self.space.n_walls:
            params["b_wall"].value = rows.b_wall
        try:
            if solver == "OSQP":
                # polishing=True: cvxpy otherwise skips polishing on warm solves.
                prob.solve(solver=cp.OSQP, polishing=True, eps_abs=1e-10, eps_rel=1e-10,
                           max_iter=200000, warm_start=False)
            else:
                prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10,
                           tol_ktratio=1e-8)
        except cp.error.SolverError as exc:
            return None, f"{solver}: {exc}"
        if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or U.value is None:
            return None, f"{solver}: status {prob.status}"
        return np.array(U.value, dtype=np.float64), f"{solver}: {prob.status}"


def refine(space: RowSpace, rows: PointRows, u_hat: np.ndarray, u: np.ndarray) -> np.ndarray | None:
    """The active-set method started from the rows near-active at ``u``: its KKT-checked answer, or None."""
    R = space.candidates(rows)
    slack = R.apply(u) - R.b
    S = np.flatnonzero(slack > -1e-7 * (1.0 + np.abs(R.b)))
    res = dual_active_set(R, u_hat, S)
    return None if res is None else res[0]


def solve_fallback(problem: CvxpyProblem, rows: PointRows, u_hat: np.ndarray) -> tuple[np.ndarray | None, str, str]:
    """Clarabel, then OSQP: ``(u, method, message)``; ``u`` is None when no answer passes a KKT check.

    ``method`` is ``"clarabel+kkt"`` / ``"osqp+kkt"`` for a refined answer
    (checked to ``PRIMAL_TOL``), ``"clarabel"`` / ``"osqp"`` for a solver's
    answer that passed :func:`kkt_check` at ``FALLBACK_TOL`` without refinement.
    """
    messages = []
    for solver in ("CLARABEL", "OSQP"):
        u, message = problem.solve(u_hat, rows, solver)
        messages.append(message)
        if u is None:
            continue
        polished = refine(problem.space, rows, u_hat, u)
        if polished is not None:
            return polished, solver.lower() + "+kkt", message
        if kkt_check(problem.space, rows, u_hat, u):
            return u, solver.lower(), message
        messages[-1] += " (rejected: KKT check failed)"
    return None, "failed", "; ".join(messages)
