"""Detectors: CUSUM properties, Bernoulli false-alarm rate, DoA evidence, classification."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.method import constants
from resilient.method.detection import config as detection_config
from resilient.method.detection import detectors as dn
from resilient.method.detection import doa as detection_doa
from resilient.method.detection import glr
from resilient.method.model import LTIModel

CFG = detection_config.DetectionConfig()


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
    g, shift = detection_doa.doa_evidence(CFG, beta, claimed, adj)
    assert g[2] > 9.0  # 5 honest neighbours contradict robot 2's claim: (5 - margin) c^2 minus fit noise
    assert np.all(g[np.arange(6) != 2] == 0.0)
    np.testing.assert_allclose(shift[2], [0.3, 0.1], atol=1e-3)


@pytest.mark.parametrize("model", ["isolation", "legacy"])
def test_doa_liars_accused_honest_rarely(model):
    # 3 of 8 robots lie with independent 0.3 m biases; every honest robot sees all 3 liars and 4 honest
    # robots.  Per step, over 200 random draws, measured: liars 84 % accused, honest robots 0.8 %
    # (legacy: 90 % and 1.6 %).
    cfg = detection_config.DetectionConfig(doa_model=model)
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
        g, _ = detection_doa.doa_evidence(cfg, beta, claimed, ~np.eye(8, dtype=bool))
        acc_liar += int((g[liars] > 0).sum())
        acc_honest += int((np.delete(g, liars) > 0).sum())
    assert acc_liar / 600 > 0.8
    assert acc_honest / 1000 < (0.02 if model == "isolation" else 0.04)


def test_single_neighbour_is_never_evidence():
    x = np.array([[0.0, 0.0], [0.5, 0.0]])
    beta = np.array([[0.0, 0.0], [np.pi, 0.0]])
    claimed = x + [[0.0, 0.3], [0.0, 0.0]]
    g, _ = detection_doa.doa_evidence(CFG, beta, claimed, ~np.eye(2, dtype=bool))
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
    assert np.all(f[55:120, 1] == constants.FLAG_DECEPTION)
    assert np.all(f[120 + int(round(CFG.hold_s / 0.033)) + 5 :, 1] == 0)
    assert np.all(f[:, [0, 2, 3, 4, 5]] == 0)


def test_dos_flag_type_and_clear():
    def lost(k, rng):
        return rng.random(6) < np.where(np.arange(6) == 4, 0.8 if 30 <= k < 130 else 0.0, 0.0)

    f = _detect_run(lambda k: 0.0, lost)
    assert np.all(f[40:130, 4] == constants.FLAG_DOS)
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
    pw = 10.0 ** rng.uniform(-9, -6, (50, B, 6, 6))  # received power (W), half the steps passed
    S_inv = LTIModel.robotarium().steady_state().S_inv
    sb = dn.init_detector_state(CFG, (B,), 6)
    singles = [dn.init_detector_state(CFG, (), 6) for _ in range(B)]
    for k in range(50):
        p = pw[k] if k % 2 else None
        sb, db = dn.detect(CFG, sb, r[k], S_inv, stale[k], b[k], cl[k], np.broadcast_to(adj, (B, 6, 6)), power=p)
        for i in range(B):
            singles[i], d1 = dn.detect(
                CFG, singles[i], r[k, i], S_inv, stale[k, i], b[k, i], cl[k, i], adj, power=None if p is None else p[i]
            )
            for name in (
                "z",
                "cusum",
                "bernoulli",
                "doa",
                "doa_evidence",
                "shift",
                "glr",
                "alarm_glr",
                "alarm_deception",
                "alarm_dos",
                "flag",
            ):
                np.testing.assert_allclose(getattr(d1, name), getattr(db, name)[i], rtol=0, atol=1e-12)


def test_errors_name_the_argument():
    st_ = dn.init_detector_state(CFG, (), 3)
    good = dict(
        r=np.zeros((3, 2)),
        S_inv=np.eye(2),
        stale=np.zeros(3, bool),
        bearings=np.zeros((3, 3)),
        claimed=np.zeros((3, 2)),
        adjacency=np.ones((3, 3), bool),
    )
    for name, bad in [
        ("r", np.zeros((4, 2))),
        ("stale", np.zeros(3)),
        ("bearings", np.zeros((3, 2))),
        ("claimed", np.zeros((3, 3))),
        ("adjacency", np.ones((3, 3))),
        ("power", np.ones((3, 2))),
    ]:
        kw = dict(good, **{name: bad})
        with pytest.raises(ValueError, match=name):
            dn.detect(CFG, st_, **kw)
    with pytest.raises(TypeError, match="channel"):
        dn.detect(CFG, st_, **good, power=np.ones((3, 3)), channel={})
    with pytest.raises(ValueError, match="glr_window"):
        detection_config.DetectionConfig(glr_window=0)
    with pytest.raises(TypeError, match="model"):
        glr.bias_signature("default")
    with pytest.raises(ValueError, match="mu1"):
        detection_config.DetectionConfig(mu0=0.3, mu1=0.2)
    with pytest.raises(ValueError, match="hold_s"):
        detection_config.DetectionConfig(hold_s=0.0)
    with pytest.raises(TypeError, match="config"):
        dn.init_detector_state({}, (), 3)


# -- bias GLR ----------------------------------------------------------------


def test_bias_signature_matches_the_filter_response():
    # A constant bias added to the samples changes the residual by G_j alpha: check against kalman_step.
    from resilient.method.estimation import kalman_step

    m = LTIModel.robotarium()
    sig = glr.bias_signature(m, 30)
    st = m.steady_state()
    xp = np.zeros((1, 2))
    alpha = np.array([0.2, -0.1])
    for j in range(30):
        inn = kalman_step(st, m, xp, np.zeros((1, 2)), alpha[None])
        xp = inn.x_post
        np.testing.assert_allclose(inn.r[0], sig.G[j] @ alpha, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sig.G[:, 0, 0], (1 - st.K[0, 0]) ** np.arange(30), rtol=1e-12)
    # total information of a 0.3 m bias: 0.09 / (S (1 - (1-K)^2)) ~ 45 for the default model (docs/detection.md)
    assert 44.0 < glr.bias_signature(m, 200).snr(np.array([0.3, 0.0])) < 46.0


def test_glr_equals_brute_force_likelihood_ratio():
    m = LTIModel.robotarium()
    sig = glr.bias_signature(m, 12)
    rng = np.random.default_rng(4)
    r = rng.normal(0, 0.1, (25, 3, 2))
    sums = np.zeros((3, 12, 2))
    for k in range(25):
        sums, stat, _ = glr.glr_update(sig, sums, r[k], np.inf)
        # brute force: every onset k0 in the window, alpha_hat by least squares, 2 ln Lambda
        best = np.zeros(3)
        for age in range(min(k + 1, 12)):
            k0 = k - age
            b = sum(sig.H[j] @ r[k0 + j].T for j in range(age + 1)).T  # (3, 2)
            M = sum(sig.H[j] @ sig.G[j] for j in range(age + 1))
            best = np.maximum(best, np.einsum("ia,ab,ib->i", b, np.linalg.inv(M), b))
        np.testing.assert_allclose(stat, best, rtol=1e-10)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), h=st.floats(1.0, 40.0))
def test_glr_never_negative_resets_after_alarm_and_freezes_when_stale(seed, h):
    sig = glr.bias_signature(LTIModel.robotarium(), 10)
    rng = np.random.default_rng(seed)
    sums = np.zeros((4, 10, 2))
    for _ in range(30):
        active = rng.random(4) < 0.7
        new, stat, alarm = glr.glr_update(sig, sums, rng.normal(0, 0.3, (4, 2)), h, active)
        assert np.all(stat >= 0.0)
        assert np.all(new[alarm] == 0.0)
        np.testing.assert_array_equal(new[~active], sums[~active])
        assert not np.any(alarm & ~active)
        sums = new


def test_glr_detects_a_03m_bias_from_its_transient_and_is_quiet_without():
    # Onset transient only (residuals of the steady-state filter with white noise S): docs/detection.md
    # tables 0.3 m at ~100 % within 2 s at the default threshold; 400 robots here.
    m = LTIModel.robotarium()
    st_ = m.steady_state()
    sig = glr.bias_signature(m, CFG.glr_window)
    resp = glr.bias_signature(m, 61).G
    rng = np.random.default_rng(5)
    n = 400
    th = rng.uniform(0, 2 * np.pi, n)
    alpha = 0.3 * np.stack([np.cos(th), np.sin(th)], -1)
    L = np.linalg.cholesky(st_.S)
    sums = np.zeros((n, sig.window, 2))
    hit = np.zeros(n, bool)
    for j in range(61):
        r = rng.standard_normal((n, 2)) @ L.T + alpha @ resp[j].T
        sums, _, a = glr.glr_update(sig, sums, r, CFG.glr_threshold)
        hit |= a
    assert hit.mean() > 0.95
    # 400 x 300 white residuals: 1.3 alarms expected at the tabled 0.3 per 27,000 steps (Poisson 99.9 %: <= 6)
    sums = np.zeros((n, sig.window, 2))
    alarms = 0
    for _ in range(300):
        sums, _, a = glr.glr_update(sig, sums, rng.standard_normal((n, 2)) @ L.T, CFG.glr_threshold)
        alarms += int(a.sum())
    assert alarms <= 6


def test_detect_refuses_an_S_inv_of_another_model():
    st_ = dn.init_detector_state(CFG, (), 3)
    with pytest.raises(ValueError, match="S_inv"):
        dn.detect(
            CFG,
            st_,
            np.zeros((3, 2)),
            np.eye(2),
            np.zeros(3, bool),
            np.zeros((3, 3)),
            np.zeros((3, 2)),
            np.ones((3, 3), bool),
        )
    other = LTIModel.robotarium(r=4e-2)
    st2 = dn.init_detector_state(CFG, (), 3, model=other)
    _, det = dn.detect(
        CFG,
        st2,
        np.zeros((3, 2)),
        other.steady_state().S_inv,
        np.zeros(3, bool),
        np.zeros((3, 3)),
        np.zeros((3, 2)),
        np.ones((3, 3), bool),
    )
    assert det.glr.shape == (3,) and not det.alarm_glr.any()


def _hard_case(seeds, use_power, steps=150):
    """4 of 8 robots lie (0.3 m) on a 0.5 m circle where everyone sees everyone; their flags are live.

    One geometry per seed, run as one batch; returns the per-step rates (honest flagged, liars flagged).
    """
    from resilient.method import sensing
    from resilient.method.streams import Streams

    rngs = [np.random.default_rng(s) for s in seeds]
    B = len(rngs)
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    x = 0.5 * np.stack([np.cos(ang), np.sin(ang)], -1) + np.array([r.normal(0, 0.05, (8, 2)) for r in rngs])
    liar = np.zeros((B, 8), bool)
    off = np.zeros((B, 8, 2))
    for b, r in enumerate(rngs):
        idx = r.choice(8, 4, replace=False)
        th = r.uniform(0, 2 * np.pi, 4)
        liar[b, idx] = True
        off[b, idx] = 0.3 * np.stack([np.cos(th), np.sin(th)], -1)
    S_inv = LTIModel.robotarium().steady_state().S_inv
    adj = np.broadcast_to(~np.eye(8, dtype=bool), (B, 8, 8))
    state = dn.init_detector_state(CFG, (B,), 8)
    # the liars' own flags are live (raised by their GLR at onset)
    state = state._replace(since_deception=np.where(liar, 0, state.since_deception))
    streams = Streams(rngs)
    noise = np.random.default_rng(seeds[0] + 1000)
    honest_flagged = liar_up = 0
    for _ in range(steps):
        pm = sensing.physical_measurements(x, streams)
        claimed = x + off + noise.normal(0, 0.031, (B, 8, 2))
        state, det = dn.detect(
            CFG,
            state,
            noise.normal(0, 0.1, (B, 8, 2)),
            S_inv,
            np.zeros((B, 8), bool),
            pm.bearings,
            claimed,
            adj,
            power=pm.power if use_power else None,
        )
        honest_flagged += int((det.flag[~liar] != 0).sum())
        liar_up += int((det.flag[liar] == constants.FLAG_DECEPTION).sum())
    return honest_flagged / (steps * 4 * B), liar_up / (steps * 4 * B)


def test_flagged_neighbours_are_no_reference_and_range_helps():
    # Once the liars' flags are live an honest robot compares itself with honest neighbours only
    # (closed loop, docs/detection.md: honest robots flagged 2.9 % of them before, 0.4 % after).
    # Measured over 40 geometries: honest flagged 0.25 % of steps (bearings) / 0 (with range);
    # liars' flags up 67 % / 74 % of steps (bearings alone are blind to a bias along the lines of sight).
    hb, lb = _hard_case(list(range(16)), False)
    hr, lr = _hard_case(list(range(16)), True)
    assert hb < 0.02 and hr < 0.02
    assert lb > 0.5
    assert lr > lb


def test_range_sees_a_bias_along_every_line_of_sight():
    # The deceived robot 0 claims to sit on the cluster while it is 0.3 m away, beyond it along the
    # line of sight: every bearing agrees with the claims, only the range contradicts them.
    from resilient.method import sensing
    from resilient.method.streams import Streams

    rng = np.random.default_rng(2)
    x = np.array([[-0.3, 0.0], [0.0, 0.02], [0.02, -0.02], [0.01, 0.0], [-0.01, 0.03]])
    claimed = x.copy()
    claimed[0] = [0.0, 0.0]
    streams = Streams(rng)
    ch = sensing.ChannelConfig(doa_sigma_rad=1e-3)  # bearings exact enough not to matter
    g_b, g_r = [], []
    for _ in range(50):
        pm = sensing.physical_measurements(x, streams, ch)
        c = claimed + rng.normal(0, 0.005, claimed.shape)
        g_b.append(detection_doa.doa_evidence(CFG, pm.bearings, c, ~np.eye(5, dtype=bool))[0])
        rho = sensing.range_from_power(pm.power, ch)
        g_r.append(
            detection_doa.doa_evidence(
                CFG,
                pm.bearings,
                c,
                ~np.eye(5, dtype=bool),
                ranges=rho,
                range_log_sigma=ch.log_range_sigma,
                range_floor_m=ch.range_floor_m,
            )[0]
        )
    g_b, g_r = np.array(g_b), np.array(g_r)
    assert np.mean(g_r[:, 0] > 0) > 0.9 and np.mean(g_b[:, 0] > 0) < 0.1
    assert np.all(g_r[:, 1:] == 0.0)


def _coupled_model():
    dt = 0.033
    return LTIModel(
        A=np.array([[1.0, 0.02], [0.0, 1.0]]),
        B=dt * np.eye(2),
        C=np.eye(2),
        Q=np.array([[1e-4, 3e-5], [3e-5, 2e-4]]),
        R=np.array([[1e-2, 4e-3], [4e-3, 2e-2]]),
        P0=1e-2 * np.eye(2),
    )


def _scalar_model():
    dt = 0.033
    return LTIModel(
        A=np.eye(1), B=dt * np.eye(1), C=np.eye(1), Q=1e-4 * np.eye(1), R=1e-2 * np.eye(1), P0=1e-2 * np.eye(1)
    )


@pytest.mark.parametrize(
    "make", [LTIModel.robotarium, _coupled_model, _scalar_model], ids=["diagonal", "coupled", "scalar"]
)
def test_glr_every_code_path_equals_the_brute_force_ratio(make):
    # the planar fast path (diagonal signature, or not) and the general einsum path
    m = make()
    sig = glr.bias_signature(m, 9)
    assert sig.diagonal == (make is not _coupled_model)
    rng = np.random.default_rng(11)
    r = rng.normal(0, 0.1, (20, 2, 5, m.m))  # a batch of 2 runs x 5 robots
    sums = np.zeros((2, 5, 9, m.m))
    M_all = np.cumsum(sig.H @ sig.G, axis=0)
    for k in range(20):
        stale = rng.random((2, 5)) < 0.2
        before = sums.copy()
        sums, stat, _ = glr.glr_update(sig, sums, r[k], np.inf, ~stale)
        assert np.array_equal(sums[stale], before[stale]) and (stat[stale] == 0).all()
        fresh = ~stale
        # brute force from the previous sums: the new candidate and every older one, one more residual each
        inc = np.einsum("jab,...b->...ja", sig.H, r[k])
        expect = inc.copy()
        expect[..., 1:, :] += before[..., :-1, :]
        q = np.einsum("...ja,jab,...jb->...j", expect, np.linalg.inv(M_all), expect).max(-1)
        np.testing.assert_allclose(sums[fresh], expect[fresh], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(stat[fresh], q[fresh], rtol=1e-9)


def test_doa_evidence_is_blocked_by_rows_without_changing_a_number(monkeypatch):
    from resilient.method import sensing
    from resilient.method.detection import doa
    from resilient.method.streams import Streams

    rng = np.random.default_rng(5)
    B, n = 7, 9
    x = rng.uniform(-0.6, 0.6, (B, n, 2))
    pm = sensing.physical_measurements(x, Streams([np.random.default_rng(s) for s in range(B)]))
    claimed = x + rng.normal(0, 0.03, x.shape)
    claimed[:, 0] += 0.3  # one liar per run
    adj = ~np.eye(n, dtype=bool) & (rng.random((B, n, n)) < 0.8)
    ranges = sensing.range_from_power(pm.power)
    prev = np.where(rng.random((B, n, 1)) < 0.3, rng.normal(0, 0.2, (B, n, 2)), 0.0)
    kw = dict(ranges=ranges, directions=(pm.cos, pm.sin))
    g, shift = detection_doa.doa_evidence(CFG, pm.bearings, claimed, adj, prev, **kw)
    assert (g[:, 0] > 0).mean() >= 0.5  # the liars are seen
    for block in (1, n, 3 * n + 2):  # one robot, one run, blocks across runs
        monkeypatch.setattr(doa, "DOA_BLOCK_ELEMENTS", block * n)
        g2, s2 = detection_doa.doa_evidence(CFG, pm.bearings, claimed, adj, prev, **kw)
        assert np.array_equal(g2, g) and np.array_equal(s2, shift)
    for b in range(B):  # each run alone
        g1, s1 = detection_doa.doa_evidence(CFG, pm.bearings[b], claimed[b], adj[b], prev[b], ranges=ranges[b])
        np.testing.assert_allclose(g1, g[b], rtol=1e-9, atol=1e-9)  # cos/sin recomputed: rounding only
        np.testing.assert_allclose(s1, shift[b], rtol=1e-9, atol=1e-12)
    # robots with no possible evidence (cost at zero shift <= margin c^2) exit early with exactly 0
    few = adj & (np.arange(n) < 2)[None, None, :]
    g0, s0 = detection_doa.doa_evidence(CFG, pm.bearings, claimed, few, prev, **kw)
    assert (g0 == 0).all() and (s0 == 0).all()


# -- the uncertainty-aware check (doa_model="isolation", the default) --


def test_claim_variance_starts_at_the_posterior_and_grows_with_staleness():
    m = LTIModel.robotarium()
    cv = detection_doa.claim_variance(m, length=50)
    p_post = m.steady_state().P_post[0, 0]
    q = m.Q[0, 0]
    s = np.array([0, 1, 10, 49, 50, 400])
    np.testing.assert_allclose(cv.of(s), p_post + s * q, rtol=1e-9)  # A = I: P_s = P_post + s Q
    assert np.all(np.diff(cv.of(np.arange(200))) > 0)
    # the detector counts a robot's consecutive stale samples
    st_ = dn.init_detector_state(CFG, (), 2)
    x, beta, adj = _geometry(2)
    for k, stale in enumerate([True, True, False, True]):
        st_, _ = dn.detect(CFG, st_, np.zeros((2, 2)), m.steady_state().S_inv, np.array([stale, False]), beta, x, adj)
        assert st_.stale_run[0] == [1, 2, 0, 1][k] and st_.stale_run[1] == 0


def _dense_cluster(rng, n=16, spread=0.03, sigma=0.031):
    x = rng.uniform(-spread, spread, (n, 2))
    d = x[None] - x[:, None]
    beta = np.arctan2(d[..., 1], d[..., 0]) + rng.normal(0, 0.1, (n, n))
    return x, beta, x + rng.normal(0, sigma, (n, 2))


@pytest.mark.parametrize("model", ["isolation", "legacy"])
def test_an_honest_dense_cluster_is_not_accused(model):
    # The sweep's false alarms (docs/detection.md, "Limits"): 16 honest robots within a few cm, each claim
    # off by its filter's error. Legacy counts the own error once per neighbour (k/2 on average in J(0) -
    # min J), so large clusters accuse themselves; isolation counts it once, as the honest prior.
    cfg = detection_config.DetectionConfig(doa_model=model)
    acc = 0
    for seed in range(100):
        rng = np.random.default_rng(seed)
        _, beta, claimed = _dense_cluster(rng)
        g, _ = detection_doa.doa_evidence(cfg, beta, claimed, ~np.eye(16, dtype=bool))
        acc += int((g > 0).sum())
    if model == "isolation":
        assert acc <= 4  # measured 1 of 1600
    else:
        assert acc >= 80  # measured 161 of 1600: the mechanism is real


def test_honest_robot_beside_a_stale_neighbour_is_not_accused():
    # Robot 0 is honest; its close neighbour 1 has been stale for 100 steps and its dead-reckoned claim has
    # drifted by 2 of its (grown) standard deviations. With the variance in the message robot 0 does not
    # blame itself, and the stale robot's larger prior keeps it unaccused too.
    m = LTIModel.robotarium()
    cv = detection_doa.claim_variance(m)
    runs = np.zeros(8, np.int64)
    runs[1] = 100
    var = cv.of(runs)
    acc = np.zeros(8)
    for seed in range(100):
        rng = np.random.default_rng(seed)
        x, beta, claimed = _dense_cluster(rng, n=8, spread=0.05)
        claimed = x + rng.normal(0, 1.0, (8, 2)) * np.sqrt(var)[:, None]
        th = rng.uniform(0, 2 * np.pi)
        claimed[1] = x[1] + 2.0 * np.sqrt(var[1]) * np.array([np.cos(th), np.sin(th)])
        g, _ = detection_doa.doa_evidence(CFG, beta, claimed, ~np.eye(8, dtype=bool), claim_var=var)
        acc += g > 0
    assert acc.sum() <= 2


def test_a_liar_is_isolated_among_honest_neighbours():
    # One liar (0.25 m) among 7 honest robots spread over 0.6 m, some of them stale: the liar is accused
    # at nearly every step, no honest robot is.
    cv = detection_doa.claim_variance(LTIModel.robotarium())
    liar = acc_liar = acc_honest = 0
    for seed in range(100):
        rng = np.random.default_rng(seed)
        x = rng.uniform(-0.3, 0.3, (8, 2))
        d = x[None] - x[:, None]
        beta = np.arctan2(d[..., 1], d[..., 0]) + rng.normal(0, 0.1, (8, 8))
        var = cv.of(rng.integers(0, 5, 8))
        claimed = x + rng.normal(0, 1.0, (8, 2)) * np.sqrt(var)[:, None]
        liar = int(rng.integers(8))
        th = rng.uniform(0, 2 * np.pi)
        claimed[liar] += 0.25 * np.array([np.cos(th), np.sin(th)])
        g, shift = detection_doa.doa_evidence(CFG, beta, claimed, ~np.eye(8, dtype=bool), claim_var=var)
        acc_liar += g[liar] > 0
        acc_honest += int((np.delete(g, liar) > 0).sum())
        if g[liar] > 0:  # the shift found points the way of the lie (bearings are blind along lines of sight)
            assert shift[liar] @ np.array([np.cos(th), np.sin(th)]) > 0.7 * np.linalg.norm(shift[liar])
    assert acc_liar >= 75 and acc_honest <= 3  # measured 83 % and 0 (margin 2; legacy: 95 %, 1.9 % of honest)


def test_isolation_blocks_and_variances_do_not_change_a_number(monkeypatch):
    from resilient.method import sensing
    from resilient.method.detection import doa
    from resilient.method.streams import Streams

    rng = np.random.default_rng(6)
    B, n = 5, 8
    x = rng.uniform(-0.5, 0.5, (B, n, 2))
    pm = sensing.physical_measurements(x, Streams([np.random.default_rng(s) for s in range(B)]))
    var = detection_doa.claim_variance(LTIModel.robotarium()).of(rng.integers(0, 30, (B, n)))
    claimed = x + rng.normal(0, 1.0, x.shape) * np.sqrt(var)[..., None]
    claimed[:, 0] += 0.3
    adj = np.broadcast_to(~np.eye(n, dtype=bool), (B, n, n)).copy()
    kw = dict(ranges=sensing.range_from_power(pm.power), directions=(pm.cos, pm.sin), claim_var=var)
    g, shift = detection_doa.doa_evidence(CFG, pm.bearings, claimed, adj, **kw)
    assert (g[:, 0] > 0).mean() >= 0.6
    monkeypatch.setattr(doa, "DOA_BLOCK_ELEMENTS", 3 * n)
    g2, s2 = detection_doa.doa_evidence(CFG, pm.bearings, claimed, adj, **kw)
    assert np.array_equal(g2, g) and np.array_equal(s2, shift)
    # a larger own variance never adds evidence (the honest prior only widens)
    g3, _ = detection_doa.doa_evidence(CFG, pm.bearings, claimed, adj, **{**kw, "claim_var": var * np.where(
        np.arange(n) == 0, 4.0, 1.0)})
    assert np.all(g3[:, 0] <= g[:, 0] + 1e-9)
