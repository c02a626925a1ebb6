"""Tests of rps.utilities.barrier_certificates (exact mode): exactness, rows, edge cases, errors, V1 names.

The reference below states the testbed's QP independently, row by row with
Python loops straight from the formulas of ``shared/robotarium-api.md`` (no
code shared with ``rps.utilities._qp``), keeps every row (no dropping) and
solves it exactly with quadprog (Goldfarb-Idnani in C); optimality of our
answers is also checked from the KKT conditions directly (scipy NNLS).
"""

from __future__ import annotations

import inspect
import math
import warnings

import numpy as np
import pytest
import quadprog
import rps.compat as compat
from rps.errors import ArgumentError, BarrierCertificateWarning, LegacyNameWarning
from rps.utilities import _qp
from rps.utilities import barrier_certificates as bc
from rps.utilities._qp import fallback, problem
from rps.utilities.barrier_certificates import (
    create_si_barrier_certificate,
    create_si_barrier_certificate_with_boundary,
    create_uni_barrier_certificate,
    create_uni_barrier_certificate_with_boundary,
)

ARENA = (-1.6, 1.6, -1.0, 1.0)
SI_ARENA = (-1.7, 1.7, -1.1, 1.1)
COS8 = math.cos(math.pi / 8)


# ---------------------------------------------------------------- reference
def reference_rows(p, safety_radius, gain, limit, first_row_full, boundary=None):
    """Dense ``A (m, 2N)``, ``b (m,)`` of the certificate at SI points ``p`` (2, N)."""
    n = p.shape[1]
    A, b = [], []
    for i in range(n):
        for j in range(i + 1, n):
            d = p[:, i] - p[:, j]
            row = np.zeros(2 * n)
            row[2 * i : 2 * i + 2] = -2 * d
            row[2 * j : 2 * j + 2] = 2 * d
            A.append(row)
            b.append(gain * (d @ d - safety_radius**2) ** 3)
    for i in range(n):
        for k in range(8):
            row = np.zeros(2 * n)
            row[2 * i] = math.cos(k * math.pi / 4)
            row[2 * i + 1] = math.sin(k * math.pi / 4)
            A.append(row)
            full = first_row_full and k == 0
            b.append(limit if full else limit * math.cos(math.pi / 8))
    if boundary is not None:
        x_min, x_max, y_min, y_max = boundary
        half = safety_radius / 2
        for i in range(n):
            x, y = p[0, i], p[1, i]
            for normal, rhs in (
                ((0, 1), y_max - half - y),
                ((0, -1), y - y_min - half),
                ((1, 0), x_max - half - x),
                ((-1, 0), x - x_min - half),
            ):
                row = np.zeros(2 * n)
                row[2 * i : 2 * i + 2] = normal
                A.append(row)
                b.append(0.4 * gain * rhs**3)
    return np.array(A).reshape(-1, 2 * n), np.array(b)


def reference_solve(u_hat, A, b):
    """Exact ``argmin ||u - u_hat||^2 s.t. A u <= b`` (u_hat (2, N)) by quadprog; (2, N)."""
    n = u_hat.shape[1]
    v = u_hat.T.ravel()
    sol = quadprog.solve_qp(2 * np.eye(2 * n), 2 * v, -A.T, -b, 0)[0]
    return sol.reshape(n, 2).T


def max_violation(u, A, b):
    """Largest ``(A u - b)_k`` for ``u`` (2, N)."""
    return float(np.max(A @ u.T.ravel() - b))


def kkt_residual(u, u_hat, A, b, active_tol=1e-7):
    """Stationarity residual of ``u`` with the best non-negative multipliers on its active rows.

    ``min_{lam >= 0} ||2 (u - u_hat) + A_S' lam||`` by non-negative least
    squares (scipy), ``S`` the rows within ``active_tol`` of equality.
    """
    from scipy.optimize import nnls

    v, vh = u.T.ravel(), u_hat.T.ravel()
    S = np.flatnonzero(A @ v - b > -active_tol)
    g = -2 * (v - vh)
    if len(S) == 0:
        return float(np.linalg.norm(g))
    _, res = nnls(A[S].T, g)
    return float(res)


def active_configuration(rng, n, safety_radius, boundary, limit=0.2, spacing=None):
    """Poses (3, N) and nominal SI velocities (2, N) that make many rows active.

    Robots are placed at realistic spacings (consensus-like clusters), a third
    of them in pairs just outside the safety radius heading toward each other,
    some at the walls heading out, all nominal speeds at the limit.
    """
    x_min, x_max, y_min, y_max = boundary
    half = safety_radius / 2
    spacing = spacing if spacing is not None else safety_radius * 1.15
    pts = []
    tries = 0
    while len(pts) < n and tries < 20000:
        tries += 1
        kind = rng.uniform()
        if kind < 0.25:
            # near a wall, inside the margin
            side = rng.integers(4)
            q = np.array([rng.uniform(x_min + half, x_max - half), rng.uniform(y_min + half, y_max - half)])
            gap = rng.uniform(0.0, 0.05)
            if side == 0:
                q[1] = y_max - half - gap
            elif side == 1:
                q[1] = y_min + half + gap
            elif side == 2:
                q[0] = x_max - half - gap
            else:
                q[0] = x_min + half + gap
        else:
            c = rng.normal(0, 0.35, 2)
            q = np.clip(c, [x_min + half, y_min + half], [x_max - half, y_max - half])
        if all(np.linalg.norm(q - o) >= spacing for o in pts):
            pts.append(q)
    if len(pts) < n:
        raise RuntimeError("could not place robots")
    p = np.array(pts).T
    centre = p.mean(axis=1, keepdims=True)
    toward = centre - p
    # Half toward the centre, the rest toward the nearest neighbour or out of the arena.
    u = np.where(rng.uniform(size=n) < 0.5, toward, rng.normal(size=(2, n)))
    for i in range(n):
        dist = np.linalg.norm(p - p[:, [i]], axis=0)
        dist[i] = np.inf
        j = int(np.argmin(dist))
        if rng.uniform() < 0.4:
            u[:, i] = p[:, j] - p[:, i]
        if rng.uniform() < 0.2:
            u[:, i] = p[:, i]  # outward from the origin: toward the walls
    u = limit * u / np.maximum(np.linalg.norm(u, axis=0), 1e-12)
    theta = rng.uniform(-np.pi, np.pi, n)
    return p, theta, u


def _uni_poses(p, theta, d):
    """Poses whose SI points (``d`` ahead) are ``p``."""
    return np.vstack([p - d * np.vstack([np.cos(theta), np.sin(theta)]), theta])


def _si_to_uni(dxi, theta, d):
    c, s = np.cos(theta), np.sin(theta)
    return np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / d])


def _uni_to_si(dxu, theta, d):
    c, s = np.cos(theta), np.sin(theta)
    return np.vstack([c * dxu[0] - d * s * dxu[1], s * dxu[0] + d * c * dxu[1]])


# --------------------------------------------------------------- optimality
VARIANTS = {
    # name: (factory kwargs, effective SI radius, gain, limit, first_row_full, boundary, unicycle d)
    "si": (create_si_barrier_certificate, {}, 0.15, 100.0, 0.2, True, None, None),
    "si_boundary": (create_si_barrier_certificate_with_boundary, {}, 0.15, 100.0, 0.2, False, SI_ARENA, None),
    "uni": (create_uni_barrier_certificate, {}, 0.15 + 0.1, 100.0, 0.2, True, None, 0.05),
    "uni_boundary": (create_uni_barrier_certificate_with_boundary, {}, 0.12 + 0.06, 150.0, 0.2, False, ARENA, 0.03),
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("n", [2, 3, 8, 17, 25])
def test_matches_exact_solution(variant, n):
    factory, kwargs, radius, gain, limit, first_full, boundary, d = VARIANTS[variant]
    f = factory(**kwargs)
    rng = np.random.default_rng(1000 + n + 37 * sorted(VARIANTS).index(variant))
    worst_err = worst_viol = worst_kkt = 0.0
    changed = 0
    for _ in range(6):
        p, theta, dxi = active_configuration(rng, n, radius, boundary or ARENA)
        A, b = reference_rows(p, radius, gain, limit, first_full, boundary)
        exact = reference_solve(dxi, A, b)
        if d is None:
            out = f(dxi, np.vstack([p, theta]))
            ours_si = out
        else:
            x = _uni_poses(p, theta, d)
            dxu = _si_to_uni(dxi, theta, d)
            out = f(dxu, x)
            ours_si = _uni_to_si(out, theta, d)
            # The unicycle answer is the exact SI answer mapped back.
            np.testing.assert_allclose(out, _si_to_uni(exact, theta, d), atol=1e-6 / d, rtol=0)
        assert out.shape == (2, n) and out.dtype == np.float64
        worst_err = max(worst_err, float(np.max(np.abs(ours_si - exact))))
        worst_viol = max(worst_viol, max_violation(ours_si, A, b))
        worst_kkt = max(worst_kkt, kkt_residual(ours_si, dxi, A, b))
        changed += int(np.max(np.abs(exact - dxi)) > 1e-3)
    assert worst_err <= 1e-6
    assert worst_viol <= 1e-8
    assert worst_kkt <= 1e-7
    assert changed >= 3, "configurations should make constraints active"


def test_obstacles_are_agents_with_zero_nominal_velocity():
    """As the official: obstacles join the QP as agents (pair, wall and speed rows) whose velocities are solved."""
    f = create_uni_barrier_certificate_with_boundary()
    d, radius = 0.03, 0.18
    rng = np.random.default_rng(7)
    moved = 0
    for _ in range(5):
        p, theta, dxi = active_configuration(rng, 10, radius, ARENA)
        # Obstacles just outside the safety radius of a few robots, in their way.
        k = rng.choice(10, 3, replace=False)
        obstacles = p[:, k] + 1.02 * radius * dxi[:, k] / np.linalg.norm(dxi[:, k], axis=0)
        p_all = np.hstack([p, obstacles])
        A, b = reference_rows(p_all, radius, 150.0, 0.2, False, ARENA)
        exact = reference_solve(np.hstack([dxi, np.zeros((2, 3))]), A, b)
        out = f(_si_to_uni(dxi, theta, d), _uni_poses(p, theta, d), obstacles)
        assert out.shape == (2, 10)
        ours = _uni_to_si(out, theta, d)
        assert np.max(np.abs(ours - exact[:, :10])) <= 1e-6
        assert np.max(np.abs(exact[:, k] - dxi[:, k])) > 1e-3
        moved += int(np.max(np.abs(exact[:, 10:])) > 1e-3)  # the obstacles' own velocities are solved
    assert moved >= 3
    # None and an empty array mean "no obstacles".
    x = _uni_poses(p, theta, d)
    dxu = _si_to_uni(dxi, theta, d)
    np.testing.assert_allclose(f(dxu, x), f(dxu, x, np.empty(0)), atol=1e-12, rtol=0)
    np.testing.assert_allclose(f(dxu, x), f(dxu, x, None), atol=1e-12, rtol=0)


def test_warm_start_does_not_change_answers():
    """A closed-loop sequence solved with and without the warm start gives the same answers."""
    rng = np.random.default_rng(3)
    p, theta, _ = active_configuration(rng, 12, 0.18, ARENA)
    qp_warm = _qp.BarrierQP(_qp.BarrierSpec(0.18, 150.0, 0.2, False, ARENA), 12)
    qp_cold = _qp.BarrierQP(_qp.BarrierSpec(0.18, 150.0, 0.2, False, ARENA), 12)
    qp_cold.warm_start = False
    pts = p.T.copy()
    for _ in range(60):
        toward = pts.mean(axis=0) - pts
        u_hat = 0.2 * toward / np.maximum(np.linalg.norm(toward, axis=1, keepdims=True), 1e-9)
        a = qp_warm.solve(u_hat, pts)
        c = qp_cold.solve(u_hat, pts)
        assert a.method == c.method == "active-set"
        np.testing.assert_allclose(a.u, c.u, atol=1e-12, rtol=0)
        pts = pts + 0.033 * a.u


def test_fallback_solver_is_exact(monkeypatch):
    """When the active-set method gives up, the cvxpy problem (Clarabel), KKT-checked, answers."""
    rng = np.random.default_rng(11)
    p, theta, dxi = active_configuration(rng, 9, 0.15, SI_ARENA)
    monkeypatch.setattr(problem, "dual_active_set", lambda *a, **k: None)
    monkeypatch.setattr(fallback, "dual_active_set", lambda *a, **k: None)
    qp = _qp.BarrierQP(_qp.BarrierSpec(0.15, 100.0, 0.2, False, SI_ARENA), 9)
    sol = qp.solve(dxi.T, p.T)
    # Refinement also uses the (disabled) active-set method: Clarabel's answer passed kkt_check.
    assert sol.method == "clarabel"
    A, b = reference_rows(p, 0.15, 100.0, 0.2, False, SI_ARENA)
    exact = reference_solve(dxi, A, b)
    assert np.max(np.abs(sol.u.T - exact)) <= 1e-6
    monkeypatch.undo()
    # With the refinement available the fallback answer is exact to rounding.
    sol = qp.solve_cvxpy(dxi.T, qp.rows(p.T))
    assert sol.method == "clarabel+kkt"
    assert np.max(np.abs(sol.u.T - exact)) <= 1e-10


def test_cvxpy_problem_is_dpp_with_sparse_parameters():
    qp = _qp.BarrierQP(_qp.BarrierSpec(0.18, 150.0, 0.2, False, ARENA), 6)
    prob, _, params, _ = qp.cvxpy.build()
    assert prob.is_dpp()
    # The pair data enter as (P, 2) differences, never as a dense matrix parameter.
    assert params["d_pair"].shape == (15, 2)
    assert params["b_wall"].shape == (6, 4)
    assert all(par.ndim <= 2 and par.size <= 2 * 15 for par in prob.parameters())


# ------------------------------------------------------------ row dropping
def test_dropped_rows_are_implied_by_the_polygon():
    """Every dropped pair row holds for every velocity pair inside the polygon (its vertices)."""
    rng = np.random.default_rng(5)
    for first_full in (True, False):
        limits = _qp.polygon_limits(0.2, first_full)
        r_max = _qp.polygon_max_speed(limits)
        # Vertices of the polygon: the extreme points of the speed set.
        verts = []
        for a in range(8):
            for c in range(a + 1, 8):
                M = _qp.POLYGON_NORMALS[[a, c]]
                if abs(np.linalg.det(M)) > 1e-9:
                    v = np.linalg.solve(M, limits[[a, c]])
                    if np.all(_qp.POLYGON_NORMALS @ v <= limits + 1e-12):
                        verts.append(v)
        verts = np.array(verts)
        assert r_max == pytest.approx(np.max(np.linalg.norm(verts, axis=1)), abs=1e-15)
        qp = _qp.BarrierQP(_qp.BarrierSpec(0.18, 150.0, 0.2, first_full, None), 30)
        pts = rng.uniform(-1.5, 1.5, (30, 2)) * rng.uniform(0.2, 1.0)
        rows = qp.rows(pts)
        ids = qp.space.candidates(rows).ids
        dropped = np.setdiff1d(np.arange(qp.n_pairs), ids)
        assert len(dropped) > 0
        dd = rows.d_pair[dropped]
        # max over the polygon of -2 d'(u_i - u_j) is attained at vertices.
        lhs = np.max(-2 * dd @ verts.T, axis=1) + np.max(2 * dd @ verts.T, axis=1)
        assert np.all(lhs <= rows.b_pair[dropped] + 1e-12)


def test_first_polygon_row_quirk():
    """SI without boundary: first row magnitude_limit, others limit cos(pi/8); boundary: all cos(pi/8)."""
    x = np.array([[-1.0, 1.0], [0.0, 0.0]])
    far = np.array([[0.0, 0.0], [5.0, 5.0]])  # both straight up, no pair row active
    east = np.array([[5.0, 5.0], [0.0, 0.0]])
    west = -east
    si = create_si_barrier_certificate()
    sib = create_si_barrier_certificate_with_boundary(boundary_points=np.array([-10.0, 10, -10, 10]))
    np.testing.assert_allclose(si(east, x), [[0.2, 0.2], [0, 0]], atol=1e-12)
    np.testing.assert_allclose(si(west, x), [[-0.2 * COS8] * 2, [0, 0]], atol=1e-12)
    np.testing.assert_allclose(si(far, x), [[0, 0], [0.2 * COS8] * 2], atol=1e-12)
    np.testing.assert_allclose(sib(east, x), [[0.2 * COS8] * 2, [0, 0]], atol=1e-12)


def test_wall_rows_stop_a_robot_at_the_wall():
    f = create_si_barrier_certificate_with_boundary()
    x = np.array([[0.0, -1.0], [1.1 - 0.075 - 0.05, 0.0]])  # robot 0 0.05 m from the upper margin
    out = f(np.array([[0.0, 0.0], [0.2, 0.0]]), x)
    np.testing.assert_allclose(out[1, 0], 0.4 * 100.0 * 0.05**3, rtol=1e-12)
    # Beyond the margin the wall pushes back in.
    x[1, 0] = 1.1 - 0.075 + 0.01
    assert f(np.zeros((2, 2)), x)[1, 0] < 0


# -------------------------------------------------------- shapes and edges
@pytest.mark.parametrize("solver", ["exact", "testbed"])
@pytest.mark.parametrize(
    "factory",
    [create_si_barrier_certificate, create_si_barrier_certificate_with_boundary, create_uni_barrier_certificate,
     create_uni_barrier_certificate_with_boundary],
    ids=["si", "si_boundary", "uni", "uni_boundary"],
)
@pytest.mark.parametrize("n", [0, 1])
def test_fewer_than_two_robots_return_the_input_itself(factory, n, solver):
    """As the official: the very ``dx`` object, walls and obstacles unchecked (a lone robot may leave)."""
    f = factory(solver=solver)
    dx = np.full((2, n), 7.0)
    x = np.zeros((3, n))
    x[1] = 5.0  # outside every wall margin
    assert f(dx, x) is dx
    if factory is create_uni_barrier_certificate_with_boundary:
        assert f(dx, x, np.zeros((2, 2))) is dx


def test_outputs_are_new_float64_arrays_and_inputs_untouched():
    rng = np.random.default_rng(2)
    p, theta, dxi = active_configuration(rng, 6, 0.18, ARENA)
    x = _uni_poses(p, theta, 0.03)
    dxu = _si_to_uni(dxi, theta, 0.03)
    x0, dxu0 = x.copy(), dxu.copy()
    for f, args in (
        (create_uni_barrier_certificate_with_boundary(), (dxu, x)),
        (create_uni_barrier_certificate(), (dxu, x)),
        (create_si_barrier_certificate(), (dxi, x)),
        (create_si_barrier_certificate_with_boundary(), (dxi, x[:2])),
    ):
        out = f(*args)
        assert out.dtype == np.float64 and out.flags.owndata
        assert not any(np.shares_memory(out, a) for a in args)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(dxu, dxu0)
    # Integer arrays are accepted (a widening).
    out = create_si_barrier_certificate()(np.array([[1, -1], [0, 0]]), np.array([[0, 1], [0, 0]]))
    assert out.dtype == np.float64


# --------------------------------------------------------------- failures
def test_infeasible_qp_warns_and_commands_zero():
    f = create_si_barrier_certificate()
    x = np.array([[0.3, 0.3, 1.0], [0.0, 0.0, 0.0]])  # robots 0 and 1 at the same point
    text = "^create_si_barrier_certificate: QP failed. Commanding zero velocities.$"  # the official's
    with pytest.warns(BarrierCertificateWarning, match=text):
        out = f(np.full((2, 3), 0.1), x)
    np.testing.assert_array_equal(out, np.zeros((2, 3)))
    g = create_uni_barrier_certificate_with_boundary()
    x = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    with pytest.warns(BarrierCertificateWarning, match="^create_uni_barrier_certificate_with_boundary: Safety QP"):
        out = g(np.array([[0.1, 0.1], [1.0, 1.0]]), x)
    np.testing.assert_array_equal(out, np.zeros((2, 2)))
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: create_si_barrier_certificate(safety_radius=-0.1), "safety_radius"),
        (lambda: create_si_barrier_certificate(barrier_gain="100"), "barrier_gain"),
        (lambda: create_si_barrier_certificate(magnitude_limit=float("nan")), "magnitude_limit"),
        (lambda: create_uni_barrier_certificate(projection_distance=0), "projection_distance"),
        (lambda: create_uni_barrier_certificate(velocity_magnitude_limit=True), "velocity_magnitude_limit"),
        (lambda: create_si_barrier_certificate_with_boundary(boundary_points=np.array([1.0, -1, -1, 1])),
         "boundary_points"),
        (lambda: create_uni_barrier_certificate_with_boundary(boundary_points=[0, 1, 2]), "boundary_points"),
        (lambda: create_uni_barrier_certificate_with_boundary(boundary_points="arena"), "boundary_points"),
    ],
)
def test_bad_factory_arguments_are_named(call, name):
    with pytest.raises(ArgumentError, match=name):
        call()


def test_bad_call_arguments_are_named():
    si = create_si_barrier_certificate()
    uni = create_uni_barrier_certificate_with_boundary()
    good_x = np.zeros((3, 3))
    good_x[0] = [0.0, 0.5, 1.0]
    with pytest.raises(ArgumentError, match=r"dxi: expected .*\(2, N\)"):
        si(np.zeros((3, 3)), good_x)
    with pytest.raises(ArgumentError, match=r"x: expected shape \(2 or 3, 3\), got \(3, 4\)"):
        si(np.zeros((2, 3)), np.zeros((3, 4)))
    with pytest.raises(ArgumentError, match="dxi"):
        si([[0, 0, 0], [0, 0, 0]], good_x)
    with pytest.raises(ArgumentError, match=r"x: expected shape \(3, 3\)"):
        uni(np.zeros((2, 3)), good_x[:2])
    with pytest.raises(ArgumentError, match="obstacles"):
        uni(np.zeros((2, 3)), good_x, np.zeros((3, 2)))
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with pytest.raises(ArgumentError, match="robot 2"):
        uni(bad, good_x)
    bad_x = good_x.copy()
    bad_x[2, 1] = np.inf
    with pytest.raises(ArgumentError, match="x: .*robot 1"):
        uni(np.zeros((2, 3)), bad_x)
    with pytest.raises(ArgumentError, match="obstacle 0"):
        uni(np.zeros((2, 3)), good_x, np.array([[np.nan], [0.0]]))
    # ArgumentError is an AssertionError, as the testbed's assert checks.
    with pytest.raises(AssertionError):
        si(np.zeros((2, 3)), np.zeros((2, 2)))


# --------------------------------------------------------------- V1 names
V1 = {
    "create_single_integrator_barrier_certificate": (
        create_si_barrier_certificate, {"barrier_gain": 100, "safety_radius": 0.17, "magnitude_limit": 0.2}
    ),
    "create_single_integrator_barrier_certificate_with_boundary": (
        create_si_barrier_certificate_with_boundary,
        {"barrier_gain": 100, "safety_radius": 0.17, "magnitude_limit": 0.2, "boundary_points": np.array(ARENA)},
    ),
    "create_unicycle_barrier_certificate": (
        create_uni_barrier_certificate,
        {"barrier_gain": 100, "safety_radius": 0.12, "projection_distance": 0.05, "velocity_magnitude_limit": 0.2},
    ),
    "create_unicycle_barrier_certificate_with_boundary": (
        create_uni_barrier_certificate_with_boundary,
        {"barrier_gain": 100, "safety_radius": 0.12, "projection_distance": 0.05, "velocity_magnitude_limit": 0.2,
         "boundary_points": np.array(ARENA)},
    ),
}


@pytest.mark.parametrize("name", sorted(V1))
def test_v1_names_warn_once_and_use_v1_defaults(name):
    v1 = getattr(bc, name)
    assert name in bc.__all__
    compat._reset_warnings()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        f = v1()
        v1()
    legacy = [w for w in caught if issubclass(w.category, LegacyNameWarning)]
    assert len(legacy) == 1 and name in str(legacy[0].message)
    v2, defaults = V1[name]
    g = v2(**defaults)
    rng = np.random.default_rng(4)
    p, theta, dxi = active_configuration(rng, 8, 0.22, ARENA)
    x = _uni_poses(p, theta, 0.05)
    dx = _si_to_uni(dxi, theta, 0.05) if "unicycle" in name else dxi
    np.testing.assert_array_equal(f(dx, x), g(dx, x))
    assert np.max(np.abs(f(dx, x) - dx)) > 1e-3


def test_import_star_gives_v2_and_v1_names():
    ns: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec("from rps.utilities.barrier_certificates import *", ns)
    for name in bc.__all__:
        assert name in ns
    for name in [n for n in bc.__all__ if n.startswith("create_")]:
        assert callable(ns[name])
    # The names `import *` of the official module (no __all__) binds too.
    assert ns["np"] is np and ns["math"] is math and ns["warnings"] is warnings
    assert {"matrix", "sparse", "qp", "options", "create_si_to_uni_mapping", "create_uni_to_si_mapping"} <= set(ns)
    sig = inspect.signature(create_uni_barrier_certificate_with_boundary)
    assert {k: v.default for k, v in sig.parameters.items()} == {
        "safety_radius": 0.12, "barrier_gain": 150.0, "projection_distance": 0.03,
        "velocity_magnitude_limit": 0.2, "boundary_points": None, "solver": None,
    }
    assert sig.parameters["solver"].kind is inspect.Parameter.KEYWORD_ONLY


@pytest.mark.parametrize("boundary", [None, ARENA])
def test_fast_path_equals_the_cvxpy_problem(boundary):
    """The active-set answer is the answer of the cached cvxpy problem (all rows, no dropping)."""
    rng = np.random.default_rng(21)
    qp = _qp.BarrierQP(_qp.BarrierSpec(0.18, 150.0, 0.2, boundary is None, boundary), 7)
    for _ in range(3):
        p, _, dxi = active_configuration(rng, 7, 0.18, ARENA)
        rows = qp.rows(p.T)
        fast = qp.solve_active_set(dxi.T, rows)
        raw, status = qp.cvxpy.solve(dxi.T, rows, "CLARABEL")
        assert fast.method == "active-set" and status == "CLARABEL: optimal"
        assert np.max(np.abs(fast.u - raw)) <= 1e-5  # Clarabel's own accuracy
        refined = fallback.refine(qp.space, rows, dxi.T, raw)
        assert np.max(np.abs(fast.u - refined)) <= 1e-10
