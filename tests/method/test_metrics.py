"""Metrics: phi, consensus, detection delays, false alarms, Wilson."""

import numpy as np
import pytest

from resilient.method import metrics as mt
from resilient.method.attacks import plan as attack_plan
from resilient.method.attacks.schedule import AttackSchedule, Deception, DoS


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
    plan = attack_plan.AttackPlan.stack([AttackSchedule((Deception((0,), 1.0), DoS((1,), 1.0))).compile(3, 0.1)] * 2)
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
    # Exposure: robot-steps with no window open (robots 0 and 1 before their onset at step 10, robot 2 always).
    assert fa == pytest.approx(1 / (2 * (10 + 10 + 50) * 0.1 / 60))


def test_tally_definitions_delay_of_right_type_and_alarms_outside_windows():
    """Delay = first flag naming an open attack; a wrong first type counts; raisings outside windows alarm."""
    T, dt = 40, 0.5
    kinds = np.zeros((T, 2), np.int8)
    kinds[10:20, 0] = mt_kind = 2  # robot 0: DoS window, steps 10..19
    f = np.zeros((T, 2), np.int8)
    f[12:14, 0] = 1  # wrong type first
    f[15:18, 0] = 2  # right type: the detection
    f[25:27, 0] = 2  # after the window: a false alarm
    f[3:5, 1] = 1  # clean robot: a false alarm
    f[6:8, 1] = 1  # and another (a new raising)
    out = mt.detection_outcome(f, kinds, dt)
    assert mt_kind == 2 and out.detected[0] and not out.detected[1]
    assert out.delay_s[0] == pytest.approx(5 * dt) and out.first_flag_type[0] == 1 and out.wrong_type[0]
    assert int(out.false_alarms) == 3
    assert float(out.exposure_robot_min) == pytest.approx((T - 10 + T) * dt / 60)
    # Fed step by step with a compaction in between, the tally gives the same outcome.
    tally = mt.DetectionTally((3, 2), dt)
    runs = 3
    for k in range(T):
        tally.update(np.stack([f[k]] * runs), np.stack([kinds[k]] * runs))
        if k == 20:
            tally.take(np.array([0, 2]))
            runs = 2
    again = tally.outcome(np.array([1]))
    assert again.delay_s[0, 0] == out.delay_s[0] and again.false_alarms[0] == out.false_alarms


def test_consensus_counts_the_hold_after_the_last_onset():
    e = np.r_[np.ones(5), np.zeros(10)]  # within tolerance from sample 5
    assert mt.time_to_consensus(e, 1.0, tol=0.4, hold_s=3.0, criterion="centroid") == 5.0
    # The last attack opens at step 12: samples 13 and 14 only: not held for 3.
    assert not mt.consensus_reached(e, 1.0, tol=0.4, hold_s=3.0, criterion="centroid", last_onset_step=12)
    assert mt.consensus_reached(e, 1.0, tol=0.4, hold_s=2.0, criterion="centroid", last_onset_step=12)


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
    from resilient.method.metrics import wilson_interval

    low, high = wilson_interval(np.array([0, 20]), np.array([20, 20]))
    assert low[0] == 0.0 and high[1] == 1.0
    assert 0.0 < high[0] < 0.2 and 0.8 < low[1] < 1.0
