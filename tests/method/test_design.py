"""Offline gain synthesis: feasible models, stable error dynamics, infeasible model, stored gains."""

import numpy as np
import pytest

from resilient import design
from resilient.method.gains import FollowerGains, default_follower_gains
from resilient.method.model import LTIModel

DT = 0.033


def _laplacian_1(n_followers, leader_links, rng):
    """Follower block of a random connected graph in which every follower reaches a leader."""
    a = (rng.random((n_followers, n_followers)) < 0.4).astype(float)
    a = np.triu(a, 1)
    a = a + a.T
    deg = a.sum(axis=1) + leader_links
    return np.diag(deg) - a


def _double_integrator():
    A = np.array([[1.0, DT], [0.0, 1.0]])
    B = np.array([[DT * DT / 2], [DT]])
    C = np.array([[1.0, 0.0]])
    return LTIModel(A=A, B=B, C=C, Q=1e-6 * np.eye(2), R=np.array([[1e-2]]), P0=1e-2 * np.eye(2))


@pytest.fixture(scope="module")
def default_gains():
    return design.synthesise_gains(LTIModel.robotarium(DT), DT)


def test_default_model_gains_stable_and_match_stored(default_gains):
    model = LTIModel.robotarium(DT)
    g = default_gains
    Ac, _ = design.continuous_from_discrete(model, DT)
    M = Ac.T @ g.Q + g.Q @ Ac - 2 * model.C.T @ model.C
    assert np.linalg.eigvalsh(M).max() < 0 and np.linalg.eigvalsh(g.Q).min() > 0
    assert design.spectral_radius(model.A + model.B @ g.F) <= np.exp(-2.0 * DT) + 1e-6
    stored = default_follower_gains()
    for name in ("F", "L", "Q"):
        assert np.allclose(getattr(stored, name), getattr(g, name), rtol=1e-5, atol=1e-6), name
    assert stored.c == pytest.approx(g.c, rel=1e-5)
    assert stored.dt == DT and stored.max_degree == g.max_degree


@pytest.mark.parametrize("which", ["default", "double"])
def test_error_dynamics_stable_on_random_graphs(which, default_gains):
    model = LTIModel.robotarium(DT) if which == "default" else _double_integrator()
    g = default_gains if which == "default" else design.synthesise_gains(model, DT, max_degree=7)
    assert design.spectral_radius(model.A + model.B @ g.F) < 1.0
    rng = np.random.default_rng(4)
    for _ in range(20):
        m = int(rng.integers(1, 6))
        links = rng.integers(1, 3, size=m).astype(float)
        L1 = _laplacian_1(m, links, rng)
        assert np.linalg.eigvals(L1).real.min() > 0  # every follower reaches a leader
        rho = design.spectral_radius(design.follower_error_matrix(model, g, L1))
        assert rho < 1.0


def test_double_integrator_lmi_feasible():
    model = _double_integrator()
    g = design.synthesise_gains(model, DT, max_degree=7)
    assert g.F.shape == (1, 2) and g.L.shape == (2, 1)
    Ac, _ = design.continuous_from_discrete(model, DT)
    M = Ac.T @ g.Q + g.Q @ Ac - 2 * model.C.T @ model.C
    assert np.linalg.eigvalsh(M).max() < 0
    assert np.allclose(g.L, -np.linalg.solve(g.Q, model.C.T))


def test_unstabilisable_model_gets_a_clear_error():
    # the second state has no input and does not decay: no F can make A + B F Schur
    model = LTIModel(
        A=np.eye(2), B=np.array([[DT], [0.0]]), C=np.eye(2), Q=1e-4 * np.eye(2), R=1e-2 * np.eye(2), P0=1e-2 * np.eye(2)
    )
    with pytest.raises(ValueError, match="model: .*stabilisable"):
        design.synthesise_gains(model, DT)


def test_bad_arguments():
    with pytest.raises(TypeError, match="model"):
        design.synthesise_gains(object(), DT)
    with pytest.raises(ValueError, match="dt"):
        design.synthesise_gains(LTIModel.robotarium(DT), 0.0)
    with pytest.raises(ValueError, match="Q"):
        FollowerGains(F=-np.eye(2), L=-np.eye(2), c=1.0, Q=-np.eye(2), dt=DT, max_degree=3)
