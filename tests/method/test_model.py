"""LTIModel: defaults, checks, steady-state filter."""

import numpy as np
import pytest

from resilient.method import config_io as config
from resilient.method.model import LTIModel, is_detectable


def test_robotarium_defaults_match_paper():
    m = LTIModel.robotarium()
    np.testing.assert_array_equal(m.A, np.eye(2))
    np.testing.assert_array_equal(m.B, 0.033 * np.eye(2))
    np.testing.assert_array_equal(m.C, np.eye(2))
    np.testing.assert_array_equal(m.Q, 1e-4 * np.eye(2))
    np.testing.assert_array_equal(m.R, 1e-2 * np.eye(2))
    np.testing.assert_array_equal(m.P0, 1e-2 * np.eye(2))
    assert (m.n, m.p, m.m) == (2, 2, 2)


def test_steady_state_solves_dare_and_gain():
    m = LTIModel.robotarium()
    s = m.steady_state()
    A, C, Q, R, P = m.A, m.C, m.Q, m.R, s.P
    rhs = A @ P @ A.T - A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + R) @ C @ P @ A.T + Q
    np.testing.assert_allclose(P, rhs, atol=1e-15)
    np.testing.assert_allclose(s.S, C @ P @ C.T + R)
    np.testing.assert_allclose(s.K, P @ C.T @ np.linalg.inv(s.S))
    np.testing.assert_allclose(s.S @ s.S_inv, np.eye(2), atol=1e-12)
    # scalar closed form for A = C = I: P^2 = Q (P + R)
    q, r = 1e-4, 1e-2
    np.testing.assert_allclose(P[0, 0], (q + np.sqrt(q * q + 4 * q * r)) / 2)


def test_general_model_and_json_roundtrip(tmp_path):
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    m = LTIModel(A=A, B=[[0.0], [0.1]], C=[[1.0, 0.0]], Q=1e-3 * np.eye(2), R=[[0.01]], P0=np.eye(2))
    assert (m.n, m.p, m.m) == (2, 1, 1)
    assert np.all(np.abs(np.linalg.eigvals(m.A - m.A @ m.steady_state().K @ m.C)) < 1)
    config.save_json(m, tmp_path / "m.json")
    assert config.load_json(LTIModel, tmp_path / "m.json") == m
    assert not m.A.flags.writeable


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("A", np.ones((2, 3)), "A"),
        ("B", np.ones((3, 2)), "B"),
        ("Q", -np.eye(2), "Q"),
        ("R", np.array([[1.0, 0.5], [0.0, 1.0]]), "R"),
        ("P0", np.zeros((2, 2)), "P0"),
        ("C", [[np.nan, 0.0], [0.0, 1.0]], "C"),
    ],
)
def test_bad_matrices_are_named(field, value, match):
    kw = dict(A=np.eye(2), B=np.eye(2), C=np.eye(2), Q=np.eye(2), R=np.eye(2), P0=np.eye(2))
    kw[field] = value
    with pytest.raises(ValueError, match=match):
        LTIModel(**kw)


def test_undetectable_pair_refused():
    A = np.diag([1.0, 1.2])
    C = np.array([[1.0, 0.0]])
    assert not is_detectable(A, C)
    assert is_detectable(np.diag([1.0, 0.5]), C)
    with pytest.raises(ValueError, match="detectable"):
        LTIModel(A=A, B=np.eye(2), C=C, Q=np.eye(2), R=np.eye(1), P0=np.eye(2))


def test_robotarium_checks_dt():
    with pytest.raises(ValueError, match="dt"):
        LTIModel.robotarium(dt=0.0)
    with pytest.raises(TypeError, match="dt"):
        LTIModel.robotarium(dt="0.033")
