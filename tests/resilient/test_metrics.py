"""Metrics: phi, consensus, detection delays, false alarms, Wilson."""

import numpy as np
import pytest

from resilient import attacks as at
from resilient import metrics as mt


def test_phi_and_consensus():
    x = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]])
    np.testing.assert_allclose(mt.phi(x, x), np.linalg.norm(x - x.mean(0), axis=1))
    np.testing.assert_allclose(mt.pairwise_max(x), np.hypot(0.3, 0.3))
    T = 100
    hist = np.linspace(1.0, 0.0, T)[:, None, None] * np.array([[0.0, 0.0], [1.0, 0.0]])
    t = mt.time_to_consensus(hist, 0.1, tol=0.4, hold_s=1.0)
    assert t == pytest.approx(0.1 * np.argmax(np.linspace(1.0, 0.0, T) <= 0.4))
    assert not mt.consensus_reached(hist[:62], 0.1, hold_s=1.0)


def test_detection_delays_and_wrong_type():
    plan = at.AttackPlan.stack([at.AttackSchedule((at.Deception((0,), 1.0), at.DoS((1,), 1.0))).compile(3, 0.1)] * 2)
    f = np.zeros((50, 2, 3), np.int8)
    f[15:, 0, 0] = 1
    f[12:, 0, 1] = 1  # DoS robot flagged as deception: wrong type
    f[20:, 1, 1] = 2
    f[5:8, 1, 2] = 1  # false alarm on a clean robot
    d = mt.detection_delays(f, plan)
    np.testing.assert_allclose(d.delay_s[0, 0], 0.5)
    assert d.wrong_type[0, 1] and not d.wrong_type[1, 1] and not d.detected[1, 0]
    np.testing.assert_array_equal(d.detected[:, 2], False)
    fa = mt.false_alarms_per_robot_minute(f, plan, dt=0.1)
    assert fa == pytest.approx(1 / (2 * 50 * 0.1 / 60))


def test_wilson_interval_known_values():
    lo, hi = mt.wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    lo, hi = mt.wilson_interval(0, 10)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(0.2775, abs=1e-4)
    with pytest.raises(ValueError, match="successes"):
        mt.wilson_interval(11, 10)


def test_errors_name_the_argument():
    with pytest.raises(ValueError, match="x_hat"):
        mt.phi(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="criterion"):
        mt.consensus_error(np.zeros((3, 2)), "mean")


def test_wilson_interval_is_exact_at_the_ends():
    """No success gives a lower bound of exactly 0, all successes an upper bound of exactly 1."""
    from resilient.metrics import wilson_interval

    low, high = wilson_interval(np.array([0, 20]), np.array([20, 20]))
    assert low[0] == 0.0 and high[1] == 1.0
    assert 0.0 < high[0] < 0.2 and 0.8 < low[1] < 1.0
