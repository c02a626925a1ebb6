"""The barrier-certificate QP: its rows, its cached cvxpy problem and an exact solver.

Private to :mod:`rps.utilities.barrier_certificates`. Every certificate solves

    min_u ||u - u_hat||^2   subject to   A u <= b

over the stacked single-integrator velocities ``u`` (``2 n`` unknowns, robot
major: ``[u_0x, u_0y, u_1x, ...]``, the testbed's column-major flattening of a
``2 x n`` array). The rows, in this order (the "full row space"):

* one row per pair ``i < j``: ``-2 (p_i - p_j)' (u_i - u_j) <= gain h_ij^3``,
  ``h_ij = ||p_i - p_j||^2 - r^2``;
* one row per robot and static obstacle point ``o_k``:
  ``-2 (p_i - o_k)' u_i <= gain h_ik^3`` (the obstacle has zero velocity);
* eight rows per robot, the speed polygon ``n_k' u_i <= l_k`` with normals at
  multiples of 45 degrees;
* four rows per robot with a boundary, the walls
  ``u_y <= 0.4 gain (y_max - r/2 - y_i)^3`` and likewise for the others.

The Hessian is ``2 I``, so the problem is the Euclidean projection of
``u_hat`` on a polyhedron: strictly convex, a unique answer. It is solved by a
dual active-set method (Goldfarb-Idnani) written for this Hessian, warm
started from the previous call's active set, and the answer is accepted only
after its KKT conditions are checked; otherwise the cached DPP cvxpy problem is
solved with Clarabel (then OSQP with polishing) and refined on its active set.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

__all__ = [
    "BarrierSpec",
    "BarrierQP",
    "Solution",
    "polygon_limits",
    "polygon_max_speed",
    "POLYGON_NORMALS",
    "dual_active_set",
    "PRIMAL_TOL",
    "DUAL_TOL",
]

#: Outward unit normals of the 8-sided speed polygon, shape (8, 2).
POLYGON_NORMALS = np.stack(
    [np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)], axis=1
)
POLYGON_NORMALS.setflags(write=False)

# Wall rows per robot, in this order: upper, lower, right, left. Normal (on u)
# and which coordinate / bound they use.
_WALL_NORMALS = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]])


def polygon_limits(magnitude_limit: float, first_row_full: bool) -> np.ndarray:
    """Right-hand sides of the 8 polygon rows, shape (8,), in m/s.

    The testbed's SI certificate without boundary uses ``magnitude_limit`` for
    the first row (normal +x) and ``magnitude_limit * cos(pi/8)`` for the other
    seven; its boundary version uses ``cos(pi/8)`` for all eight. We mirror
    both so that a dry run predicts the testbed.
    """
    lim = np.full(8, magnitude_limit * math.cos(math.pi / 8))
    if first_row_full:
        lim[0] = magnitude_limit
    return lim


def polygon_max_speed(limits: np.ndarray) -> float:
    """Largest speed (m/s) inside the polygon ``{u : n_k' u <= l_k}``.

    The maximum of a convex norm over a polytope is at a vertex; vertices are
    intersections of two face lines that satisfy every row (28 candidates).
    """
    best = 0.0
    for a, b in itertools.combinations(range(8), 2):
        M = POLYGON_NORMALS[[a, b]]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        v = np.linalg.solve(M, limits[[a, b]])
        if np.all(POLYGON_NORMALS @ v <= limits + 1e-12):
            best = max(best, float(np.hypot(v[0], v[1])))
    return best


@dataclass(frozen=True)
class BarrierSpec:
    """Parameters of one certificate's QP (SI velocities, SI points).

    Attributes
    ----------
    safety_radius : float
        ``r`` in the pair rows, metres (for the unicycle certificates already
        ``safety_radius + 2 projection_distance``).
    barrier_gain : float
        ``gain`` of the pair rows (1/(m^4 s)); the walls use ``0.4 gain``.
    magnitude_limit : float
        Speed bound of the polygon, m/s.
    first_row_full : bool
        Polygon quirk of the SI certificate without boundary (see
        :func:`polygon_limits`).
    boundary : tuple of 4 float or None
        ``(x_min, x_max, y_min, y_max)`` in metres, or None for no wall rows.
    """

    safety_radius: float
    barrier_gain: float
    magnitude_limit: float
    first_row_full: bool
    boundary: Optional[tuple] = None

    @property
    def limits(self) -> np.ndarray:
        return polygon_limits(self.magnitude_limit, self.first_row_full)


@dataclass
class Solution:
    """Result of one QP solve.

    Attributes
    ----------
    u : ndarray, shape (n, 2) or None
        Optimal SI velocities, or None when the QP failed.
    method : str
        ``"active-set"``, ``"clarabel"``, ``"osqp"`` or ``"failed"``.
    message : str
        Why it failed (empty when it did not).
    """

    u: Optional[np.ndarray]
    method: str
    message: str = ""


def _pair_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    I, J = np.triu_indices(n, k=1)
    return I.astype(np.intp), J.astype(np.intp)


class BarrierQP:
    """The QP of one certificate for ``n`` robots and ``m_obs`` obstacle points, built once.

    Holds the DPP cvxpy problem (parameters: the nominal velocity, the pair
    and obstacle differences and their ``gain h^3``, the wall right-hand
    sides; the polygon is constant) used as the robust fallback, and the index
    data of the fast exact solver.

    Parameters
    ----------
    spec : BarrierSpec
        Certificate parameters.
    n : int
        Number of robots (>= 1).
    m_obs : int
        Number of static obstacle points (>= 0).
    """

    def __init__(self, spec: BarrierSpec, n: int, m_obs: int = 0) -> None:
        self.spec = spec
        self.n = n
        self.m_obs = m_obs
        self.I, self.J = _pair_index(n)
        self.n_pairs = len(self.I)
        # Obstacle rows: robot-major (robot i, obstacle k) -> row i*m_obs + k.
        self.obs_robot = np.repeat(np.arange(n, dtype=np.intp), m_obs)
        self.obs_index = np.tile(np.arange(m_obs, dtype=np.intp), n)
        self.limits = spec.limits
        self.r_max = polygon_max_speed(self.limits)
        self.n_walls = 4 if spec.boundary is not None else 0
        self._problem = None  # built lazily: the fast path rarely needs it
        self._const = None
        self._last_active: Optional[np.ndarray] = None
        #: Start each solve from the previous call's active set (speed only:
        #: the answer is unique and checked either way).
        self.warm_start = True

    # ------------------------------------------------------------------ rows
    def rows(self, p: np.ndarray, obstacles: Optional[np.ndarray]) -> dict:
        """Data of every row that depends on the SI points.

        Parameters
        ----------
        p : ndarray, shape (n, 2)
            SI points, metres.
        obstacles : ndarray, shape (m_obs, 2) or None
            Static obstacle points, metres.

        Returns
        -------
        dict
            ``d_pair`` (P, 2) ``p_i - p_j``; ``b_pair`` (P,) ``gain h^3``;
            ``d_obs`` (n m_obs, 2); ``b_obs`` (n m_obs,); ``b_wall`` (n, 4) or
            None.
        """
        s = self.spec
        r2 = s.safety_radius**2
        d_pair = p[self.I] - p[self.J]
        h = np.einsum("ij,ij->i", d_pair, d_pair) - r2
        b_pair = s.barrier_gain * h**3
        if self.m_obs:
            d_obs = p[self.obs_robot] - obstacles[self.obs_index]
            ho = np.einsum("ij,ij->i", d_obs, d_obs) - r2
            b_obs = s.barrier_gain * ho**3
        else:
            d_obs = np.zeros((0, 2))
            b_obs = np.zeros(0)
        b_wall = None
        if s.boundary is not None:
            x_min, x_max, y_min, y_max = s.boundary
            half = s.safety_radius / 2
            g = 0.4 * s.barrier_gain
            b_wall = np.empty((self.n, 4))
            b_wall[:, 0] = g * (y_max - half - p[:, 1]) ** 3
            b_wall[:, 1] = g * (p[:, 1] - y_min - half) ** 3
            b_wall[:, 2] = g * (x_max - half - p[:, 0]) ** 3
            b_wall[:, 3] = g * (p[:, 0] - x_min - half) ** 3
        return {"d_pair": d_pair, "b_pair": b_pair, "d_obs": d_obs, "b_obs": b_obs, "b_wall": b_wall}

    # ------------------------------------------------------------ cvxpy form
    def _build_problem(self):
        import cvxpy as cp  # imported here: cvxpy costs ~1 s to import

        n = self.n
        U = cp.Variable((n, 2), name="u")
        u_hat = cp.Parameter((n, 2), name="u_hat")
        params = {"u_hat": u_hat}
        cons = []
        if self.n_pairs:
            D = cp.Parameter((self.n_pairs, 2), name="d_pair")
            bp = cp.Parameter(self.n_pairs, name="b_pair")
            # -2 d'(u_i - u_j) <= b: elementwise parameter x affine, so DPP
            # with A's sparsity (4 entries per row), no dense parameter matrix.
            cons.append(-2 * cp.sum(cp.multiply(D, U[self.I, :] - U[self.J, :]), axis=1) <= bp)
            params["d_pair"], params["b_pair"] = D, bp
        if self.m_obs:
            Do = cp.Parameter((n * self.m_obs, 2), name="d_obs")
            bo = cp.Parameter(n * self.m_obs, name="b_obs")
            cons.append(-2 * cp.sum(cp.multiply(Do, U[self.obs_robot, :]), axis=1) <= bo)
            params["d_obs"], params["b_obs"] = Do, bo
        cons.append(U @ POLYGON_NORMALS.T <= np.broadcast_to(self.limits, (n, 8)))
        if self.n_walls:
            bw = cp.Parameter((n, 4), name="b_wall")
            cons.append(U @ _WALL_NORMALS.T <= bw)
            params["b_wall"] = bw
        prob = cp.Problem(cp.Minimize(cp.sum_squares(U - u_hat)), cons)
        assert prob.is_dpp()  # internal invariant, not an argument check
        self._problem = (prob, U, params, cons)

    def solve_cvxpy(self, u_hat: np.ndarray, rows: dict, solver: str = "CLARABEL") -> Solution:
        """Solve the cached DPP problem with every row through cvxpy.

        Parameters
        ----------
        u_hat : ndarray, shape (n, 2)
            Nominal SI velocities, m/s.
        rows : dict
            Output of :meth:`rows`.
        solver : {"CLARABEL", "OSQP"}
            Solver; OSQP is run with polishing and tight tolerances.
        """
        import cvxpy as cp

        if self._problem is None:
            self._build_problem()
        prob, U, params, _ = self._problem
        params["u_hat"].value = u_hat
        if self.n_pairs:
            params["d_pair"].value = rows["d_pair"]
            params["b_pair"].value = rows["b_pair"]
        if self.m_obs:
            params["d_obs"].value = rows["d_obs"]
            params["b_obs"].value = rows["b_obs"]
        if self.n_walls:
            params["b_wall"].value = rows["b_wall"]
        try:
            if solver == "OSQP":
                # polishing=True: cvxpy otherwise skips polishing on warm solves.
                prob.solve(solver=cp.OSQP, polishing=True, eps_abs=1e-10, eps_rel=1e-10,
                           max_iter=200000, warm_start=False)
            else:
                prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10,
                           tol_ktratio=1e-8)
        except cp.error.SolverError as exc:  # noqa: BLE001 - reported as a failure
            return Solution(None, "failed", f"{solver}: {exc}")
        if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or U.value is None:
            return Solution(None, "failed", f"{solver}: status {prob.status}")
        return Solution(np.array(U.value, dtype=np.float64), solver.lower())

    # ------------------------------------------------------ fast exact path
    def _constant_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Polygon (8 per robot) and wall (4 per robot) rows: A block and row norms."""
        if self._const is None:
            n = self.n
            per = [POLYGON_NORMALS] + ([_WALL_NORMALS] if self.n_walls else [])
            normals = np.vstack(per)  # (8 or 12, 2)
            k = normals.shape[0]
            A = np.zeros((n * k, 2 * n))
            r = np.arange(n * k)
            robot = np.repeat(np.arange(n), k)
            A[r, 2 * robot] = np.tile(normals[:, 0], n)
            A[r, 2 * robot + 1] = np.tile(normals[:, 1], n)
            self._const = (A, np.ones(n * k))
        return self._const

    def candidate_rows(self, rows: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rows that can be active, as a dense system.

        A pair row is implied by the two polygons (so dropped) when
        ``4 |p_i - p_j| R_max <= gain h^3``: its left side is at most
        ``2 |d| (|u_i| + |u_j|) <= 4 |d| R_max``; an obstacle row when
        ``2 |d| R_max <= gain h^3``. The feasible set, hence the answer, is
        unchanged.

        Returns
        -------
        A : ndarray, shape (m, 2 n)
        b : ndarray, shape (m,)
        norms : ndarray, shape (m,)
            Euclidean norms of the rows of ``A``.
        ids : ndarray of int, shape (m,)
            Index of each row in the full row space.
        """
        n = self.n
        margin = 1.0 + 1e-9  # keep rows that are redundant only up to rounding
        blocks_A, blocks_b, blocks_norm, blocks_id = [], [], [], []
        if self.n_pairs:
            d, bp = rows["d_pair"], rows["b_pair"]
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            keep = np.flatnonzero(bp <= 4.0 * dist * self.r_max * margin)
            k = len(keep)
            if k:
                Ap = np.zeros((k, 2 * n))
                r = np.arange(k)
                i2, j2 = 2 * self.I[keep], 2 * self.J[keep]
                dk = 2.0 * d[keep]
                Ap[r, i2], Ap[r, i2 + 1] = -dk[:, 0], -dk[:, 1]
                Ap[r, j2], Ap[r, j2 + 1] = dk[:, 0], dk[:, 1]
                blocks_A.append(Ap)
                blocks_b.append(bp[keep])
                blocks_norm.append(np.sqrt(2.0) * 2.0 * dist[keep])
                blocks_id.append(keep)
        if self.m_obs:
            d, bo = rows["d_obs"], rows["b_obs"]
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            keep = np.flatnonzero(bo <= 2.0 * dist * self.r_max * margin)
            k = len(keep)
            if k:
                Ao = np.zeros((k, 2 * n))
                r = np.arange(k)
                i2 = 2 * self.obs_robot[keep]
                dk = 2.0 * d[keep]
                Ao[r, i2], Ao[r, i2 + 1] = -dk[:, 0], -dk[:, 1]
                blocks_A.append(Ao)
                blocks_b.append(bo[keep])
                blocks_norm.append(2.0 * dist[keep])
                blocks_id.append(self.n_pairs + keep)
        Ac, norm_c = self._constant_rows()
        blocks_A.append(Ac)
        if self.n_walls:
            bc = np.concatenate([np.broadcast_to(self.limits, (n, 8)), rows["b_wall"]], axis=1).ravel()
        else:
            bc = np.tile(self.limits, n)
        blocks_b.append(bc)
        blocks_norm.append(norm_c)
        blocks_id.append(self.n_pairs + n * self.m_obs + np.arange(len(bc)))
        if len(blocks_A) == 1:
            return Ac, bc, norm_c, blocks_id[0]
        return (np.vstack(blocks_A), np.concatenate(blocks_b), np.concatenate(blocks_norm),
                np.concatenate(blocks_id))

    def solve_active_set(self, u_hat: np.ndarray, rows: dict) -> Solution:
        """Exact solve by the dual active-set method, warm started, KKT-verified."""
        A, b, norms, ids = self.candidate_rows(rows)
        n_full = self.n_pairs + self.n * self.m_obs + self.n * (8 + self.n_walls)
        start = []
        if self.warm_start and self._last_active is not None and len(self._last_active):
            pos = np.full(n_full, -1, dtype=np.intp)
            pos[ids] = np.arange(len(ids))
            start = [int(k) for k in pos[self._last_active] if k >= 0]
        res = dual_active_set(A, b, norms, u_hat.ravel(), start)
        if res is None:
            return Solution(None, "failed", "active set: no certified answer")
        u, active = res
        self._last_active = ids[active]
        return Solution(u.reshape(self.n, 2), "active-set")

    # ------------------------------------------------------------- dispatch
    def solve(self, u_hat: np.ndarray, p: np.ndarray, obstacles: Optional[np.ndarray] = None) -> Solution:
        """Certified SI velocities for nominal ``u_hat`` (n, 2) at points ``p`` (n, 2).

        The exact active-set solver first; if it cannot certify an answer
        (infeasible, degenerate or iteration cap), the cvxpy problem with
        Clarabel, then OSQP with polishing.
        """
        rows = self.rows(p, obstacles)
        sol = self.solve_active_set(u_hat, rows)
        if sol.u is not None:
            return sol
        self._last_active = None
        for solver in ("CLARABEL", "OSQP"):
            alt = self.solve_cvxpy(u_hat, rows, solver)
            if alt.u is not None:
                return self._refine(alt, u_hat, rows)
        return Solution(None, "failed", f"{sol.message}; {alt.message}")

    def _refine(self, sol: Solution, u_hat: np.ndarray, rows: dict) -> Solution:
        """Polish an interior-point answer: re-solve the KKT system on its near-active rows.

        The refined point is kept only if it passes the KKT check; otherwise
        the solver's own answer (accurate to about its tolerance) is returned.
        """
        A, b, norms, _ = self.candidate_rows(rows)
        slack = A @ sol.u.ravel() - b
        S = [int(k) for k in np.flatnonzero(slack > -1e-7 * (1.0 + np.abs(b)))]
        # The active-set method started from the solver's near-active rows
        # (it drops rows with negative multipliers, adds violated ones, and
        # checks the KKT conditions before answering).
        res = dual_active_set(A, b, norms, u_hat.ravel(), S)
        if res is None:
            return sol
        u, _ = res
        return Solution(u.reshape(self.n, 2), sol.method + "+kkt")


# Acceptance tolerances of an answer (KKT check), in the units of the rows
# (m^2/s: -2 d'u) and of the multipliers.
PRIMAL_TOL = 1e-10
DUAL_TOL = 1e-10


def _kkt_solve(A: np.ndarray, b: np.ndarray, u_hat: np.ndarray, S: list):
    """Equality-constrained optimum on the rows ``S``: ``(u, lam)`` or None if singular.

    With ``H = 2 I``: ``u = u_hat - A_S' lam / 2`` and ``A_S u = b_S`` give
    ``(A_S A_S') lam = 2 (A_S u_hat - b_S)``.
    """
    if not S:
        return u_hat.copy(), np.zeros(0)
    AS = A[S]
    G = AS @ AS.T
    try:
        L = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        return None
    # A near-singular G (parallel rows) gives meaningless multipliers.
    diag = np.diag(L)
    if diag.min() < 1e-7 * max(1.0, diag.max()):
        return None
    lam = np.linalg.solve(G, 2.0 * (AS @ u_hat - b[S]))
    return u_hat - 0.5 * (AS.T @ lam), lam


def _tri(L: np.ndarray, v: np.ndarray, trans: int = 0) -> np.ndarray:
    """Solve ``L x = v`` (``trans=0``) or ``L' x = v`` (``trans=1``), ``L`` lower triangular."""
    from scipy.linalg.lapack import dtrtrs  # LAPACK directly: a few microseconds per call

    x, info = dtrtrs(L, v, lower=1, trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError("singular triangular factor")
    return x


def dual_active_set(
    A: np.ndarray,
    b: np.ndarray,
    norms: np.ndarray,
    u_hat: np.ndarray,
    start: list,
    max_iter: Optional[int] = None,
):
    """Projection of ``u_hat`` on ``{u : A u <= b}`` (Goldfarb-Idnani, Hessian ``2 I``).

    The method keeps a set ``S`` of active rows with multipliers
    ``lam >= 0`` and ``u = u_hat - A_S' lam / 2`` optimal for the rows of
    ``S`` alone; it adds the most violated row (after dividing by the row
    norm), moving ``u`` in the null space of ``A_S`` and dropping rows whose
    multiplier reaches zero first. The Cholesky factor of ``A_S A_S'`` is
    updated by one row per addition, so an addition costs ``O(|S|^2 + m k)``.

    Parameters
    ----------
    A : ndarray, shape (m, k)
    b : ndarray, shape (m,)
    norms : ndarray, shape (m,)
        Row norms of ``A``; violations are compared after dividing by them.
    u_hat : ndarray, shape (k,)
    start : list of int
        Rows to try as the initial active set (warm start); any list is
        valid: rows are dropped until the multipliers are non-negative.
    max_iter : int, optional
        Cap on added/dropped rows (default ``4 m + 20``).

    Returns
    -------
    (u, active) or None
        The optimum and its active rows, after an independent re-solve on
        the active set and a check of primal feasibility (every row to
        ``PRIMAL_TOL (1 + |b|)``) and dual feasibility; None when the problem is
        infeasible or no answer passes the check.
    """
    m = A.shape[0]
    if max_iter is None:
        max_iter = 4 * m + 20
    zero_rows = norms <= 0.0
    if np.any(zero_rows & (b < 0.0)):
        return None  # 0 <= b < 0: two points coincide inside the safety radius
    inv_norms = np.where(zero_rows, 0.0, 1.0 / np.where(zero_rows, 1.0, norms))
    tol = PRIMAL_TOL * (1.0 + np.abs(b))

    # Warm start: an active set whose equality optimum has lam >= 0 is a valid
    # Goldfarb-Idnani starting point (the optimum of the QP over those rows).
    S = list(dict.fromkeys(start))
    lam = np.zeros(0)
    L = np.zeros((0, 0))
    while S:
        AS = A[S]
        try:
            L = np.linalg.cholesky(AS @ AS.T)
        except np.linalg.LinAlgError:
            S = []
            break
        if np.diag(L).min() < 1e-7 * max(1.0, np.diag(L).max()):
            S = []  # nearly dependent rows: start cold
            break
        lam = _tri(L, _tri(L, 2.0 * (AS @ u_hat - b[S])), trans=1)
        if lam.min() >= 0.0:
            break
        del S[int(np.argmin(lam))]
    if S:
        u = u_hat - 0.5 * (A[S].T @ lam)
    else:
        u, lam, L = u_hat.copy(), np.zeros(0), np.zeros((0, 0))

    s = A @ u - b
    it = 0
    while True:
        viol = (s - tol) * inv_norms
        p = int(np.argmax(viol))
        if viol[p] <= 0.0:
            break
        a = A[p]
        aa = float(a @ a)
        lam_p = 0.0
        while True:
            it += 1
            if it > max_iter:
                return None
            if S:
                AS = A[S]
                w = AS @ a
                l = _tri(L, w)
                r2 = aa - float(l @ l)
                delta = -_tri(L, l, trans=1)
                z = -0.5 * (a + AS.T @ delta)
            else:
                w = l = delta = np.zeros(0)
                r2 = aa
                z = -0.5 * a
            # a' z = -r2 / 2, r2 = |a|^2 - w' G^-1 w the part of a outside span(A_S).
            t1 = 2.0 * s[p] / r2 if r2 > 1e-12 * aa else np.inf
            neg = np.flatnonzero(delta < 0.0)
            if len(neg):
                ratios = lam[neg] / -delta[neg]
                kmin = int(np.argmin(ratios))
                t2, block = float(ratios[kmin]), int(neg[kmin])
            else:
                t2, block = np.inf, -1
            t = min(t1, t2)
            if not np.isfinite(t):
                return None  # a_p is a non-negative combination of active rows: infeasible
            u = u + t * z
            s = s + t * (A @ z)
            lam = lam + t * delta
            lam_p += t
            if t1 <= t2:
                k = len(S)
                L_new = np.zeros((k + 1, k + 1))
                L_new[:k, :k] = L
                L_new[k, :k] = l
                L_new[k, k] = math.sqrt(r2)
                L = L_new
                S.append(p)
                lam = np.append(lam, lam_p)
                break
            del S[block]
            lam = np.delete(lam, block)
            if S:
                AS = A[S]
                L = np.linalg.cholesky(AS @ AS.T)
            else:
                L = np.zeros((0, 0))

    # Independent final re-solve on the active set, then the KKT check.
    res = _kkt_solve(A, b, u_hat, S)
    if res is None:
        return None
    u, lam = res
    if len(lam) and lam.min() < -DUAL_TOL:
        return None
    if np.any(A @ u - b > tol):
        return None
    return u, np.asarray(S, dtype=np.intp)
