"""Disk graph, packet delivery and one-hop spread."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.method import network
from resilient.method.streams import Streams


def test_disk_adjacency_threshold_and_no_self_loops():
    x = np.array([[0.0, 0.0], [0.8, 0.0], [1.7, 0.0]])
    adj = network.disk_adjacency(x, 0.8)
    assert adj.tolist() == [[False, True, False], [True, False, False], [False, False, False]]


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 9), st.integers(0, 2**31 - 1))
def test_disk_adjacency_symmetric_and_batched(n, seed):
    x = np.random.default_rng(seed).uniform(-1.5, 1.5, size=(3, n, 2))
    adj = network.disk_adjacency(x)
    assert adj.shape == (3, n, n)
    assert np.array_equal(adj, np.swapaxes(adj, -1, -2))
    assert not adj[:, np.arange(n), np.arange(n)].any()
    for b in range(3):  # the batch axis changes nothing
        assert np.array_equal(adj[b], network.disk_adjacency(x[b]))
    d = network.pairwise_distances(x)
    assert np.array_equal(adj, (d <= 0.8) & ~np.eye(n, dtype=bool))


def test_deliver_loss_rate_and_same_numbers_alone_or_batched():
    adj = np.ones((6, 6), dtype=bool) & ~np.eye(6, dtype=bool)
    rngs = [np.random.default_rng(s) for s in (1, 2)]
    batch = Streams(rngs)
    alone = Streams(np.random.default_rng(2))
    rates = []
    for _ in range(200):
        got = network.deliver(np.stack([adj, adj]), batch, 0.3)
        assert np.array_equal(got[1], network.deliver(adj, alone, 0.3))
        assert not (got & ~adj).any()  # nothing arrives off the graph
        rates.append(1.0 - got.sum() / (2 * adj.sum()))
    assert abs(np.mean(rates) - 0.3) < 0.02
    # no loss: a copy, nothing drawn
    assert np.array_equal(network.deliver(adj), adj)


def test_spread_one_hop_per_step_on_a_line():
    n = 5
    adj = np.zeros((n, n), dtype=bool)
    for i in range(n - 1):
        adj[i, i + 1] = adj[i + 1, i] = True
    k = np.zeros(n, dtype=bool)
    k[0] = True
    for step in range(1, n):
        k = network.spread(k, adj)
        assert k.tolist() == [i <= step for i in range(n)]


def test_reachable_and_connected():
    adj = np.zeros((4, 4), dtype=bool)
    adj[0, 1] = adj[1, 0] = True
    adj[2, 3] = adj[3, 2] = True
    src = np.array([True, False, False, False])
    assert network.reachable_from(src, adj).tolist() == [True, True, False, False]
    assert not network.is_connected(adj)
    adj[1, 2] = adj[2, 1] = True
    assert network.is_connected(adj)


def test_bad_input_names_argument():
    with pytest.raises(ValueError, match="x_true"):
        network.disk_adjacency(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="radius"):
        network.disk_adjacency(np.zeros((3, 2)), -1.0)
    with pytest.raises(TypeError, match="adjacency"):
        network.deliver(np.zeros((3, 3)), None, 0.0)
    with pytest.raises(TypeError, match="streams"):
        network.deliver(np.zeros((3, 3), dtype=bool), None, 0.2)
    with pytest.raises(ValueError, match="loss_prob"):
        network.deliver(np.zeros((3, 3), dtype=bool), None, 1.5)
