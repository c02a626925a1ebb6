"""The unchecked kernels the team step calls give exactly what their checked forms give.

Issue 14 moved the argument checks of the team step's parts to its edge
(``Team.step``, ``team_step``, ``simulate``); each part kept its checked
public form, which now checks and calls the kernel. These tests pin the
equalities the step relies on, bit for bit (``np.array_equal``), including
the few places where a kernel takes a shortcut (a single run's supervisor
pass, ranges inverted inside the physical layer, no active attack).
"""

from __future__ import annotations

import numpy as np
import pytest

from resilient.method import network, scenarios, sensing, supervisor, team_step
from resilient.method.attacks import layer as attack_layer
from resilient.method.attacks import plan as attack_plan
from resilient.method.attacks.schedule import AttackSchedule, Deception, DoS
from resilient.method.constants import TIME_STEP
from resilient.method.detection import config as detection_config
from resilient.method.detection import detectors as detection
from resilient.method.streams import Streams


def _positions(n: int, seed: int, batch: int | None = None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    shape = (n, 2) if batch is None else (batch, n, 2)
    return rng.uniform(-0.9, 0.9, shape)


@pytest.mark.parametrize("batch", [None, 3])
def test_physical_kernel_matches_the_checked_form_and_its_ranges_match_range_from_power(batch):
    n = 9
    x = _positions(n, 1, batch)
    adj = network.disk_adjacency(x, 0.8)
    ch = sensing.ChannelConfig()
    rngs = np.random.default_rng(5) if batch is None else [np.random.default_rng(5 + b) for b in range(batch)]
    rngs2 = np.random.default_rng(5) if batch is None else [np.random.default_rng(5 + b) for b in range(batch)]
    a = sensing.physical_measurements(x, Streams(rngs), ch, within=adj)
    b = sensing.physical_measurements_kernel(x, Streams(rngs2), ch, within=adj)
    for name in ("bearings", "power", "cos", "sin", "ranges"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(b.ranges, sensing.range_from_power(b.power, ch))
    assert a.ranges is not None and (a.ranges[adj] > 0.0).all() and (a.ranges[~adj] == 0.0).all()


def test_physical_measurements_ignores_self_pairs_in_within():
    x = _positions(6, 2)
    adj = network.disk_adjacency(x, 0.8)
    with_diag = adj | np.eye(6, dtype=bool)
    a = sensing.physical_measurements(x, Streams(np.random.default_rng(0)), within=with_diag)
    b = sensing.physical_measurements(x, Streams(np.random.default_rng(0)), within=adj)
    for name in ("bearings", "power", "cos", "sin", "ranges"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_wrap_angle_early_return_agrees_with_the_shift_passes():
    rng = np.random.default_rng(3)
    inside = rng.uniform(-np.pi + 1e-9, np.pi - 1e-9, 50)
    out = sensing.wrap_angle(inside)
    assert np.array_equal(out, inside) and out is not inside
    edge = np.array([np.pi, -np.pi, 0.5])  # -pi is outside (-pi, pi]: the passes run
    assert np.array_equal(sensing.wrap_angle(edge), [np.pi, np.pi, 0.5])
    wide = np.array([3.5, -3.5, 7.0, -20.0])
    w = sensing.wrap_angle(wide)
    assert ((w > -np.pi) & (w <= np.pi)).all()
    assert np.allclose(np.cos(w), np.cos(wide)) and np.allclose(np.sin(w), np.sin(wide))
    assert sensing.wrap_angle(np.zeros(0)).shape == (0,)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_supervisor_single_run_pass_equals_the_batch_pass(seed):
    rng = np.random.default_rng(seed)
    n, dwell = 10, 30
    state1 = supervisor.init_supervisor_state((), n)
    stateb = supervisor.init_supervisor_state((1,), n)
    for _ in range(60):
        flags = rng.choice(np.array([0, 0, 0, 1, 2], np.int8), n)
        adj = rng.random((n, n)) < 0.4
        adj &= adj.T
        np.fill_diagonal(adj, False)
        state1, m1 = supervisor.supervise_kernel(dwell, state1, flags, adj)
        stateb, mb = supervisor.supervise_kernel(dwell, stateb, flags[None], adj[None])
        assert np.array_equal(m1, mb[0])
        assert np.array_equal(state1.own_age, stateb.own_age[0])
        assert np.array_equal(state1.known_age, stateb.known_age[0])
    assert (m1 != supervisor.P0).any()  # the flags made the tables live: the full pass ran


def test_detect_kernel_equals_detect_with_and_without_precomputed_ranges():
    n = 8
    cfg = team_step.TeamConfig()
    det_cfg = cfg.detection
    model = cfg.model
    state = detection.init_detector_state(det_cfg, (), n, dt=cfg.dt, model=model)
    rng = np.random.default_rng(4)
    x = _positions(n, 4)
    adj = network.disk_adjacency(x, 0.8)
    phys = sensing.physical_measurements(x, Streams(np.random.default_rng(9)), cfg.channel, within=adj)
    r = rng.normal(0.0, 0.05, (n, 2))
    stale = rng.random(n) < 0.3
    claimed = x + rng.normal(0.0, 0.02, (n, 2))
    s_inv = model.steady_state().S_inv
    kwargs = {"power": phys.power, "channel": cfg.channel, "directions": (phys.cos, phys.sin)}
    a_state, a = detection.detect(det_cfg, state, r, s_inv, stale, phys.bearings, claimed, adj, **kwargs)
    b_state, b = detection.detect_kernel(det_cfg, state, r, s_inv, stale, phys.bearings, claimed, adj, **kwargs)
    c_state, c = detection.detect_kernel(
        det_cfg, state, r, s_inv, stale, phys.bearings, claimed, adj, ranges=phys.ranges, **kwargs
    )
    for other, other_state in ((b, b_state), (c, c_state)):
        for name in ("z", "cusum", "bernoulli", "doa", "doa_evidence", "shift", "glr", "flag"):
            assert np.array_equal(getattr(a, name), getattr(other, name)), name
        assert np.array_equal(a_state.glr_sums, other_state.glr_sums)


def test_detect_still_refuses_an_s_inv_of_another_model():
    n = 4
    cfg = detection_config.DetectionConfig()
    state = detection.init_detector_state(cfg, (), n)
    x = _positions(n, 0)
    adj = network.disk_adjacency(x, 0.8)
    phys = sensing.physical_measurements(x, Streams(np.random.default_rng(0)), within=adj)
    with pytest.raises(ValueError, match="S_inv"):
        detection.detect(cfg, state, np.zeros((n, 2)), 2.0 * np.eye(2), np.zeros(n, bool), phys.bearings, x, adj)


def test_team_step_refuses_a_state_built_for_another_model():
    from resilient.method.model import LTIModel

    cfg = team_step.TeamConfig()
    other = team_step.TeamConfig(model=LTIModel.robotarium(r=4e-2))
    x0 = _positions(4, 0)
    state = team_step.init_team_state(other, x0)
    with pytest.raises(ValueError, match="another model"):
        team_step.team_step(cfg, state, x0, np.zeros(4, bool), x0, Streams(np.random.default_rng(0)))


@pytest.mark.parametrize("kind", ["deception", "dos", "hybrid"])
def test_attack_kernels_equal_the_checked_forms(kind):
    n, steps = 8, 200
    plan = scenarios.random_schedule(n, 0.5, kind, np.random.default_rng(2)).compile(n, TIME_STEP)
    s1, s2 = Streams(np.random.default_rng(7)), Streams(np.random.default_rng(7))
    a1 = attack_layer.init_attack_state(plan)
    a2 = attack_layer.init_attack_state(plan)
    rng = np.random.default_rng(1)
    for k in range(steps):
        y = rng.normal(size=(n, 2))
        u = rng.normal(size=(n, 2))
        ya1, st1, a1 = attack_layer.attack_measurements(plan, k, y, a1, s1)
        ya2, st2, a2 = attack_layer.attack_measurements_kernel(plan, k, y, a2, s2)
        assert np.array_equal(ya1, ya2) and np.array_equal(st1, st2)
        ua1, a1 = attack_layer.attack_commands(plan, k, u, a1, st1)
        ua2, a2 = attack_layer.attack_commands_kernel(u, a2, st2)
        assert np.array_equal(ua1, ua2)
        for f1, f2 in zip(a1, a2, strict=True):
            assert np.array_equal(f1, f2)


def test_measure_kernel_equals_measure():
    model = team_step.TeamConfig().model
    x = _positions(5, 3)
    a = sensing.measure(x, model, Streams(np.random.default_rng(2)))
    b = sensing.measure_kernel(x, *sensing.sensor_matrices(model), Streams(np.random.default_rng(2)))
    assert np.array_equal(a, b)


def test_network_kernels_equal_the_checked_forms():
    x = _positions(7, 6, batch=2)
    assert np.array_equal(network.disk_adjacency(x, 0.8), network.disk_adjacency_kernel(x, 0.8))
    adj = network.disk_adjacency(x, 0.8)
    rngs = [np.random.default_rng(1), np.random.default_rng(2)]
    rngs2 = [np.random.default_rng(1), np.random.default_rng(2)]
    a = network.deliver(adj, Streams(rngs), 0.3)
    b = network.deliver_kernel(adj, Streams(rngs2), 0.3)
    assert np.array_equal(a, b)
    lossless = network.deliver_kernel(adj, Streams(rngs2), 0.0)
    assert np.array_equal(lossless, adj) and lossless is not adj


def _reference_alpha(plan, k, u_atk, state):
    """The deception bias as computed before the selects were skipped: every select, every step."""
    dec_on, _ = plan.active(k)
    mag = plan.dec_low + (plan.dec_high - plan.dec_low) * u_atk[..., 0]
    ang = 2.0 * np.pi * u_atk[..., 1]
    fresh = mag[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    latch_now = dec_on & ~state.latched
    alpha_latched = np.where(latch_now[..., None], fresh, state.alpha)
    ramp = np.clip((k - plan.dec_start + 1) / plan.dec_ramp_steps, 0.0, 1.0)
    alpha = np.where((plan.dec_profile == 3)[..., None], fresh, alpha_latched)
    alpha = np.where((plan.dec_profile == 2)[..., None], alpha_latched * ramp[..., None], alpha)
    return np.where(dec_on[..., None], alpha, 0.0), alpha_latched, state.latched | latch_now


@pytest.mark.parametrize("batch", [None, 2])
def test_attack_kernel_matches_the_every_select_reference_for_every_profile(batch):
    n, steps = 6, 160
    schedule = AttackSchedule(
        (
            Deception((0,), start_s=0.5, end_s=2.0, profile="bias"),
            Deception((1, 2), start_s=1.0, end_s=3.5, profile="ramp", ramp_s=1.0),
            Deception((3,), start_s=2.0, end_s=4.0, profile="random"),
            DoS((4,), start_s=1.5, end_s=3.0, mu=0.7),
        )
    )
    single = schedule.compile(n, TIME_STEP)
    plan = single if batch is None else attack_plan.AttackPlan.stack([single] * batch)

    def generators():
        return np.random.default_rng(11) if batch is None else [np.random.default_rng(11 + b) for b in range(batch)]

    streams, mirror = Streams(generators()), Streams(generators())
    state = attack_layer.init_attack_state(plan)
    lead = () if batch is None else (batch,)
    y = np.random.default_rng(0).normal(size=lead + (n, 2))
    for k in range(steps):
        before = state
        y_a, stale, state = attack_layer.attack_measurements_kernel(plan, k, y, state, streams)
        u_atk = mirror.uniform("attack", (n, 2))
        u_dos = mirror.uniform("dos", (n,))
        alpha, alpha_latched, latched = _reference_alpha(plan, k, u_atk, before)
        y_d = y.copy()
        y_d[..., :2] += alpha
        _, dos_on = plan.active(k)
        p_stale = np.where(dos_on, 1.0 - (1.0 - plan.dos_mu) * (1.0 - plan.link_loss), plan.link_loss)
        want_stale = (u_dos < p_stale) & before.has_y
        assert np.array_equal(stale, want_stale)
        assert np.array_equal(y_a, np.where(want_stale[..., None], before.last_y, y_d))
        assert np.array_equal(state.alpha, alpha_latched) and np.array_equal(state.latched, latched)
    assert state.latched.any()
