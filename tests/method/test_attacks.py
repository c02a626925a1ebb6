"""Attack layer over arrays: windows, profiles, DoS, batching."""

import numpy as np
import pytest

from resilient.method.attacks import layer as attack_layer
from resilient.method.attacks import plan as attack_plan
from resilient.method.attacks.schedule import AttackSchedule, Deception, DoS
from resilient.method.streams import Streams

DT = 0.033


def _run(plan, steps, y_fn, rng_seed=0, batch=None):
    s = Streams(
        np.random.default_rng(rng_seed)
        if batch is None
        else [np.random.default_rng([rng_seed, b]) for b in range(batch)]
    )
    st = attack_layer.init_attack_state(plan)
    out, stale = [], []
    for k in range(steps):
        ya, sk, st = attack_layer.attack_measurements(plan, k, y_fn(k), st, s)
        out.append(ya)
        stale.append(sk)
    return np.array(out), np.array(stale)


def test_bias_inside_window_only_and_magnitude_bounds():
    sched = AttackSchedule((Deception((1, 3), start_s=1.0, end_s=2.0, magnitude=(0.3, 0.6)),))
    plan = sched.compile(5, DT)
    def y(k):
        return np.zeros((5, 2))

    ya, stale = _run(plan, 100, y)
    k0, k1 = int(np.ceil(1.0 / DT - 1e-9)), int(np.ceil(2.0 / DT - 1e-9))
    assert not stale.any()
    assert np.all(ya[:k0] == 0) and np.all(ya[k1:] == 0)
    assert np.all(ya[:, [0, 2, 4]] == 0)
    inside = ya[k0:k1][:, [1, 3]]
    mag = np.linalg.norm(inside, axis=-1)
    assert np.all((mag >= 0.3) & (mag <= 0.6))
    assert np.all(inside == inside[0])  # constant bias


def test_ramp_and_random_profiles():
    plan = AttackSchedule(
        (
            Deception((0,), 0.0, profile="ramp", magnitude=(0.5, 0.5), ramp_s=1.0),
            Deception((1,), 0.0, profile="random", magnitude=(0.1, 0.2)),
        )
    ).compile(2, DT)
    ya, _ = _run(plan, 80, lambda k: np.zeros((2, 2)))
    ramp = np.linalg.norm(ya[:, 0], axis=-1)
    assert np.all(np.diff(ramp[:30]) > 0) and np.allclose(ramp[40:], 0.5)
    rnd = ya[:, 1]
    assert np.all((np.linalg.norm(rnd, axis=-1) >= 0.1 - 1e-12) & (np.linalg.norm(rnd, axis=-1) <= 0.2 + 1e-12))
    assert len(np.unique(rnd[:, 0])) == 80


def test_dos_holds_last_delivered_sample_at_rate_mu():
    plan = AttackSchedule((DoS((0,), start_s=0.0, mu=0.6),)).compile(2, DT)
    ya, stale = _run(plan, 5000, lambda k: np.full((2, 2), float(k)))
    assert not stale[0].any()  # nothing delivered before: the first sample cannot be stale
    assert abs(stale[1:, 0].mean() - 0.6) < 0.03 and not stale[:, 1].any()
    for k in np.nonzero(stale[:, 0])[0]:
        np.testing.assert_array_equal(ya[k, 0], ya[k - 1, 0])
    fresh = ~stale[:, 0]
    np.testing.assert_array_equal(ya[fresh, 0, 0], np.arange(5000)[fresh])


def test_stale_commands_on_the_same_steps():
    plan = AttackSchedule((DoS((1,), 0.0, mu=0.5),)).compile(3, DT)
    s = Streams(np.random.default_rng(5))
    st = attack_layer.init_attack_state(plan)
    prev = None
    for k in range(200):
        _, stale, st = attack_layer.attack_measurements(plan, k, np.zeros((3, 2)), st, s)
        u = np.full((3, 2), float(k))
        ua, st = attack_layer.attack_commands(plan, k, u, st, stale)
        if stale[1] and prev is not None:
            np.testing.assert_array_equal(ua[1], prev[1])
        else:
            np.testing.assert_array_equal(ua[1], u[1])
        np.testing.assert_array_equal(ua[[0, 2]], u[[0, 2]])
        prev = ua


def test_hybrid_schedule_and_plan_queries():
    sched = AttackSchedule((Deception((0, 2), 3.0, 6.0), DoS((0, 2), 8.0)))
    plan = sched.compile(4, DT)
    assert sched.targets == (0, 2)
    assert plan.kind_of(0) == ("deception", "dos") and plan.kind_of(1) == ()
    np.testing.assert_array_equal(plan.attacked, [True, False, True, False])
    np.testing.assert_array_equal(plan.kind_at(int(4.0 / DT)), [1, 0, 1, 0])
    np.testing.assert_array_equal(plan.kind_at(int(9.0 / DT)), [2, 0, 2, 0])
    np.testing.assert_array_equal(plan.onset_step, [91, attack_plan.NEVER, 91, attack_plan.NEVER])


def test_batch_equals_single_runs_with_different_schedules():
    scheds = [
        AttackSchedule((Deception((0,), 0.5),)),
        AttackSchedule((DoS((1, 2), 0.2, mu=0.7),)),
        AttackSchedule(),
    ]
    plans = [s.compile(3, DT, link_loss=0.05) for s in scheds]
    big = attack_plan.AttackPlan.stack(plans)
    assert big.batch_shape == (3,)
    def y(k):
        return np.tile(np.arange(6.0).reshape(3, 2) * k, (3, 1, 1))

    yb, sb = _run(big, 60, y, batch=3)
    for b, p in enumerate(plans):
        s = Streams(np.random.default_rng([0, b]))
        st = attack_layer.init_attack_state(p)
        for k in range(60):
            ya, sk, st = attack_layer.attack_measurements(p, k, y(k)[b], st, s)
            np.testing.assert_array_equal(ya, yb[k, b])
            np.testing.assert_array_equal(sk, sb[k, b])
    assert big.take([2, 0]) == attack_plan.AttackPlan.stack([plans[2], plans[0]])
    assert big.run(1) == plans[1]


def test_errors_name_the_argument():
    with pytest.raises(ValueError, match="end_s"):
        Deception((0,), 2.0, 1.0)
    with pytest.raises(ValueError, match="profile"):
        Deception((0,), 0.0, profile="sine")
    with pytest.raises(ValueError, match="magnitude"):
        Deception((0,), 0.0, magnitude=(0.5, 0.2))
    with pytest.raises(TypeError, match="targets"):
        DoS("0", 0.0)
    with pytest.raises(ValueError, match="mu"):
        DoS((0,), 0.0, mu=0.0)
    with pytest.raises(ValueError, match="attacks"):
        AttackSchedule((DoS((0,), 0.0), DoS((0,), 5.0)))
    with pytest.raises(ValueError, match="targets"):
        AttackSchedule((DoS((5,), 0.0),)).compile(3)
    with pytest.raises(ValueError, match="link_loss"):
        AttackSchedule().compile(3, link_loss=1.0)
    plan = AttackSchedule().compile(3)
    st = attack_layer.init_attack_state(plan)
    with pytest.raises(ValueError, match="y"):
        attack_layer.attack_measurements(plan, 0, np.zeros((4, 2)), st, Streams(np.random.default_rng(0)))
    with pytest.raises(ValueError, match="plan"):
        attack_layer.attack_measurements(plan, 0, np.zeros((3, 2)), st, Streams([np.random.default_rng(0)]))
    with pytest.raises(ValueError, match="k"):
        attack_layer.attack_measurements(plan, -1, np.zeros((3, 2)), st, Streams(np.random.default_rng(0)))
