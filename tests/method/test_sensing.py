"""Sensor and physical layers."""

import numpy as np
import pytest

from resilient.method import sensing
from resilient.method.model import LTIModel
from resilient.method.streams import Streams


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


def test_physical_layer_directions_blocks_and_fast_wrap():
    from resilient.method import sensing as sn

    rng = np.random.default_rng(8)
    B, n = 40, 12
    x = rng.uniform(-1.5, 1.5, (B, n, 2))
    x[0, 1] = x[0, 0]  # two robots at the same point: bearing = noise, direction along +x rotated
    pm = sn.physical_measurements(x, Streams([np.random.default_rng(s) for s in range(B)]))
    np.testing.assert_allclose(pm.cos, np.cos(pm.bearings), rtol=0, atol=1e-14)
    np.testing.assert_allclose(pm.sin, np.sin(pm.bearings), rtol=0, atol=1e-14)
    assert (np.abs(pm.bearings) <= np.pi).all()
    # blocks of runs inside the call do not change any number: each run alone gives the same
    for b in (0, 17, B - 1):
        one = sn.physical_measurements(x[b], Streams(np.random.default_rng(b)))
        for f in ("bearings", "power", "cos", "sin"):
            assert np.array_equal(getattr(one, f), getattr(pm, f)[b]), f
    # fast wrap (one turn) and the general modulo agree
    a = rng.uniform(-2.9 * np.pi, 2.9 * np.pi, 1000)
    ref = np.mod(a + np.pi, 2 * np.pi) - np.pi
    np.testing.assert_allclose(sn.wrap_angle(a), np.where(ref == -np.pi, np.pi, ref), atol=1e-12)
    assert sn.wrap_angle(np.array([-np.pi]))[0] == np.pi and sn.wrap_angle(np.array([100.0]))[0] == pytest.approx(
        100.0 - 32 * np.pi
    )
