"""Protocol kernels: P0, P1, P2 follower, W-MSR (convergence, limits, batch = single)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.method import network
from resilient.method import protocols as pr
from resilient.method.gains import default_follower_gains
from resilient.method.model import LTIModel

DT = 0.033


def _complete(n):
    return np.ones((n, n), dtype=bool) & ~np.eye(n, dtype=bool)


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 10), st.integers(0, 2**31 - 1), st.floats(0.05, 0.3))
def test_speed_limit_and_direction(n, seed, vmax):
    u = np.random.default_rng(seed).normal(0, 1, (n, 2))
    out = pr.limit_speed(u, vmax)
    assert np.all(np.linalg.norm(out, axis=-1) <= vmax * (1 + 1e-12))
    # direction kept
    cos = np.einsum("ij,ij->i", out, u) / (np.linalg.norm(out, axis=-1) * np.linalg.norm(u, axis=-1))
    assert np.allclose(cos, 1.0)


def test_p0_converges_to_average_and_batch_equals_single():
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.5, 0.5, (3, 6, 2))
    adj = np.broadcast_to(_complete(6), (3, 6, 6))
    mean = x.mean(axis=-2)
    y = x.copy()
    for _ in range(400):
        u = pr.consensus_velocity(x, x, adj, 1.0, 0.15)
        assert np.allclose(u[1], pr.consensus_velocity(x[1], x[1], adj[1], 1.0, 0.15))
        x = x + DT * u
        y = y + DT * pr.consensus_velocity(y, y, adj, 1.0, 100.0)
    assert network.pairwise_distances(x).max() < 1e-3  # speed-limited: consensus
    # unsaturated on a symmetric graph: the average is preserved
    assert np.allclose(y, mean[:, None, :], atol=1e-6)


def test_perron_bound_check():
    cfg = pr.ProtocolConfig(kappa=1.0)
    cfg.check_perron(DT, 24)
    with pytest.raises(ValueError, match="kappa"):
        pr.ProtocolConfig(kappa=2.0).check_perron(DT, 24)


def test_p1_points_inward_and_ignores_positions():
    # a robot with neighbours all to its east moves east, at most v_b
    bear = np.array([[0.0, 0.1, -0.1], [np.pi, 0, 0], [np.pi, 0, 0]])
    power = np.full((3, 3), 1e-10)
    mask = np.array([[False, True, True], [True, False, False], [True, False, False]])
    u = pr.bearing_velocity(bear, power, mask, np.zeros((3, 3), bool), 0.1, 0.1, 0.15, 1e-13)
    assert u[0, 0] > 0.09 and abs(u[0, 1]) < 1e-9
    assert np.linalg.norm(u, axis=-1).max() <= 0.1 + 1e-12
    # trust: a flagged neighbour at 90 deg barely pulls
    bear2 = np.array([[0.0, 0.0, np.pi / 2], [np.pi, 0, 0], [-np.pi / 2, 0, 0]])
    flagged = np.zeros((3, 3), bool)
    flagged[0, 2] = True
    u2 = pr.bearing_velocity(bear2, power, mask, flagged, 0.1, 0.1, 0.15, 1e-13)
    assert u2[0, 1] == pytest.approx(0.1 * 0.1 / 1.1)
    # below-threshold power: no weight, no motion
    u3 = pr.bearing_velocity(bear, np.full((3, 3), 1e-14), mask, flagged, 0.1, 0.1, 0.15, 1e-13)
    assert np.all(u3 == 0.0)


def test_p1_team_contracts_with_the_channel_model():
    from resilient.method.sensing import ChannelConfig, physical_measurements
    from resilient.method.streams import Streams

    rng = np.random.default_rng(5)
    x = rng.uniform(-0.3, 0.3, (8, 2))
    streams = Streams(np.random.default_rng(6))
    ch = ChannelConfig()
    d0 = network.pairwise_distances(x).max()
    for _ in range(300):
        adj = network.disk_adjacency(x)
        pm = physical_measurements(x, streams, ch)
        x = x + DT * pr.bearing_velocity(pm.bearings, pm.power, adj, np.zeros_like(adj), 0.1, 0.1, 0.15, ch.p_tau_w)
    assert network.pairwise_distances(x).max() < min(0.4, 0.5 * d0)


def test_follower_ends_inside_the_leaders_hull():
    model = LTIModel.robotarium(DT)
    gains = default_follower_gains()
    leaders = np.array([[-0.4, -0.3], [0.5, -0.2], [0.0, 0.5]])
    x = np.vstack([leaders, [[1.2, 0.9], [-1.0, 0.8]]])
    fol = np.array([False, False, False, True, True])
    adj = _complete(5)
    v = np.zeros((5, 2))
    for _ in range(1500):
        u, v = pr.follower_step(v, x, adj, fol, model, gains, 0.15)
        assert np.all(u[~fol] == 0.0) and np.all(np.linalg.norm(u, axis=-1) <= 0.15 + 1e-12)
        x = x + DT * u
    centroid = leaders.mean(axis=0)
    assert np.allclose(x[fol], centroid, atol=1e-3)  # equal weights: the leaders' centroid
    assert np.allclose(x[~fol], leaders)


def test_wmsr_with_one_malicious_agent_on_a_robust_graph():
    # The complete graph on 7 nodes is 4-robust, hence (2F+1)-robust for F = 1.
    n, malicious = 7, 6
    rng = np.random.default_rng(11)
    x = rng.uniform(-0.6, 0.6, (n, 2))
    lo, hi = x[:malicious].min(axis=0), x[:malicious].max(axis=0)
    adj = _complete(n)
    for k in range(800):
        x[malicious] = [2.0 + 0.01 * k, -3.0 * np.sin(0.05 * k)]  # broadcasts anything it likes
        u = pr.wmsr_velocity(x, x, adj, 1, 1.0, 0.15)
        x[:malicious] += DT * u[:malicious]
        # safety: normal agents never leave the hull of their initial values (per axis)
        assert np.all(x[:malicious] >= lo - 1e-9) and np.all(x[:malicious] <= hi + 1e-9)
    assert network.pairwise_distances(x[:malicious]).max() < 1e-3
    # plain P0 is dragged away by the same agent
    y = rng.uniform(-0.6, 0.6, (n, 2))
    for k in range(800):
        y[malicious] = [2.0 + 0.01 * k, -3.0 * np.sin(0.05 * k)]
        y[:malicious] += DT * pr.consensus_velocity(y, y, adj, 1.0, 0.15)[:malicious]
    assert y[:malicious, 0].min() > 1.0


def test_wmsr_trims_exactly_f_per_side():
    x_self = np.zeros((1, 1))
    x = np.array([[0.0], [1.0], [2.0], [-1.0], [-3.0], [0.5]])
    adj = np.zeros((6, 6), bool)
    adj[0, 1:] = True
    u = pr.wmsr_velocity(x, x, adj, 1, 1.0, 100.0)
    assert u[0, 0] == pytest.approx(1.0 + 0.5 - 1.0)  # 2 and -3 trimmed
    u2 = pr.wmsr_velocity(x, x, adj, 2, 1.0, 100.0)
    assert u2[0, 0] == pytest.approx(0.5 - 0.0)  # 2, 1 and -3, -1 trimmed
    u5 = pr.wmsr_velocity(x, x, adj, 5, 1.0, 100.0)
    assert u5[0, 0] == 0.0
    assert x_self.shape == (1, 1)


def test_bad_input_names_argument():
    x = np.zeros((3, 2))
    adj = _complete(3)
    with pytest.raises(ValueError, match="x_hat_received"):
        pr.consensus_velocity(x, np.zeros((4, 2)), adj, 1.0, 0.1)
    with pytest.raises(TypeError, match="received_mask"):
        pr.consensus_velocity(x, x, adj.astype(float), 1.0, 0.1)
    with pytest.raises(ValueError, match="x_hat_self"):
        pr.consensus_velocity(np.full((3, 2), np.nan), x, adj, 1.0, 0.1)
    with pytest.raises(ValueError, match="trust"):
        pr.ProtocolConfig(trust=1.0)
    with pytest.raises(ValueError, match="power"):
        pr.bearing_velocity(np.zeros((3, 3)), np.zeros((2, 2)), adj, adj, 0.1, 0.1, 0.1, 0.0)


def test_leader_follower_weight_is_checked():
    assert 0.0 < pr.ProtocolConfig().leader_follower_weight < 1.0
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match="leader_follower_weight"):
            pr.ProtocolConfig(leader_follower_weight=bad)
