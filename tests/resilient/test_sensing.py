"""Sensor and physical layers."""

import numpy as np
import pytest

from resilient import sensing
from resilient.model import LTIModel
from resilient.streams import Streams


def test_measurement_noise_statistics_and_batch_invariance():
    m = LTIModel.robotarium()
    x = np.zeros((4, 2))
    s = Streams(np.random.default_rng(3))
    y = np.stack([sensing.measure(x, m, s) for _ in range(4000)])
    np.testing.assert_allclose(y.reshape(-1, 2).var(axis=0), 1e-2, rtol=0.05)
    assert abs(y.mean()) < 0.005
    # the same run inside a batch gives the same numbers
    rngs = [np.random.default_rng(3), np.random.default_rng(9)]
    sb = Streams(rngs)
    yb = np.stack([sensing.measure(np.zeros((2, 4, 2)), m, sb) for _ in range(20)])
    np.testing.assert_array_equal(yb[:, 0], y[:20])


def test_bearings_and_power_follow_the_channel():
    x = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.4]])
    ch = sensing.ChannelConfig(doa_sigma_rad=0.0, shadowing_db=0.0)
    pm = sensing.physical_measurements(x, Streams(np.random.default_rng(0)), ch)
    np.testing.assert_allclose(pm.bearings[0, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(pm.bearings[1, 0], np.pi)
    np.testing.assert_allclose(pm.bearings[0, 2], np.pi / 2)
    np.testing.assert_allclose(pm.bearings, sensing.true_bearings(x), atol=1e-15)
    rss = -20.0 - 30.0 * np.log10(50 * 0.5)
    np.testing.assert_allclose(pm.power[0, 1], 1e-3 * 10 ** (rss / 10))
    assert np.all(np.diag(pm.power) == 0) and np.all(np.diag(pm.bearings) == 0)


def test_doa_noise_level_and_wrapping():
    x = np.array([[0.0, 0.0], [-0.5, 1e-9]])  # bearing near +pi: noise must wrap
    s = Streams(np.random.default_rng(1))
    b = np.array([sensing.bearings(x, s)[0, 1] for _ in range(3000)])
    assert np.all((b > -np.pi) & (b <= np.pi))
    err = sensing.wrap_angle(b - np.pi)
    np.testing.assert_allclose(err.std(), 0.1, rtol=0.06)


def test_errors_name_the_argument():
    s = Streams(np.random.default_rng(0))
    with pytest.raises(ValueError, match="x_true"):
        sensing.bearings(np.zeros((3, 3)), s)
    with pytest.raises(ValueError, match="x"):
        sensing.measure(np.zeros((2, 3, 2)), LTIModel.robotarium(), s)  # batch array, single streams
    with pytest.raises(TypeError, match="streams"):
        sensing.measure(np.zeros((3, 2)), LTIModel.robotarium(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="doa_sigma_rad"):
        sensing.ChannelConfig(doa_sigma_rad=-1.0)


def test_range_from_power_inverts_the_path_loss_model():
    x = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.7], [0.005, 0.0]])
    d = np.hypot(*(x[None] - x[:, None]).transpose(2, 0, 1))
    ch0 = sensing.ChannelConfig(shadowing_db=0.0)
    rho = sensing.range_from_power(sensing.received_power(x, Streams(np.random.default_rng(0)), ch0), ch0)
    # exact without shadowing, down to the model's floor 1/s = 0.02 m; 0 on the diagonal (no measurement)
    np.testing.assert_allclose(rho, np.where(np.eye(4, dtype=bool), 0.0, np.maximum(d, 0.02)), rtol=1e-12)
    # with shadowing: unbiased in log range with standard deviation log_range_sigma (0.307 for the SPEC channel)
    ch = sensing.ChannelConfig()
    s = Streams(np.random.default_rng(5))
    lr = np.array([np.log(sensing.range_from_power(sensing.received_power(x, s, ch), ch)[0, 1]) for _ in range(3000)])
    assert ch.log_range_sigma == pytest.approx(4.0 * np.log(10) / 30.0)
    assert abs(lr.mean() - np.log(0.3)) < 0.02
    np.testing.assert_allclose(lr.std(), ch.log_range_sigma, rtol=0.05)
    with pytest.raises(ValueError, match="power"):
        sensing.range_from_power(np.zeros((3, 2)))
