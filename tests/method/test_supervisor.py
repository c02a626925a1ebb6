"""The switching supervisor: one hop per step, dwell expiry, mode priority."""

import numpy as np
import pytest

from resilient.method import constants
from resilient.method import supervisor as sv


def _line(n):
    adj = np.zeros((n, n), dtype=bool)
    for i in range(n - 1):
        adj[i, i + 1] = adj[i + 1, i] = True
    return adj


def test_deception_flag_travels_one_hop_per_step_and_expires():
    n = 5
    cfg = sv.SupervisorConfig(dwell_s=0.33, dt=0.033)  # 10 steps
    state = sv.init_supervisor_state((), n)
    adj = _line(n)
    flags = np.zeros(n, dtype=np.int8)
    flags[0] = constants.FLAG_DECEPTION
    history = []
    for k in range(40):
        f = flags if k < 6 else np.zeros(n, dtype=np.int8)  # raised for 6 steps, then cleared
        state, modes = sv.supervise(cfg, state, f, adj)
        history.append(modes.copy())
    h = np.array(history)
    # robot j first runs P1 at step j (one hop per step)
    first = [int(np.argmax(h[:, j] == sv.P1)) for j in range(n)]
    assert first == list(range(n))
    # the age is the time since the source's last renewal (step 5), the same for
    # every robot that heard it, so the whole team forgets it together
    assert (h[-1] == sv.P0).all()
    for j in range(n):
        last = int(np.nonzero(h[:, j] == sv.P1)[0].max())
        assert last == 5 + cfg.dwell_steps


def test_dos_follower_and_leader_and_priority():
    n = 4
    cfg = sv.SupervisorConfig()
    adj = np.ones((n, n), dtype=bool) & ~np.eye(n, dtype=bool)
    state = sv.init_supervisor_state((), n)
    flags = np.array([constants.FLAG_DOS, 0, 0, 0], dtype=np.int8)
    state, modes = sv.supervise(cfg, state, flags, adj)
    assert modes.tolist() == [sv.P2_FOLLOWER, sv.P0, sv.P0, sv.P0]  # others hear it next step
    state, modes = sv.supervise(cfg, state, flags, adj)
    assert modes.tolist() == [sv.P2_FOLLOWER, sv.P2_LEADER, sv.P2_LEADER, sv.P2_LEADER]
    # deception knowledge wins over DoS
    flags = np.array([constants.FLAG_DOS, constants.FLAG_DECEPTION, 0, 0], dtype=np.int8)
    state, modes = sv.supervise(cfg, state, flags, adj)
    assert modes[1] == sv.P1
    state, modes = sv.supervise(cfg, state, flags, adj)
    assert (modes == sv.P1).all()
    live = sv.own_flags_live(cfg, state)
    assert live[1, 0] and live[0, 1] and not live[2].any()


def test_batched_equals_single():
    rng = np.random.default_rng(3)
    b, n = 4, 6
    cfg = sv.SupervisorConfig(dwell_s=0.2)
    sb = sv.init_supervisor_state((b,), n)
    singles = [sv.init_supervisor_state((), n) for _ in range(b)]
    for _ in range(30):
        flags = rng.choice([0, 0, 0, 1, 2], size=(b, n)).astype(np.int8)
        adj = rng.random((b, n, n)) < 0.4
        adj = adj | np.swapaxes(adj, 1, 2)
        adj[:, np.arange(n), np.arange(n)] = False
        sb, mb = sv.supervise(cfg, sb, flags, adj)
        for i in range(b):
            singles[i], mi = sv.supervise(cfg, singles[i], flags[i], adj[i])
            assert np.array_equal(mi, mb[i])


def test_bad_input():
    state = sv.init_supervisor_state((), 3)
    with pytest.raises(ValueError, match="flags"):
        sv.supervise(sv.SupervisorConfig(), state, np.zeros(4, dtype=np.int8), np.zeros((4, 4), dtype=bool))
    with pytest.raises(TypeError, match="flags"):
        sv.supervise(sv.SupervisorConfig(), state, np.zeros(3), np.zeros((3, 3), dtype=bool))
    with pytest.raises(ValueError, match="dwell_s"):
        sv.SupervisorConfig(dwell_s=-1.0)
