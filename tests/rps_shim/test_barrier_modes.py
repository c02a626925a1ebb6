"""The certificates' ``solver`` argument and ``RPS_CERTIFICATE``, the checked cvxpy fallback, ``_solve_qp``."""

from __future__ import annotations

import numpy as np
import pytest
import rps.utilities.barrier_certificates as bc
from rps.errors import ArgumentError, BarrierCertificateWarning
from rps.utilities import _qp
from rps.utilities._qp import fallback, problem

FACTORIES = [
    bc.create_si_barrier_certificate,
    bc.create_si_barrier_certificate_with_boundary,
    bc.create_uni_barrier_certificate,
    bc.create_uni_barrier_certificate_with_boundary,
]
ARENA = (-1.6, 1.6, -1.0, 1.0)


def _crowd(rng, n=6):
    """Poses (3, n) of robots 0.2-0.3 m apart and unicycle commands that push them together."""
    p = np.stack([np.arange(n) * 0.25 - 0.6, rng.uniform(-0.05, 0.05, n)])
    theta = rng.uniform(-np.pi, np.pi, n)
    dxu = np.vstack([rng.uniform(-0.2, 0.2, n), rng.uniform(-3, 3, n)])
    return np.vstack([p, theta]), dxu


@pytest.mark.parametrize("factory", FACTORIES)
@pytest.mark.parametrize("value", ["Exact", "cvxopt", 1, True, ""])
def test_bad_solver_is_named(factory, value):
    with pytest.raises(ArgumentError, match="^solver: expected 'exact', 'testbed' or None"):
        factory(solver=value)


def test_solver_is_keyword_only():
    with pytest.raises(TypeError):
        bc.create_si_barrier_certificate(0.15, 100.0, 0.2, "testbed")  # type: ignore[call-arg]


def test_environment_variable_chooses_the_solver(monkeypatch):
    rng = np.random.default_rng(1)
    x, dxu = _crowd(rng)
    testbed = bc.create_uni_barrier_certificate_with_boundary(solver="testbed")(dxu, x)
    exact = bc.create_uni_barrier_certificate_with_boundary(solver="exact")(dxu, x)
    assert np.max(np.abs(testbed - exact)) > 1e-6  # the two modes are distinguishable here
    monkeypatch.setenv("RPS_CERTIFICATE", "testbed")
    np.testing.assert_array_equal(bc.create_uni_barrier_certificate_with_boundary()(dxu, x), testbed)
    # An explicit argument wins over the variable.
    np.testing.assert_array_equal(bc.create_uni_barrier_certificate_with_boundary(solver="exact")(dxu, x), exact)
    monkeypatch.setenv("RPS_CERTIFICATE", "")
    np.testing.assert_array_equal(bc.create_uni_barrier_certificate_with_boundary()(dxu, x), exact)
    monkeypatch.setenv("RPS_CERTIFICATE", "fast")
    with pytest.raises(ArgumentError, match="^RPS_CERTIFICATE: expected 'exact' or 'testbed'.*'fast'"):
        bc.create_uni_barrier_certificate()


def test_factories_document_the_solver_argument():
    for factory in FACTORIES:
        assert "RPS_CERTIFICATE" in (factory.__doc__ or "") and "{solver}" not in (factory.__doc__ or "")


# ----------------------------------------------------------- the fallback
def _qp_and_exact(rng, n=9):
    p = np.stack([np.arange(n) * 0.17 - 0.7, rng.uniform(-0.03, 0.03, n)]).T
    u_hat = rng.normal(size=(n, 2)) * 0.2
    qp = _qp.BarrierQP(_qp.BarrierSpec(0.15, 100.0, 0.2, False, ARENA), n)
    exact = qp.solve(u_hat, p)
    assert exact.method == "active-set"
    return qp, p, u_hat, exact.u


def test_kkt_check_accepts_the_optimum_only():
    rng = np.random.default_rng(2)
    qp, p, u_hat, u = _qp_and_exact(rng)
    rows = qp.rows(p)
    assert _qp.kkt_check(qp.space, rows, u_hat, u)
    assert np.max(np.abs(u - u_hat)) > 1e-3  # rows are active
    # Feasible but not optimal: zero velocity satisfies every row here.
    assert not _qp.kkt_check(qp.space, rows, u_hat, np.zeros_like(u))
    # Infeasible: past the speed polygon.
    assert not _qp.kkt_check(qp.space, rows, u_hat, u + 0.5)
    assert not _qp.kkt_check(qp.space, rows, u_hat, np.full_like(u, np.nan))


@pytest.mark.parametrize("status", ["optimal", "optimal_inaccurate"])
def test_unrefined_fallback_answers_are_checked(monkeypatch, status):
    """Issue 12: an answer the refinement cannot certify is kept only if it passes kkt_check."""
    rng = np.random.default_rng(3)
    qp, p, u_hat, u = _qp_and_exact(rng)
    answer = {"u": u + 1e-3}
    monkeypatch.setattr(fallback.CvxpyProblem, "solve", lambda self, *a, **k: (answer["u"], f"CLARABEL: {status}"))
    monkeypatch.setattr(fallback, "refine", lambda *a, **k: None)
    monkeypatch.setattr(problem, "dual_active_set", lambda *a, **k: None)
    qp2 = _qp.BarrierQP(qp.spec, qp.n)
    sol = qp2.solve(u_hat, p)
    assert sol.u is None and sol.method == "failed" and "rejected: KKT check failed" in sol.message
    answer["u"] = u + 1e-9  # within FALLBACK_TOL
    sol = qp2.solve(u_hat, p)
    assert sol.method == "clarabel" and np.array_equal(sol.u, answer["u"])


def test_a_rejected_fallback_answer_commands_zero(monkeypatch):
    rng = np.random.default_rng(4)
    x, dxu = _crowd(rng)
    monkeypatch.setattr(problem, "dual_active_set", lambda *a, **k: None)
    monkeypatch.setattr(fallback, "dual_active_set", lambda *a, **k: None)
    monkeypatch.setattr(fallback.CvxpyProblem, "solve",
                        lambda self, u_hat, *a, **k: (u_hat + 0.05, "CLARABEL: optimal_inaccurate"))
    f = bc.create_uni_barrier_certificate_with_boundary(solver="exact")
    with pytest.warns(BarrierCertificateWarning, match="Safety QP failed. Commanding zero velocities."):
        out = f(dxu, x)
    np.testing.assert_array_equal(out, np.zeros((2, 6)))


# ------------------------------------------------------------ _solve_qp
def test_solve_qp_one_agent_as_an_official_example_calls_it():
    A = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    b = np.full(4, 0.1)
    out = bc._solve_qp(1, np.array([0.3, -0.02]), A, b)
    assert out.shape == (2, 1)
    np.testing.assert_allclose(out[:, 0], [0.1, -0.02], atol=2e-3)  # cvxopt stops at reltol 1e-2


def test_solve_qp_failures_as_the_official():
    A = np.array([[1.0, 0.0], [-1.0, 0.0]])
    assert bc._solve_qp(1, np.zeros(2), A, np.array([-0.1, -0.1])) is None  # infeasible
    assert bc._solve_qp(1, np.zeros(2), A.astype(int), np.ones(2)) is None  # cvxopt rejects integer G
    with pytest.raises(AttributeError):
        bc._solve_qp(1, [0.0, 0.0], A, np.ones(2))  # vhat.reshape outside the solver's try, as the official


@pytest.mark.parametrize("k", [1, 40, 64, 65, 150, 300])
def test_gram_matrix_in_blocks_equals_the_dense_product(k):
    """Above 64 rows the Gram matrix is built in blocks (one-thread BLAS calls); same lower triangle."""
    from rps.utilities._qp.rows import Active

    rng = np.random.default_rng(k)
    width = 102
    idx = np.stack([rng.choice(width, 4, replace=False) for _ in range(k)])
    coef = rng.normal(size=(k, 4))
    act = Active(idx, coef, np.zeros(k), width)
    dense = np.zeros((k, width))
    dense[np.arange(k)[:, None], idx] = coef
    np.testing.assert_allclose(np.tril(act.gram_lower()), np.tril(dense @ dense.T), rtol=0, atol=1e-12)
