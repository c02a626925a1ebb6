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
    "polygon_vertices",
    "POLYGON_NORMALS",
    "dual_active_set",
    "load_lapack",
    "SparseRows",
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


def polygon_vertices(limits: np.ndarray) -> np.ndarray:
    """Vertices (v, 2) of the polygon ``{u : n_k' u <= l_k}``, in m/s.

    Intersections of two face lines that satisfy every row (28 candidates),
    duplicates removed.
    """
    verts = []
    for a, b in itertools.combinations(range(8), 2):
        M = POLYGON_NORMALS[[a, b]]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        v = np.linalg.solve(M, limits[[a, b]])
        if np.all(POLYGON_NORMALS @ v <= limits + 1e-12) and not any(np.allclose(v, w, atol=1e-14) for w in verts):
            verts.append(v)
    return np.array(verts)


def polygon_max_speed(limits: np.ndarray) -> float:
    """Largest speed (m/s) inside the polygon: the maximum of a norm over a polytope is at a vertex."""
    return float(np.max(np.linalg.norm(polygon_vertices(limits), axis=1)))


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
    def _constant_rows(self) -> tuple:
        """Polygon rows (8 per robot, constant) and wall rows (4 per robot, right sides per call), cached."""
        if self._const is None:
            n = self.n
            blocks = []
            first = self.n_pairs + n * self.m_obs
            for normals, offset in ((POLYGON_NORMALS, 0), (_WALL_NORMALS, 8 * n)):
                k = normals.shape[0]
                m = n * k
                robot = np.repeat(np.arange(n, dtype=np.intp), k)
                idx = np.stack([2 * robot, 2 * robot + 1, np.full(m, 2 * n), np.full(m, 2 * n + 1)], axis=1)
                coef = np.zeros((m, 4))
                coef[:, :2] = np.tile(normals, (n, 1))
                b = np.tile(self.limits, n) if offset == 0 else np.zeros(m)
                blocks.append(SparseRows(n, idx, coef, b, np.ones(m), first + offset + np.arange(m)))
            self._const = tuple(blocks)
        return self._const

    def candidate_rows(self, rows: dict) -> "SparseRows":
        """The rows that can be active, in sparse form.

        A pair row is implied by the two polygons (so dropped) when
        ``4 |p_i - p_j| R_max <= gain h^3``: its left side is at most
        ``2 |d| (|u_i| + |u_j|) <= 4 |d| R_max``; an obstacle row when
        ``2 |d| R_max <= gain h^3``; a wall row when its right side is at least
        ``R_max``. The feasible set, hence the answer, is unchanged (a 1e-9
        relative margin keeps rows redundant only up to rounding).
        """
        n = self.n
        margin = 1.0 + 1e-9
        idx, coef, bs, norms, ids = [], [], [], [], []
        if self.n_pairs:
            d, bp = rows["d_pair"], rows["b_pair"]
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            keep = np.flatnonzero(bp <= 4.0 * dist * self.r_max * margin)
            if len(keep):
                # -2 d'(u_i - u_j): coefficients -2d on robot i, +2d on robot j.
                i2, j2 = 2 * self.I[keep], 2 * self.J[keep]
                idx.append(np.stack([i2, i2 + 1, j2, j2 + 1], axis=1))
                dk = 2.0 * d[keep]
                coef.append(np.concatenate([-dk, dk], axis=1))
                bs.append(bp[keep])
                norms.append(2.0 * math.sqrt(2.0) * dist[keep])
                ids.append(keep)
        if self.m_obs:
            d, bo = rows["d_obs"], rows["b_obs"]
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            keep = np.flatnonzero(bo <= 2.0 * dist * self.r_max * margin)
            if len(keep):
                i2 = 2 * self.obs_robot[keep]
                k = len(keep)
                idx.append(np.stack([i2, i2 + 1, np.full(k, 2 * n), np.full(k, 2 * n + 1)], axis=1))
                coef.append(np.concatenate([-2.0 * d[keep], np.zeros((k, 2))], axis=1))
                bs.append(bo[keep])
                norms.append(2.0 * dist[keep])
                ids.append(self.n_pairs + keep)
        poly, wall = self._constant_rows()
        if self.n_walls:
            # A wall row n'u_i <= b with b >= R_max is implied by the polygon
            # (|n| = 1): robots more than ~0.15 m from a wall margin drop it.
            bw = rows["b_wall"].ravel()
            keep = np.flatnonzero(bw <= self.r_max * margin)
            if len(keep):
                idx.append(wall.idx[keep])
                coef.append(wall.coef[keep])
                bs.append(bw[keep])
                norms.append(wall.norms[keep])
                ids.append(wall.ids[keep])
        idx.append(poly.idx)
        coef.append(poly.coef)
        bs.append(poly.b)
        norms.append(poly.norms)
        ids.append(poly.ids)
        if len(idx) == 1:
            return SparseRows(n, idx[0], coef[0], bs[0], norms[0], ids[0])
        return SparseRows(n, np.concatenate(idx), np.concatenate(coef), np.concatenate(bs),
                          np.concatenate(norms), np.concatenate(ids))

    def solve_active_set(self, u_hat: np.ndarray, rows: dict) -> Solution:
        """Exact solve by the dual active-set method, warm started, KKT-verified."""
        R = self.candidate_rows(rows)
        start: list = []
        if self.warm_start and self._last_active is not None and len(self._last_active):
            n_full = self.n_pairs + self.n * self.m_obs + self.n * (8 + self.n_walls)
            pos = np.full(n_full, -1, dtype=np.intp)
            pos[R.ids] = np.arange(len(R.ids))
            start = [int(k) for k in pos[self._last_active] if k >= 0]
        res = dual_active_set(R, u_hat, start)
        if res is None:
            return Solution(None, "failed", "active set: no certified answer")
        u, active = res
        self._last_active = R.ids[active]
        return Solution(u, "active-set")

    # ------------------------------------------------------------- dispatch
    def solve(self, u_hat: np.ndarray, p: np.ndarray, obstacles: Optional[np.ndarray] = None) -> Solution:
        """Certified SI velocities for nominal ``u_hat`` (n, 2) at points ``p`` (n, 2).

        The exact active-set solver first; if it cannot certify an answer
        (infeasible, degenerate or iteration cap), the cvxpy problem with
        Clarabel, then OSQP with polishing, each refined on its active set.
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
        """Polish an interior-point answer with the active-set method started from its near-active rows.

        The refined point is kept only if it passes the KKT check; otherwise
        the solver's own answer (accurate to about its tolerance) is returned.
        """
        R = self.candidate_rows(rows)
        slack = R.apply(sol.u) - R.b
        S = [int(k) for k in np.flatnonzero(slack > -1e-7 * (1.0 + np.abs(R.b)))]
        res = dual_active_set(R, u_hat, S)
        if res is None:
            return sol
        return Solution(res[0], sol.method + "+kkt")


@dataclass
class SparseRows:
    """Rows ``sum_a coef[r, a] u[idx[r, a]] <= b[r]`` of the QP, ``u`` flattened robot-major (2 n,).

    Every row touches one robot (two coefficients and two zero-coefficient
    slots on the dummy entries ``2 n, 2 n + 1``) or two (a pair row), so
    products with ``A`` are one gather or one bincount and ``A_S A_S'`` is
    a comparison of index slots: no dense ``A`` and no BLAS call (multithreaded
    BLAS on small matrices was measured 10-50 times slower on a loaded machine).

    Attributes
    ----------
    n : int
        Number of robots.
    idx : ndarray of int, shape (m, 4)
        Entries of ``u`` (with the two dummies appended) each row touches.
    coef : ndarray, shape (m, 4)
        Their coefficients.
    b : ndarray, shape (m,)
    norms : ndarray, shape (m,)
        Euclidean norms of the rows.
    ids : ndarray of int, shape (m,)
        Index of each row in the full row space (pairs, obstacles, polygon, walls).
    """

    n: int
    idx: np.ndarray
    coef: np.ndarray
    b: np.ndarray
    norms: np.ndarray
    ids: np.ndarray

    def _padded(self, u: np.ndarray) -> np.ndarray:
        return np.concatenate([u.ravel(), (0.0, 0.0)])

    def apply(self, u: np.ndarray, S=None) -> np.ndarray:
        """``A u`` (or ``A_S u``) for ``u`` (n, 2)."""
        uf = self._padded(u)
        if S is None:
            return np.einsum("ij,ij->i", self.coef, uf[self.idx])
        return np.einsum("ij,ij->i", self.coef[S], uf[self.idx[S]])

    def apply_t(self, S, lam: np.ndarray) -> np.ndarray:
        """``A_S' lam`` as an (n, 2) array."""
        w = self.coef[S] * lam[:, None]
        g = np.bincount(self.idx[S].ravel(), w.ravel(), 2 * self.n + 2)
        return g[:-2].reshape(self.n, 2)

    def gram(self, S) -> np.ndarray:
        """``A_S A_S'`` (k, k), from ``A_S`` scattered densely (k, 2 n + 2).

        ``einsum`` (numpy's own loops, no BLAS) measured 26 us for 34 rows
        of 24 robots, against 212 us for comparing index slots.
        """
        k = len(S)
        dense = np.zeros((k, 2 * self.n + 2))
        dense[np.arange(k)[:, None], self.idx[S]] = self.coef[S]  # slots of a row are distinct
        return np.einsum("ik,jk->ij", dense, dense)

    def gram_col(self, S, p: int) -> np.ndarray:
        """``A_S a_p`` (k,)."""
        idx, coef = self.idx[S], self.coef[S]
        same = idx[:, :, None] == self.idx[p][None, None, :]
        return np.einsum("rab,ra,b->r", same, coef, self.coef[p])

    def row(self, p: int) -> np.ndarray:
        """Row ``p`` of ``A`` as an (n, 2) array."""
        g = np.zeros(2 * self.n + 2)
        np.add.at(g, self.idx[p], self.coef[p])
        return g[:-2].reshape(self.n, 2)

    def dense(self) -> np.ndarray:
        """``A`` as a dense (m, 2 n) array (for tests and diagnostics)."""
        m = len(self.b)
        A = np.zeros((m, 2 * self.n + 2))
        np.add.at(A, (np.repeat(np.arange(m), 4), self.idx.ravel()), self.coef.ravel())
        return A[:, :-2]


# Acceptance tolerances of an answer (KKT check), in the units of the rows
# (m^2/s for the pair rows) and of the multipliers.
PRIMAL_TOL = 1e-10
DUAL_TOL = 1e-10


_dtrtrs = None


def load_lapack() -> None:
    """Import LAPACK's triangular solve (``scipy.linalg``, ~1 s cold) now rather than in the first solve.

    Called by the certificate factories, so a script pays the import when it
    builds its certificate, not inside its first control step.
    """
    global _dtrtrs
    if _dtrtrs is None:
        from scipy.linalg.lapack import dtrtrs

        _dtrtrs = dtrtrs


def _tri(L: np.ndarray, v: np.ndarray, trans: int = 0) -> np.ndarray:
    """Solve ``L x = v`` (``trans=0``) or ``L' x = v`` (``trans=1``), ``L`` lower triangular.

    LAPACK ``dtrtrs`` directly: ~2 us for 44 rows where ``numpy.linalg.solve``
    takes ~21 us (measured here).
    """
    if _dtrtrs is None:
        load_lapack()
    x, info = _dtrtrs(L, v, lower=1, trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError("singular triangular factor")
    return x


def _factor(R: SparseRows, S: list) -> Optional[np.ndarray]:
    """Cholesky factor of ``A_S A_S'``, or None when the rows are (nearly) dependent."""
    try:
        L = np.linalg.cholesky(R.gram(S))
    except np.linalg.LinAlgError:
        return None
    diag = np.diag(L)
    if diag.min() < 1e-7 * max(1.0, diag.max()):
        return None
    return L


def _kkt_solve(R: SparseRows, u_hat: np.ndarray, S: list):
    """Equality-constrained optimum on the rows ``S``: ``(u, lam)`` or None if singular.

    With ``H = 2 I``: ``u = u_hat - A_S' lam / 2`` and ``A_S u = b_S`` give
    ``(A_S A_S') lam = 2 (A_S u_hat - b_S)``.
    """
    if not S:
        return u_hat.copy(), np.zeros(0)
    L = _factor(R, S)
    if L is None:
        return None
    lam = _tri(L, _tri(L, 2.0 * (R.apply(u_hat, S) - R.b[S])), trans=1)
    return u_hat - 0.5 * R.apply_t(S, lam), lam


def dual_active_set(R: SparseRows, u_hat: np.ndarray, start: list, max_iter: Optional[int] = None):
    """Projection of ``u_hat`` on ``{u : A u <= b}`` (Goldfarb-Idnani, Hessian ``2 I``).

    The method keeps a set ``S`` of active rows with multipliers
    ``lam >= 0`` and ``u = u_hat - A_S' lam / 2`` optimal for the rows of
    ``S`` alone; it adds the most violated row (after dividing by the row
    norm), moving ``u`` in the null space of ``A_S`` and dropping rows whose
    multiplier reaches zero first. The Cholesky factor of ``A_S A_S'`` grows
    by one row per addition (``O(|S|^2)``) and is refactored on a drop.

    Parameters
    ----------
    R : SparseRows
        The rows (``m`` of them).
    u_hat : ndarray, shape (n, 2)
    start : list of int
        Rows to try as the initial active set (warm start); any list is
        valid: rows are dropped until the multipliers are non-negative.
    max_iter : int, optional
        Cap on added/dropped rows (default ``4 m + 20``).

    Returns
    -------
    (u, active) or None
        The optimum (n, 2) and its active rows, after an independent re-solve
        on the active set and a check of primal feasibility (every row to
        ``PRIMAL_TOL (1 + |b|)``) and dual feasibility; None when the problem
        is infeasible or no answer passes the check.
    """
    b, norms = R.b, R.norms
    m = len(b)
    if m == 0:
        return u_hat.copy(), np.zeros(0, dtype=np.intp)
    if max_iter is None:
        max_iter = 4 * m + 20
    zero_rows = norms <= 0.0
    if np.any(zero_rows & (b < 0.0)):
        return None  # 0 <= b < 0: two points coincide inside the safety radius
    inv_norms = np.where(zero_rows, 0.0, 1.0 / np.where(zero_rows, 1.0, norms))
    tol = PRIMAL_TOL * (1.0 + np.abs(b))

    # Warm start: an active set whose equality optimum has lam >= 0 is a valid
    # Goldfarb-Idnani starting point (the optimum of the QP over those rows).
    # From the previous step's active set, a few rounds of "keep the rows with
    # lam >= 0, add every violated row" usually land on the answer in one or
    # two factorizations instead of one Goldfarb-Idnani step per changed row.
    S = list(dict.fromkeys(start))
    L = _factor(R, S) if S else None
    if L is None:
        S = []
    rounds = 0
    while S:
        lam = _tri(L, _tri(L, 2.0 * (R.apply(u_hat, S) - b[S])), trans=1)
        if lam.min() < 0.0:
            # Drop every row with a negative multiplier at once (fewer
            # refactorings than one at a time).
            S = [k for k, v in zip(S, lam) if v >= 0.0]
            L = _factor(R, S) if S else None
            if L is None:
                S = []
            continue
        u = u_hat - 0.5 * R.apply_t(S, lam)
        s = R.apply(u) - b
        rounds += 1
        if rounds > 3:
            break
        viol = np.flatnonzero((s - tol) * inv_norms > 0.0)
        if len(viol) == 0:
            break
        in_S = set(S)
        S_try = S + [int(k) for k in viol if k not in in_S]
        L_try = _factor(R, S_try)
        if L_try is None:
            break  # keep the valid start S; Goldfarb-Idnani adds the rest
        if _tri(L_try, _tri(L_try, 2.0 * (R.apply(u_hat, S_try) - b[S_try])), trans=1).min() < 0.0:
            break
        S, L = S_try, L_try
    if not S:
        u, lam, L = u_hat.copy(), np.zeros(0), np.zeros((0, 0))
        s = R.apply(u) - b

    # (u, lam) solve the equality system on S directly until a step is taken.
    direct = True
    it = 0
    while True:
        viol = (s - tol) * inv_norms
        p = int(np.argmax(viol))
        if viol[p] <= 0.0:
            break
        aa = float(norms[p] ** 2)
        lam_p = 0.0
        while True:
            it += 1
            if it > max_iter:
                return None
            if S:
                w = R.gram_col(S, p)
                l = _tri(L, w)
                r2 = aa - float(l @ l)
                delta = -_tri(L, l, trans=1)
                z = -0.5 * R.apply_t(S + [p], np.append(delta, 1.0))
            else:
                l = delta = np.zeros(0)
                r2 = aa
                z = -0.5 * R.row(p)
            # a_p' z = -r2 / 2, r2 = |a_p|^2 - w' G^-1 w: the part of a_p outside span(A_S).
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
            direct = False
            u = u + t * z
            s = s + t * R.apply(z)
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
            L = _factor(R, S) if S else np.zeros((0, 0))
            if L is None:
                return None

    # Final re-solve on the active set with the current factor (removes the
    # drift of the incremental updates), then the KKT check: stationarity holds
    # by construction, complementarity on S by the solve.
    if not direct and S:
        lam = _tri(L, _tri(L, 2.0 * (R.apply(u_hat, S) - b[S])), trans=1)
        u = u_hat - 0.5 * R.apply_t(S, lam)
        s = R.apply(u) - b
    elif not direct:
        u, lam = u_hat.copy(), np.zeros(0)
        s = R.apply(u) - b
    if len(lam) and lam.min() < -DUAL_TOL:
        return None
    if np.any(s > tol):
        return None
    return u, np.asarray(S, dtype=np.intp)
