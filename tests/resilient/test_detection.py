"""Detectors: CUSUM properties, Bernoulli false-alarm rate, DoA evidence, classification."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from resilient import detection as dn
from resilient.model import LTIModel

CFG = dn.DetectionConfig()


@settings(max_examples=60, deadline=None)
@given(
    inc=st.lists(st.floats(-50, 50, allow_nan=False), min_size=1, max_size=200),
    tau=st.floats(0.1, 100.0),
)
def test_cusum_never_negative_and_resets_after_alarm(inc, tau):
    s = np.zeros(1)
    for v in inc:
        prev = s.copy()
        s, alarm = dn.cusum_update(s, np.array([v]), tau)
        assert s[0] >= 0.0
        if alarm[0]:
            assert s[0] == 0.0 and max(0.0, prev[0] + v) > tau
        else:
            assert s[0] == max(0.0, prev[0] + v) <= tau


def test_cusum_inactive_steps_are_frozen():
    s, a = dn.cusum_update(np.array([5.0, 5.0]), np.array([100.0, 100.0]), 10.0, np.array([False, True]))
    np.testing.assert_array_equal(s, [5.0, 0.0])
    np.testing.assert_array_equal(a, [False, True])


def _bernoulli_alarms(cfg, p, runs, steps, seed):
    rng = np.random.default_rng(seed)
    g = np.zeros(runs)
    alarms = 0
    for _ in range(steps):
        g, a = dn.cusum_update(g, dn.bernoulli_increments(cfg, rng.random(runs) < p), cfg.bernoulli_threshold)
        alarms += int(a.sum())
    return alarms


def test_stale_stream_at_mu0_gives_the_tabled_false_alarm_rate():
    # docs/detection.md: at the default h = 10 the Bernoulli CUSUM alarms 0.11 times per 27,000 steps
    # (400 runs x 27,000 steps, seed 100) on a stream of stale samples at rate mu0.  Here 40 runs x 27,000 steps.
    alarms = _bernoulli_alarms(CFG, CFG.mu0, 40, 27000, seed=11)
    per_27k = alarms / 40
    assert per_27k <= 1.0
    # Poisson 99.9 % band around the tabled mean 0.11 per run (4.4 expected alarms in 40 runs)
    assert 0 <= alarms <= 12


def test_bernoulli_detects_dos_fast():
    rng = np.random.default_rng(0)
    g = np.zeros(2000)
    first = np.full(2000, -1)
    for k in range(300):
        g, a = dn.cusum_update(g, dn.bernoulli_increments(CFG, rng.random(2000) < 0.5), CFG.bernoulli_threshold)
        first = np.where((first < 0) & a, k, first)
    assert np.all(first >= 0)
    assert np.median(first) * 0.033 < 1.0


def _geometry(n=6, seed=0):
    rng = np.random.default_rng(seed)
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x = 0.4 * np.stack([np.cos(ang), np.sin(ang)], -1) + rng.normal(0, 0.02, (n, 2))
    d = x[None] - x[:, None]
    beta = np.arctan2(d[..., 1], d[..., 0])
    adj = ~np.eye(n, dtype=bool)
    return x, beta, adj


def test_doa_evidence_points_at_the_liar_not_its_neighbours():
    x, beta, adj = _geometry()
    claimed = x.copy()
    claimed[2] += [0.3, 0.1]
    g, shift = dn.doa_evidence(CFG, beta, claimed, adj)
    assert g[2] > 9.0  # 5 honest neighbours contradict robot 2's claim: (5 - margin) c^2 minus fit noise
    assert np.all(g[np.arange(6) != 2] == 0.0)
    np.testing.assert_allclose(shift[2], [0.3, 0.1], atol=1e-3)


def test_doa_liars_accused_honest_rarely():
    # 3 of 8 robots lie with independent 0.3 m biases; every honest robot sees all 3 liars and 4 honest
    # robots.  Per step, over 200 random draws, measured: liars 90 % accused, honest robots 1.6 %.
    acc_liar = acc_honest = 0
    for seed in range(200):
        rng = np.random.default_rng(seed)
        ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        x = 0.3 * np.stack([np.cos(ang), np.sin(ang)], -1)
        d = x[None] - x[:, None]
        beta = np.arctan2(d[..., 1], d[..., 0]) + rng.normal(0, 0.1, (8, 8))
        liars = rng.choice(8, 3, replace=False)
        claimed = x + rng.normal(0, 0.031, (8, 2))
        th = rng.uniform(0, 2 * np.pi, 3)
        claimed[liars] += 0.3 * np.stack([np.cos(th), np.sin(th)], -1)
        g, _ = dn.doa_evidence(CFG, beta, claimed, ~np.eye(8, dtype=bool))
        acc_liar += int((g[liars] > 0).sum())
        acc_honest += int((np.delete(g, liars) > 0).sum())
    assert acc_liar / 600 > 0.85
    assert acc_honest / 1000 < 0.04


def test_single_neighbour_is_never_evidence():
    x = np.array([[0.0, 0.0], [0.5, 0.0]])
    beta = np.array([[0.0, 0.0], [np.pi, 0.0]])
    claimed = x + [[0.0, 0.3], [0.0, 0.0]]
    g, _ = dn.doa_evidence(CFG, beta, claimed, ~np.eye(2, dtype=bool))
    np.testing.assert_array_equal(g, 0.0)  # one edge cannot tell who lies


def _detect_run(claim_offset, stale_fn, steps=200, n=6):
    x, beta, adj = _geometry(n)
    st_ = dn.init_detector_state(CFG, (), n)
    flags = []
    rng = np.random.default_rng(3)
    S_inv = LTIModel.robotarium().steady_state().S_inv
    for k in range(steps):
        claimed = x + claim_offset(k)
        b = beta + rng.normal(0, 0.1, beta.shape)
        r = rng.normal(0, 0.105, (n, 2))
        st_, det = dn.detect(CFG, st_, r, S_inv, stale_fn(k, rng), b, claimed, adj)
        flags.append(det.flag)
    return np.array(flags)


def test_deception_flag_stays_up_during_attack_and_clears_after():
    off = np.zeros((6, 2))
    off[1] = [0.25, -0.2]
    f = _detect_run(lambda k: off if 50 <= k < 120 else 0 * off, lambda k, rng: np.zeros(6, bool))
    assert np.all(f[:50] == 0)
    assert np.all(f[55:120, 1] == dn.FLAG_DECEPTION)
    assert np.all(f[120 + int(round(CFG.hold_s / 0.033)) + 5 :, 1] == 0)
    assert np.all(f[:, [0, 2, 3, 4, 5]] == 0)


def test_dos_flag_type_and_clear():
    f = _detect_run(lambda k: 0.0, lambda k, rng: (rng.random(6) < np.where(np.arange(6) == 4, 0.8 if 30 <= k < 130 else 0.0, 0.0)))
    assert np.all(f[40:130, 4] == dn.FLAG_DOS)
    assert np.all(f[130 + int(round(CFG.hold_s / 0.033)) + 1 :, 4] == 0)
    assert np.all(f[:, [0, 1, 2, 3, 5]] == 0)


def test_batched_detect_equals_single_runs():
    x, beta, adj = _geometry()
    rng = np.random.default_rng(9)
    B = 3
    r = rng.normal(0, 0.1, (50, B, 6, 2))
    stale = rng.random((50, B, 6)) < 0.3
    b = beta + rng.normal(0, 0.1, (50, B, 6, 6))
    cl = x + rng.normal(0, 0.05, (50, B, 6, 2))
    S_inv = LTIModel.robotarium().steady_state().S_inv
    sb = dn.init_detector_state(CFG, (B,), 6)
    singles = [dn.init_detector_state(CFG, (), 6) for _ in range(B)]
    for k in range(50):
        sb, db = dn.detect(CFG, sb, r[k], S_inv, stale[k], b[k], cl[k], np.broadcast_to(adj, (B, 6, 6)))
        for i in range(B):
            singles[i], d1 = dn.detect(CFG, singles[i], r[k, i], S_inv, stale[k, i], b[k, i], cl[k, i], adj)
            for fa, fb in zip(d1[:11], db[:11]):
                np.testing.assert_allclose(fa, fb[i], rtol=0, atol=1e-12)


def test_errors_name_the_argument():
    st_ = dn.init_detector_state(CFG, (), 3)
    good = dict(r=np.zeros((3, 2)), S_inv=np.eye(2), stale=np.zeros(3, bool), bearings=np.zeros((3, 3)), claimed=np.zeros((3, 2)), adjacency=np.ones((3, 3), bool))
    for name, bad in [("r", np.zeros((4, 2))), ("stale", np.zeros(3)), ("bearings", np.zeros((3, 2))), ("claimed", np.zeros((3, 3))), ("adjacency", np.ones((3, 3)))]:
        kw = dict(good, **{name: bad})
        with pytest.raises(ValueError, match=name):
            dn.detect(CFG, st_, **kw)
    with pytest.raises(ValueError, match="mu1"):
        dn.DetectionConfig(mu0=0.3, mu1=0.2)
    with pytest.raises(ValueError, match="hold_s"):
        dn.DetectionConfig(hold_s=0.0)
    with pytest.raises(TypeError, match="config"):
        dn.init_detector_state({}, (), 3)
