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

# Pair row coefficients: -2 d on robot i, +2 d on robot j.
_PAIR_SIGNS = np.array([[-2.0], [2.0]])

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
    boundary: tuple | None = None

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

    u: np.ndarray | None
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
        #: Size of the full row space (pairs, obstacles, polygon, walls).
        self.n_rows = self.n_pairs + n * m_obs + n * (8 + self.n_walls)
        if spec.boundary is not None:
            x_min, x_max, y_min, y_max = spec.boundary
            half = spec.safety_radius / 2
            self._wall_offset = np.array([y_max - half, -(y_min + half), x_max - half, -(x_min + half)])
        # Entries of u each pair row touches (robot i's two, then robot j's).
        self._pair_slots = np.stack([2 * self.I, 2 * self.I + 1, 2 * self.J, 2 * self.J + 1], axis=1)
        self._problem = None  # built lazily: the fast path rarely needs it
        self._full: SparseRows | None = None
        self._last_active: np.ndarray | None = None
        #: Start each solve from the previous call's active set (speed only:
        #: the answer is unique and checked either way).
        self.warm_start = True

    # ------------------------------------------------------------------ rows
    def rows(self, p: np.ndarray, obstacles: np.ndarray | None) -> dict:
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
            None; ``dist2_pair`` (P,) and ``dist2_obs`` (n m_obs,) the squared
            distances.
        """
        s = self.spec
        r2 = s.safety_radius**2
        d_pair = p.take(self.I, axis=0)
        d_pair -= p.take(self.J, axis=0)
        dx, dy = d_pair[:, 0], d_pair[:, 1]
        dist2 = dx * dx + dy * dy
        h = dist2 - r2
        b_pair = s.barrier_gain * (h * h * h)
        if self.m_obs:
            d_obs = p.take(self.obs_robot, axis=0) - obstacles.take(self.obs_index, axis=0)
            dist2_obs = d_obs[:, 0] ** 2 + d_obs[:, 1] ** 2
            ho = dist2_obs - r2
            b_obs = s.barrier_gain * (ho * ho * ho)
        else:
            d_obs = np.zeros((0, 2))
            dist2_obs = b_obs = np.zeros(0)
        b_wall = None
        if s.boundary is not None:
            # Distances to the four wall margins (upper, lower, right, left): offset - n'p.
            hw = self._wall_offset - p @ _WALL_NORMALS.T
            b_wall = (0.4 * s.barrier_gain) * (hw * hw * hw)
        return {"d_pair": d_pair, "b_pair": b_pair, "d_obs": d_obs, "b_obs": b_obs, "b_wall": b_wall,
                "dist2_pair": dist2, "dist2_obs": dist2_obs}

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
    def _full_rows(self) -> SparseRows:
        """Every row of the full row space, cached; per call only the pair and obstacle
        coefficients, the right sides and the pair and obstacle norms are rewritten."""
        if self._full is None:
            n, P, M = self.n, self.n_pairs, self.n * self.m_obs
            dummies = (2 * n, 2 * n + 1)
            idx = [self._pair_slots]
            coef = [np.zeros((P, 4))]
            b = [np.zeros(P)]
            if M:
                i2 = 2 * self.obs_robot
                idx.append(np.stack([i2, i2 + 1, np.full(M, dummies[0]), np.full(M, dummies[1])], axis=1))
                coef.append(np.zeros((M, 4)))
                b.append(np.zeros(M))
            for normals, rhs in ((POLYGON_NORMALS, self.limits), (_WALL_NORMALS, None)):
                if rhs is None and not self.n_walls:
                    continue
                k = normals.shape[0]
                robot = np.repeat(np.arange(n, dtype=np.intp), k)
                idx.append(np.stack([2 * robot, 2 * robot + 1, np.full(n * k, dummies[0]),
                                     np.full(n * k, dummies[1])], axis=1))
                c = np.zeros((n * k, 4))
                c[:, :2] = np.tile(normals, (n, 1))
                coef.append(c)
                b.append(np.zeros(n * k) if rhs is None else np.tile(rhs, n))
            norms = np.ones(self.n_rows)
            self._full = SparseRows(n, np.concatenate(idx), np.concatenate(coef), np.concatenate(b), norms,
                                    np.arange(self.n_rows))
            # Rows that are candidates whatever the points: the polygon's.
            self._always = np.zeros(self.n_rows, dtype=bool)
            self._always[P + M:P + M + 8 * n] = True
        return self._full

    def candidate_rows(self, rows: dict) -> SparseRows:
        """The rows that can be active, in sparse form, in the order of the full row space.

        A pair row is implied by the two polygons (so dropped) when
        ``4 |p_i - p_j| R_max <= gain h^3``: its left side is at most
        ``2 |d| (|u_i| + |u_j|) <= 4 |d| R_max``; an obstacle row when
        ``2 |d| R_max <= gain h^3``; a wall row when its right side is at least
        ``R_max``. The feasible set, hence the answer, is unchanged (a 1e-9
        relative margin keeps rows redundant only up to rounding).
        """
        full = self._full_rows()
        n, P, M = self.n, self.n_pairs, self.n * self.m_obs
        margin = 1.0 + 1e-9
        keep = self._always.copy()
        if P:
            # -2 d'(u_i - u_j): coefficients -2d on robot i, +2d on robot j.
            d, bp = rows["d_pair"], rows["b_pair"]
            dist = np.sqrt(rows["dist2_pair"])
            np.multiply(d[:, None, :], _PAIR_SIGNS, out=full.coef[:P].reshape(P, 2, 2))
            full.b[:P] = bp
            np.multiply(dist, 2.0 * math.sqrt(2.0), out=full.norms[:P])
            np.less_equal(bp, dist * (4.0 * self.r_max * margin), out=keep[:P])
        if M:
            d, bo = rows["d_obs"], rows["b_obs"]
            dist = np.sqrt(rows["dist2_obs"])
            np.multiply(d, -2.0, out=full.coef[P:P + M, :2])
            full.b[P:P + M] = bo
            np.multiply(dist, 2.0, out=full.norms[P:P + M])
            np.less_equal(bo, dist * (2.0 * self.r_max * margin), out=keep[P:P + M])
        if self.n_walls:
            # A wall row n'u_i <= b with b >= R_max is implied by the polygon
            # (|n| = 1): robots more than ~0.15 m from a wall margin drop it.
            bw = rows["b_wall"].ravel()
            first = P + M + 8 * n
            full.b[first:] = bw
            np.less_equal(bw, self.r_max * margin, out=keep[first:])
        k = np.flatnonzero(keep)
        return SparseRows(n, full.idx.take(k, axis=0), full.coef.take(k, axis=0), full.b.take(k), full.norms.take(k), k)

    def solve_active_set(self, u_hat: np.ndarray, rows: dict) -> Solution:
        """Exact solve by the dual active-set method, warm started, KKT-verified."""
        R = self.candidate_rows(rows)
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

    # ------------------------------------------------------------- dispatch
    def solve(self, u_hat: np.ndarray, p: np.ndarray, obstacles: np.ndarray | None = None) -> Solution:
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
    products with ``A`` are one gather or one bincount: no dense ``A`` and no
    BLAS matrix-vector product (multithreaded BLAS on small matrices was
    measured 10-50 times slower on a loaded machine).

    The solver works on *padded* flat velocities ``(2 n + 2,)``, the two
    dummies last and always 0 (:meth:`pad`); :meth:`apply` takes an
    ``(n, 2)`` array.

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

    # -------------------------------------------------- padded flat kernels
    def pad(self, u: np.ndarray) -> np.ndarray:
        """``u`` (n, 2) as a padded flat vector (2 n + 2,)."""
        return np.concatenate((u.ravel(), _DUMMIES))

    def active(self, S: np.ndarray) -> _Active:
        """The rows ``S`` (index array), gathered once for repeated products."""
        # take(): several times faster than fancy indexing for row gathers of these sizes.
        return _Active(self.idx.take(S, axis=0), self.coef.take(S, axis=0), self.b.take(S), 2 * self.n + 2)

    def times(self, up: np.ndarray) -> np.ndarray:
        """``A u`` for a padded ``u``."""
        return np.einsum("ij,ij->i", self.coef, up.take(self.idx))

    def apply(self, u: np.ndarray) -> np.ndarray:
        """``A u`` for ``u`` (n, 2)."""
        return self.times(self.pad(u))

    def gram_col(self, S, p: int) -> np.ndarray:
        """``A_S a_p`` (k,)."""
        idx, coef = self.idx[S], self.coef[S]
        same = idx[:, :, None] == self.idx[p][None, None, :]
        return np.einsum("rab,ra,b->r", same, coef, self.coef[p])

    def row(self, p: int) -> np.ndarray:
        """Row ``p`` of ``A`` as a padded flat vector (2 n + 2,); the dummies stay 0."""
        g = np.zeros(2 * self.n + 2)
        np.add.at(g, self.idx[p], self.coef[p])
        g[-2:] = 0.0
        return g


_DUMMIES = np.zeros(2)  # the two padding entries of a flat velocity (always 0)
_ROWS = np.arange(256, dtype=np.intp)[:, None]


def _row_numbers(k: int) -> np.ndarray:
    """``arange(k)[:, None]`` (a cached view for the usual sizes)."""
    global _ROWS
    if k > _ROWS.shape[0]:
        _ROWS = np.arange(2 * k, dtype=np.intp)[:, None]
    return _ROWS[:k]


class _Active:
    """A subset of rows gathered once: ``A_S u``, ``A_S' lam`` and ``A_S A_S'`` without re-indexing."""

    __slots__ = ("idx", "coef", "b", "width")

    def __init__(self, idx: np.ndarray, coef: np.ndarray, b: np.ndarray, width: int) -> None:
        self.idx, self.coef, self.b, self.width = idx, coef, b, width

    def times(self, up: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", self.coef, up.take(self.idx))

    def times_t(self, lam: np.ndarray) -> np.ndarray:
        """``A_S' lam`` padded (the dummies' coefficients are 0, so they stay 0)."""
        return np.bincount(self.idx.ravel(), (self.coef * lam[:, None]).ravel(), self.width)

    def gram_lower(self) -> np.ndarray:
        """Lower triangle of ``A_S A_S'`` (Fortran order; the upper part is not referenced).

        ``A_S`` is scattered densely, its rows in C order, which is ``A_S'``
        in Fortran order: one ``dsyrk`` (single-threaded at these sizes)
        without a copy. Measured 5 us for 33 rows of 24 robots against 18 us
        for ``einsum``.
        """
        k = self.idx.shape[0]
        dense = np.zeros((k, self.width))
        dense[_row_numbers(k), self.idx] = self.coef  # the slots of a row are distinct
        return _lapack.dsyrk(1.0, dense.T, trans=1, lower=1)


# Acceptance tolerances of an answer (KKT check), in the units of the rows
# (m^2/s for the pair rows) and of the multipliers.
PRIMAL_TOL = 1e-10
DUAL_TOL = 1e-10


class _Lapack:
    """LAPACK/BLAS kernels from ``scipy.linalg`` (~1 s to import cold), loaded on first use."""

    def __init__(self) -> None:
        self.loaded = False

    def load(self) -> None:
        from scipy.linalg.blas import dsyrk
        from scipy.linalg.lapack import dpotrf, dpotrs, dtrtrs

        self.dsyrk, self.dpotrf, self.dpotrs, self.dtrtrs = dsyrk, dpotrf, dpotrs, dtrtrs
        self.loaded = True

    def __getattr__(self, name: str):
        # Only reached before load(): the kernels are plain attributes afterwards.
        if name in ("dsyrk", "dpotrf", "dpotrs", "dtrtrs"):
            self.load()
            return getattr(self, name)
        raise AttributeError(name)


_lapack = _Lapack()


def load_lapack() -> None:
    """Import the LAPACK kernels now rather than in the first solve.

    Called by the certificate factories, so a script pays the import when it
    builds its certificate, not inside its first control step.
    """
    if not _lapack.loaded:
        _lapack.load()


def _tri(L: np.ndarray, v: np.ndarray, trans: int = 0) -> np.ndarray:
    """Solve ``L x = v`` (``trans=0``) or ``L' x = v`` (``trans=1``), ``L`` lower triangular.

    LAPACK ``dtrtrs`` directly: ~2 us for 44 rows where ``numpy.linalg.solve``
    takes ~21 us (measured here).
    """
    x, info = _lapack.dtrtrs(L, v, lower=1, trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError("singular triangular factor")
    return x


def _cho_solve(L: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Solve ``L L' x = v`` with the lower Cholesky factor ``L`` (one ``dpotrs``)."""
    x, info = _lapack.dpotrs(L, v, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError("bad Cholesky factor")
    return x


def _factor(act: _Active) -> np.ndarray | None:
    """Lower Cholesky factor of ``A_S A_S'``, or None when the rows are (nearly) dependent."""
    if act.idx.shape[0] == 0:
        return np.zeros((0, 0))
    L, info = _lapack.dpotrf(act.gram_lower(), lower=1, clean=1, overwrite_a=1)
    if info != 0:
        return None
    diag = L.diagonal()
    if diag.min() < 1e-7 * max(1.0, diag.max()):
        return None
    return L


def _unique(rows, m: int) -> np.ndarray:
    """``rows`` (indices below ``m``) as an index array, first occurrences kept in order."""
    S = np.asarray(rows, dtype=np.intp).ravel()
    if len(S) > 1:
        seen = np.zeros(m, dtype=bool)
        seen[S] = True
        if np.count_nonzero(seen) < len(S):  # rare: only a caller's own list can repeat rows
            _, first = np.unique(S, return_index=True)
            S = S[np.sort(first)]
    return S


# Rounds of the warm start before Goldfarb-Idnani takes over (each round: one factorization).
_WARM_ROUNDS = 3


def _warm_start(R: SparseRows, up_hat: np.ndarray, S: np.ndarray, tol: np.ndarray):
    """A valid Goldfarb-Idnani start near the answer, from a guess ``S`` of the active rows.

    An active set whose equality optimum has ``lam >= 0`` is the optimum of
    the QP over those rows, a valid starting point. From the previous step's
    active set, a few rounds of "keep the rows with lam >= 0, add every
    violated row" usually land on the answer in one or two factorizations
    instead of one Goldfarb-Idnani step per changed row.

    A row counts as violated when its slack ``A u - b`` exceeds ``tol``
    (``inf`` for rows that must never be added).

    Returns ``(S, L, lam, up, s, done)``: rows, factor, multipliers, padded
    velocities, every row's slack (``S`` empty when no start was found; then
    ``up`` is ``up_hat``) and whether no row is violated (the answer).
    """
    b = R.b
    act = R.active(S)
    L = _factor(act) if len(S) else None
    rounds = 0
    while L is not None and len(S):
        lam = _cho_solve(L, 2.0 * (act.times(up_hat) - act.b))
        if lam.min() < 0.0:
            # Drop every row with a negative multiplier at once (fewer
            # refactorings than one at a time).
            S = S[lam >= 0.0]
            act = R.active(S)
            L = _factor(act)
            continue
        up = up_hat - 0.5 * act.times_t(lam)
        s = R.times(up) - b
        rounds += 1
        viol = np.flatnonzero(s > tol)
        if rounds > _WARM_ROUNDS or len(viol) == 0:
            return S, L, lam, up, s, len(viol) == 0
        S_try = np.concatenate([S, viol[~np.isin(viol, S)]])
        act_try = R.active(S_try)
        L_try = _factor(act_try)
        if L_try is None:
            return S, L, lam, up, s, False  # keep the valid start S; Goldfarb-Idnani adds the rest
        # The next round drops the rows of S_try whose multipliers come out negative.
        S, act, L = S_try, act_try, L_try
    s = R.times(up_hat) - b
    return np.zeros(0, dtype=np.intp), np.zeros((0, 0)), np.zeros(0), up_hat.copy(), s, not np.any(s > tol)


def dual_active_set(R: SparseRows, u_hat: np.ndarray, start, max_iter: int | None = None, *,
                    start_unique: bool = False):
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
    start : sequence of int
        Rows to try as the initial active set (warm start); any list is
        valid: rows are dropped until the multipliers are non-negative.
    max_iter : int, optional
        Cap on added/dropped rows (default ``4 m + 20``).
    start_unique : bool
        ``start`` is an index array without repeats (the caller knows; skips
        the check).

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
    tol = PRIMAL_TOL * (1.0 + np.abs(b))
    inv_norms = tol_add = None
    if norms.min() <= 0.0:
        # A zero row (two coincident points) is 0 <= b: infeasible when b < 0,
        # and never worth adding otherwise.
        zero_rows = norms <= 0.0
        if np.any(zero_rows & (b < 0.0)):
            return None
        inv_norms = np.where(zero_rows, 0.0, 1.0 / np.where(zero_rows, 1.0, norms))
        tol_add = np.where(zero_rows, np.inf, tol)
    up_hat = R.pad(u_hat)
    S = start if start_unique else _unique(start, m)
    S, L, lam, up, s, done = _warm_start(R, up_hat, S, tol if tol_add is None else tol_add)
    if done:
        # The warm start's answer: lam >= 0 and no row violated, checked there.
        return up[:-2].reshape(R.n, 2), S

    # Goldfarb-Idnani from there: add the most violated row (scaled by its
    # norm), moving in the null space of the active rows.
    if inv_norms is None:
        inv_norms = 1.0 / norms
    viol = (s - tol) * inv_norms
    p = int(np.argmax(viol))
    S = S.tolist()
    it = 0
    while viol[p] > 0.0:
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
                z = -0.5 * R.active(np.asarray(S + [p], dtype=np.intp)).times_t(np.append(delta, 1.0))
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
            up = up + t * z
            s = s + t * R.times(z)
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
            L = _factor(R.active(np.asarray(S, dtype=np.intp)))
            if L is None:
                return None
        viol = (s - tol) * inv_norms
        p = int(np.argmax(viol))
    return _certified(R, up_hat, np.asarray(S, dtype=np.intp), L, tol)


def _certified(R, up_hat, S, L, tol):
    """Re-solve on the active rows ``S`` with their factor ``L``, then the KKT check.

    The re-solve removes the drift of the incremental updates; stationarity
    holds by construction and complementarity on ``S`` by the solve, so what
    is left to check is the sign of the multipliers and primal feasibility.
    """
    if len(S):
        act = R.active(S)
        lam = _cho_solve(L, 2.0 * (act.times(up_hat) - act.b))
        up = up_hat - 0.5 * act.times_t(lam)
    else:
        up, lam = up_hat.copy(), np.zeros(0)
    s = R.times(up) - R.b
    if len(lam) and lam.min() < -DUAL_TOL:
        return None
    if np.any(s > tol):
        return None
    return up[:-2].reshape(R.n, 2), S
