"""Kalman bank (filterpy) against its batched twin; residual statistics."""

import numpy as np
import pytest

from resilient.method import sensing
from resilient.method.attacks import layer as attack_layer
from resilient.method.attacks.schedule import AttackSchedule, Deception, DoS
from resilient.method.estimation import KalmanBank, kalman_step
from resilient.method.model import LTIModel
from resilient.method.streams import Streams


def test_bank_and_batched_twin_agree_on_the_same_noise():
    m = LTIModel.robotarium()
    st = m.steady_state()
    rng = np.random.default_rng(1)
    N = 6
    x = rng.uniform(-1, 1, (N, 2))
    bank = KalmanBank(m, x)
    xp = x.copy()
    s = Streams(np.random.default_rng(2))
    plan = AttackSchedule((Deception((1,), 0.5), DoS((3,), 0.3, mu=0.5))).compile(N)
    ast = attack_layer.init_attack_state(plan)
    u = np.zeros((N, 2))
    worst = 0.0
    for k in range(1500):
        y = sensing.measure(x, m, s)
        ya, stale, ast = attack_layer.attack_measurements(plan, k, y, ast, s)
        a = bank.step(ya, u, stale)
        b = kalman_step(st, m, xp, u, ya, stale)
        xp = b.x_post
        worst = max(worst, *(float(np.abs(p - q).max()) for p, q in zip(a, b, strict=False)))
        u = 0.5 * (x.mean(0) - x)
        x = x + u @ m.B.T
    assert worst <= 1e-12
    np.testing.assert_allclose(bank.x_post, xp, atol=1e-12)
    # the gain stayed the steady one, block by block
    np.testing.assert_allclose(bank.filter.K, np.kron(np.eye(bank.n_robots), st.K), atol=1e-12)


def test_residual_is_white_with_covariance_S():
    m = LTIModel.robotarium()
    st = m.steady_state()
    s = Streams([np.random.default_rng(i) for i in range(50)])
    x = np.zeros((50, 4, 2))
    xp = x.copy()
    rs = []
    w_rng = np.random.default_rng(7)
    for _ in range(400):
        x = x + w_rng.normal(0.0, 1e-2, x.shape)  # process noise w ~ N(0, Q), Q = 1e-4 I
        y = sensing.measure(x, m, s)
        inn = kalman_step(st, m, xp, np.zeros_like(x), y)
        xp = inn.x_post
        rs.append(inn.r)
    r = np.array(rs[50:]).reshape(-1, 2)
    np.testing.assert_allclose(np.cov(r.T), st.S, rtol=0.05, atol=2e-4)
    z = np.einsum("ki,ij,kj->k", r, st.S_inv, r)
    assert abs(z.mean() - 2.0) < 0.05


def test_constant_bias_is_absorbed_in_about_ten_steps():
    m = LTIModel.robotarium()
    st = m.steady_state()
    xp = np.zeros((1, 2))
    r = []
    for _ in range(40):
        inn = kalman_step(st, m, xp, np.zeros((1, 2)), np.array([[0.3, 0.0]]))
        xp = inn.x_post
        r.append(inn.r[0, 0])
    r = np.array(r)
    np.testing.assert_allclose(r, 0.3 * (1 - st.K[0, 0]) ** np.arange(40), rtol=1e-12)
    assert r[11] < 0.3 * np.exp(-1) < r[9]  # time constant 1/K = 10.5 steps


def test_stale_sample_skips_the_update():
    m = LTIModel.robotarium()
    inn = kalman_step(
        m.steady_state(), m, np.zeros((2, 2)), np.ones((2, 2)), np.full((2, 2), 5.0), np.array([True, False])
    )
    np.testing.assert_array_equal(inn.x_post[0], inn.x_prior[0])
    assert np.all(inn.x_post[1] != inn.x_prior[1])


def test_errors_name_the_argument():
    m = LTIModel.robotarium()
    st = m.steady_state()
    with pytest.raises(ValueError, match="u_prev"):
        kalman_step(st, m, np.zeros((3, 2)), np.zeros((2, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="y"):
        kalman_step(st, m, np.zeros((3, 2)), np.zeros((3, 2)), np.full((3, 2), np.nan))
    with pytest.raises(TypeError, match="steady"):
        kalman_step(None, m, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="x0"):
        KalmanBank(m, np.zeros((3, 3)))
    bank = KalmanBank(m, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="stale"):
        bank.step(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(3))


def test_bank_loads_filterpys_kalman_filter_alone():
    # The bank's filter is filterpy's KalmanFilter, from its own file, without importing scipy.stats;
    # a later `import filterpy` is the real package.
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from resilient.method.estimation import KalmanBank\n"
        "from resilient.method.model import LTIModel\n"
        "b = KalmanBank(LTIModel.robotarium(), np.zeros((3, 2)))\n"
        "assert 'scipy.stats' not in sys.modules and 'filterpy' not in sys.modules, sorted(sys.modules)\n"
        "import filterpy.kalman\n"
        "ours, real = type(b.filter).update_steadystate, filterpy.kalman.KalmanFilter.update_steadystate\n"
        "assert ours.__code__.co_filename == real.__code__.co_filename\n"
        "assert type(b.filter) is not filterpy.kalman.KalmanFilter\n"
        "assert KalmanBank(LTIModel.robotarium(), np.zeros((3, 2))).filter.__class__ is filterpy.kalman.KalmanFilter\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
