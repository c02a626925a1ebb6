"""The five attacks of issue 20: each one's effect on the link, its type in the metrics, its errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from resilient.method.attacks import layer
from resilient.method.attacks.custom import LinkAttack, UserDefined, stream_prefix
from resilient.method.attacks.link import Delay, Replay
from resilient.method.attacks.plan import AttackPlan, window_step
from resilient.method.attacks.schedule import AttackSchedule, Coordinated, Deception, DoS
from resilient.method.attacks.stealthy import Stealthy, stealthy_bound
from resilient.method.constants import KIND_DECEPTION, KIND_DOS
from resilient.method.detection.config import DetectionConfig
from resilient.method.detection.doa import doa_evidence
from resilient.method.metrics import DetectionTally, detection_outcome, open_kinds, open_kinds_from_windows
from resilient.method.streams import Streams

DT = 0.033


def _link(plan: AttackPlan, steps: int, y_of, u_of, streams: Streams, m: int = 2):
    """Every step's delivered samples, stale masks and delivered commands, ``(T, ..., N, ...)``."""
    state = layer.init_attack_state(plan, n_outputs=m)
    ys, stales, us = [], [], []
    for k in range(steps):
        y_a, stale, state = layer.attack_measurements(plan, k, y_of(k), state, streams)
        u_a, state = layer.attack_commands(plan, k, u_of(k), state, stale)
        ys.append(y_a)
        stales.append(stale)
        us.append(u_a)
    return np.array(ys), np.array(stales), np.array(us), state


def _ramp_inputs(n: int, lead: tuple[int, ...] = ()):
    """Samples and commands that differ at every step and robot (k, robot, axis all recoverable)."""
    base = np.arange(n)[:, None] * 1000.0 + np.array([0.0, 0.5])

    def y_of(k):
        return np.broadcast_to(base + k, lead + (n, 2)).copy()

    def u_of(k):
        return np.broadcast_to(-(base + k), lead + (n, 2)).copy()

    return y_of, u_of


# ---------------------------------------------------------------------------------------------------- delay


def test_fixed_delay_delivers_the_command_of_d_steps_earlier():
    n, d, onset = 3, 7, 1.0
    plan = AttackSchedule((Delay((1,), onset, end_s=3.0, steps=d),)).compile(n, DT)
    y_of, u_of = _ramp_inputs(n)
    ys, stale, us, _ = _link(plan, 120, y_of, u_of, Streams(np.random.default_rng(0)))
    k0, k1 = window_step(onset, DT), window_step(3.0, DT)
    for k in range(120):
        want = u_of(k - d)[1] if k0 <= k < k1 else u_of(k)[1]
        np.testing.assert_array_equal(us[k, 1], want)
    np.testing.assert_array_equal(us[:, [0, 2]], np.array([u_of(k) for k in range(120)])[:, [0, 2]])
    # The actuator-only delay leaves the samples alone: fresh, on time, not stale.
    assert not stale.any()
    np.testing.assert_array_equal(ys, np.array([y_of(k) for k in range(120)]))


def test_drawn_delays_are_per_robot_in_range_and_the_same_in_a_batch():
    n, low, high = 6, 2, 9
    schedule = AttackSchedule((Delay(tuple(range(n)), 0.5, steps=(low, high)),))
    single = schedule.compile(n, DT)
    y_of, u_of = _ramp_inputs(n)
    _, _, us, state = _link(single, 60, y_of, u_of, Streams(np.random.default_rng(4)))
    d = state.delay_steps
    assert ((d >= low) & (d <= high)).all() and len(set(d.tolist())) > 1  # drawn per robot
    k0 = window_step(0.5, DT)
    for k in range(k0, 60):
        for i in range(n):
            np.testing.assert_array_equal(us[k, i], u_of(k - d[i])[i])
    # In a batch beside a run without any delay, the run draws the same delays.
    other = AttackSchedule((Deception((0,), 0.2),)).compile(n, DT)
    batch = AttackPlan.stack([other, single])
    yb, ub = _ramp_inputs(n, (2,))
    _, _, _, bstate = _link(batch, 60, yb, ub, Streams([np.random.default_rng(9), np.random.default_rng(4)]))
    np.testing.assert_array_equal(bstate.delay_steps[1], d)


def test_measurement_delay_delivers_the_old_sample_marked_stale():
    n, d, onset = 2, 5, 0.5
    plan = AttackSchedule((Delay((0,), onset, steps=d, measurements=True),)).compile(n, DT)
    y_of, u_of = _ramp_inputs(n)
    ys, stale, us, _ = _link(plan, 80, y_of, u_of, Streams(np.random.default_rng(1)))
    k0 = window_step(onset, DT)
    assert not stale[:k0].any() and stale[k0:, 0].all() and not stale[:, 1].any()
    for k in range(k0, 80):
        np.testing.assert_array_equal(ys[k, 0], y_of(k - d)[0])  # the sample sent d steps ago
        np.testing.assert_array_equal(us[k, 0], u_of(k - d)[0])  # a stale-because-old sample holds no command


def test_delay_on_a_dos_link_holds_the_lost_packets_only():
    n = 2
    plan = AttackSchedule((Delay((0,), 0.0, steps=3), DoS((0,), 0.0, mu=0.5))).compile(n, DT)
    y_of, u_of = _ramp_inputs(n)
    ys, stale, us, _ = _link(plan, 200, y_of, u_of, Streams(np.random.default_rng(2)))
    assert 0.3 < stale[1:, 0].mean() < 0.7
    for k in range(4, 200):
        want = us[k - 1, 0] if stale[k, 0] else u_of(k - 3)[0]
        np.testing.assert_array_equal(us[k, 0], want)


# ---------------------------------------------------------------------------------------------------- replay


def test_replay_plays_the_recorded_window_back_in_a_loop():
    n, onset, record = 3, 2.0, 0.5
    plan = AttackSchedule((Replay((0, 2), onset, end_s=4.0, record_s=record),)).compile(n, DT)
    y_of, u_of = _ramp_inputs(n)
    ys, stale, _, _ = _link(plan, 150, y_of, u_of, Streams(np.random.default_rng(0)))
    k0, k1 = window_step(onset, DT), window_step(4.0, DT)
    rec0 = window_step(onset - record, DT)
    length = k0 - rec0
    recorded = ys[rec0:k0][:, [0, 2]]
    np.testing.assert_array_equal(recorded, np.array([y_of(k) for k in range(rec0, k0)])[:, [0, 2]])
    played = ys[k0:k1][:, [0, 2]]
    for j in range(k1 - k0):
        np.testing.assert_array_equal(played[j], recorded[j % length])  # the recording, looped
    assert (k1 - k0) > length  # the playback is longer than the recording: the loop was exercised
    np.testing.assert_array_equal(ys[k1:, 0], np.array([y_of(k) for k in range(k1, 150)])[:, 0])
    np.testing.assert_array_equal(ys[:, 1], np.array([y_of(k) for k in range(150)])[:, 1])
    assert not stale.any()  # sequence numbers are rewritten: a replayed sample looks fresh


def test_replay_keeps_the_heading_column_of_a_pose():
    plan = AttackSchedule((Replay((0,), 1.0, record_s=0.3),)).compile(1, DT)
    ys, _, _, _ = _link(plan, 60, lambda k: np.array([[k, 2.0 * k, 0.01 * k]]), lambda k: np.zeros((1, 2)),
                        Streams(np.random.default_rng(0)), m=3)
    k0 = window_step(1.0, DT)
    np.testing.assert_allclose(ys[k0:, 0, 2], 0.01 * np.arange(k0, 60))  # theta is now's; positions are replayed
    assert (ys[k0:, 0, 0] < k0).all()


# ---------------------------------------------------------------------------------------------------- stealthy


def test_stealthy_compiles_into_the_bounds_ramp():
    bound = stealthy_bound()
    # The default configuration's numbers (docs/detection.md): the GLR binds the rate, the DoA check the reach.
    assert bound.rate_m_per_step == pytest.approx(0.01115, abs=2e-5)
    assert bound.rate_cusum_m_per_step == pytest.approx(0.0200, abs=1e-4)
    assert bound.reach_m == pytest.approx(0.1129, abs=2e-4)
    plan = AttackSchedule((Stealthy((0,), 1.0),)).compile(2, DT)
    ys, _, _, _ = _link(plan, 80, lambda k: np.zeros((2, 2)), lambda k: np.zeros((2, 2)),
                        Streams(np.random.default_rng(3)))
    size = np.linalg.norm(ys[:, 0], axis=-1)
    k0 = window_step(1.0, DT)
    steps = int(np.ceil(bound.ramp_steps))
    np.testing.assert_allclose(np.diff(size[k0 : k0 + steps - 1]), bound.rate_m_per_step, rtol=1e-9)
    np.testing.assert_allclose(size[k0 + steps :], bound.reach_m, rtol=1e-12)
    assert (size[:k0] == 0).all() and (size <= bound.reach_m + 1e-12).all()
    half = AttackSchedule((Stealthy((0,), 1.0, fraction=0.5),)).compile(2, DT)
    assert half.dec_high[0] == pytest.approx(0.5 * bound.reach_m) and half.dec_ramp_steps[0] == pytest.approx(
        bound.ramp_steps)


def test_stealthy_bound_follows_the_detectors():
    base = stealthy_bound()
    looser = stealthy_bound(DetectionConfig(glr_threshold=52.0, cusum_bias=10.0, doa_bias=6.0))
    assert looser.rate_m_per_step > base.rate_m_per_step and looser.reach_m > base.reach_m
    finite = stealthy_bound(horizon_steps=300)  # a known end lets the CUSUMs use their thresholds
    assert finite.reach_m > base.reach_m and finite.rate_cusum_m_per_step > base.rate_cusum_m_per_step
    assert np.isnan(stealthy_bound(DetectionConfig(doa_model="legacy")).reach_m)
    with pytest.raises(ValueError, match="reach_m"):
        Stealthy((0,), 1.0, detection=DetectionConfig(doa_model="legacy"))
    Stealthy((0,), 1.0, detection=DetectionConfig(doa_model="legacy"), reach_m=0.1).ramp(DT)
    with pytest.raises(ValueError, match="fraction"):
        Stealthy((0,), 1.0, fraction=1.5)
    with pytest.raises(ValueError, match="horizon_steps"):
        stealthy_bound(horizon_steps=-1)


def _residual_detectors(magnitude: float, ramp_steps: float, runs: int, steps: int, onset: int):
    """The residual CUSUM and bias GLR of a robot whose samples carry a ramp bias (the filter's error loop)."""
    from resilient.method.detection.detectors import detect_kernel, init_detector_state
    from resilient.method.estimation import kalman_step
    from resilient.method.model import LTIModel

    model = LTIModel.robotarium()
    steady = model.steady_state()
    cfg = DetectionConfig(doa_threshold=1e12)  # residual detectors only: no neighbours here
    det = init_detector_state(cfg, (runs,), 1, model=model)
    rng = np.random.default_rng(0)
    x = np.zeros((runs, 1, 2))
    x_post = np.zeros((runs, 1, 2))
    ang = rng.uniform(0, 2 * np.pi, runs)
    d = np.stack([np.cos(ang), np.sin(ang)], -1)[:, None, :]
    cusum, glr, alarms, drift = np.zeros(steps), np.zeros(steps), np.zeros((runs, 1), bool), np.zeros(steps)
    no = np.zeros((runs, 1), bool)
    for k in range(steps):
        alpha = magnitude * np.clip((k - onset + 1) / ramp_steps, 0, 1) * d
        y = x + rng.normal(0, 0.1, x.shape) + alpha
        inn = kalman_step(steady, model, x_post, np.zeros_like(x), y, no)
        x_post = inn.x_post
        det, out = detect_kernel(cfg, det, inn.r, steady.S_inv, no, np.zeros((runs, 1, 1)), x_post,
                                 np.zeros((runs, 1, 1), bool))
        cusum[k], glr[k] = out.cusum.mean(), out.glr.mean()
        alarms |= out.alarm_cusum | out.alarm_glr
        drift[k] = np.linalg.norm(x_post - x, axis=-1).mean()
    return cusum, glr, alarms.mean(), drift


def test_stealthy_ramp_stays_under_the_thresholds_in_expectation_and_a_faster_one_is_caught():
    bound, cfg = stealthy_bound(), DetectionConfig()
    onset, steps, runs = 40, 240, 400
    cusum, glr, alarmed, drift = _residual_detectors(bound.reach_m, bound.ramp_steps, runs, steps, onset)
    # The estimate drifts by the reach, while the mean statistics stay well under their thresholds ...
    assert drift[onset + 60 :].mean() == pytest.approx(bound.reach_m, abs=0.01)
    assert cusum.max() < 0.25 * cfg.cusum_threshold and glr.max() < 0.5 * cfg.glr_threshold
    assert alarmed < 0.1
    # ... and a ramp four times as fast (to four times as far) is caught by the residual detectors alone.
    _, _, alarmed4, _ = _residual_detectors(4 * bound.reach_m, bound.ramp_steps, runs, steps, onset)
    assert alarmed4 > 0.9  # (its mean statistic is under the threshold only because every alarm resets it)


# ---------------------------------------------------------------------------------------------------- coordinated


def test_coordinated_liars_share_one_vector():
    n = 6
    plan = AttackSchedule((Coordinated((1, 3, 4), 0.5),)).compile(n, DT)
    ys, _, _, _ = _link(plan, 40, lambda k: np.zeros((n, 2)), lambda k: np.zeros((n, 2)),
                        Streams(np.random.default_rng(5)))
    k0 = window_step(0.5, DT)
    shift = ys[k0:, [1, 3, 4]]
    assert (shift == shift[:1, :1]).all()  # one vector, the same for every liar and step
    assert 0.3 <= np.linalg.norm(shift[0, 0]) <= 0.6
    assert (ys[:, [0, 2, 5]] == 0).all() and (ys[:k0] == 0).all()
    independent = AttackSchedule((Deception((1, 3, 4), 0.5),)).compile(n, DT)
    yi, _, _, _ = _link(independent, 40, lambda k: np.zeros((n, 2)), lambda k: np.zeros((n, 2)),
                        Streams(np.random.default_rng(5)))
    assert not np.allclose(yi[-1, 1], yi[-1, 3])


def test_coordinated_claims_agree_with_the_bearings_between_liars():
    rng = np.random.default_rng(0)
    cfg = DetectionConfig()
    n, draws = 5, 200
    g_coord, g_indep = [], []
    for _ in range(draws):
        x = rng.uniform(-0.5, 0.5, (n, 2))
        diff = x[None, :, :] - x[:, None, :]
        bearings = np.arctan2(diff[..., 1], diff[..., 0]) + rng.normal(0, cfg.doa_sigma_rad, (n, n))
        adj = ~np.eye(n, dtype=bool)  # the liars among themselves: every neighbour is a liar
        noise = rng.normal(0, 0.031, (n, 2))
        shift = rng.uniform(0.3, 0.6) * _unit(rng.uniform(0, 2 * np.pi))
        own = rng.uniform(0.3, 0.6, n)[:, None] * _unit(rng.uniform(0, 2 * np.pi, n))
        g_coord.append(doa_evidence(cfg, bearings, x + shift + noise, adj)[0])
        g_indep.append(doa_evidence(cfg, bearings, x + own + noise, adj)[0])
    g_coord, g_indep = np.array(g_coord), np.array(g_indep)
    # One common translation is consistent with every bearing between liars: no evidence (measured: none
    # in 1000 robot-draws), where liars with their own biases accuse each other (measured: a third of the
    # draws, mean evidence 2.1, above the DoA CUSUM's bias: it drifts to an alarm).
    assert (g_coord > 0).mean() < 0.01 and g_coord.mean() < 0.05
    assert (g_indep > 0).mean() > 0.2 and g_indep.mean() > cfg.doa_bias


def _unit(a: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


# ---------------------------------------------------------------------------------------------------- user-defined


@dataclasses.dataclass(frozen=True)
class _Scale(LinkAttack):
    """Scales positions by ``gain`` and adds its own noise; halves the commands; DoS-typed."""

    kind = KIND_DOS
    gain: float = 2.0

    def init_state(self, batch_shape, n_robots, n_outputs, n_inputs):
        return np.zeros(batch_shape + (n_robots,))

    def measurements(self, k, y, stale, active, state, streams):
        out = np.array(y, copy=True)
        out[..., :2] = self.gain * y[..., :2] + 1e-3 * streams.normal("noise", (y.shape[-2], 2))
        return out, stale, state + active

    def commands(self, k, u, active, state):
        return 0.5 * u, state


def test_user_attack_acts_in_its_window_only_and_keeps_its_state():
    n = 3
    plan = AttackSchedule((UserDefined(_Scale(), (2,), 0.5, end_s=1.0),)).compile(n, DT)
    y_of, u_of = _ramp_inputs(n)
    ys, _, us, state = _link(plan, 60, y_of, u_of, Streams(np.random.default_rng(0)))
    k0, k1 = window_step(0.5, DT), window_step(1.0, DT)
    on = np.zeros(60, bool)
    on[k0:k1] = True
    clean = np.array([y_of(k) for k in range(60)])
    np.testing.assert_allclose(ys[on, 2], 2 * clean[on, 2], atol=0.01)
    np.testing.assert_array_equal(ys[~on, 2], clean[~on, 2])
    np.testing.assert_array_equal(ys[:, :2], clean[:, :2])
    np.testing.assert_array_equal(us[on, 2], 0.5 * np.array([u_of(k) for k in range(60)])[on, 2])
    assert state.user[0].tolist() == [0, 0, k1 - k0]
    assert plan.kind.tolist() == [0, 0, KIND_DOS] and plan.kind_of(2) == ("user:_Scale",)
    assert stream_prefix(_Scale()) != stream_prefix(_Scale(gain=3.0)) and stream_prefix(_Scale()).startswith("user.")


def test_a_user_attack_that_breaks_the_protocol_is_named():
    class NotADataclass(LinkAttack):
        pass

    @dataclasses.dataclass(frozen=True)
    class BadKind(LinkAttack):
        kind = 3

    @dataclasses.dataclass(frozen=True)
    class BadShape(LinkAttack):
        def measurements(self, k, y, stale, active, state, streams):
            return y[..., :1], stale, state

    with pytest.raises(TypeError, match="attack: .*dataclass"):
        UserDefined(NotADataclass(), (0,), 0.0)
    with pytest.raises(ValueError, match="kind"):
        UserDefined(BadKind(), (0,), 0.0)
    with pytest.raises(TypeError, match="LinkAttack"):
        UserDefined(object(), (0,), 0.0)  # type: ignore[arg-type]
    plan = AttackSchedule((UserDefined(BadShape(), (0,), 0.0),)).compile(2, DT)
    state = layer.init_attack_state(plan)
    with pytest.raises(ValueError, match="BadShape.measurements"):
        layer.attack_measurements(plan, 0, np.zeros((2, 2)), state, Streams(np.random.default_rng(0)))


# ---------------------------------------------------------------------------------------------------- metrics


def test_each_attack_counts_as_its_type():
    n = 7
    schedule = AttackSchedule((
        Delay((0,), 1.0),
        Replay((1,), 1.0, record_s=0.5),
        Stealthy((2,), 1.0),
        Coordinated((3, 4), 1.0),
        UserDefined(_Scale(), (5,), 1.0),  # kind 2
    ))
    plan = schedule.compile(n, DT)
    want = [KIND_DOS, KIND_DECEPTION, KIND_DECEPTION, KIND_DECEPTION, KIND_DECEPTION, KIND_DOS, 0]
    assert plan.kind.tolist() == want
    assert [w[1] for w in schedule.windows()] == want[:6]
    k0, steps = window_step(1.0, DT), 90
    kinds = open_kinds(plan, steps)
    assert (kinds[:k0] == 0).all() and (kinds[k0:] == np.array(want)).all()
    np.testing.assert_array_equal(open_kinds_from_windows(np.array(schedule.windows()), n, steps, DT), kinds)
    # Flags: each robot flagged from k0 + 5 with its own type, except robot 2 (flagged DoS: wrong type).
    flags = np.zeros((steps, n), np.int8)
    flags[k0 + 5 :] = [KIND_DOS, 1, KIND_DOS, 1, 1, KIND_DOS, 0]
    out = detection_outcome(flags, kinds, DT)
    assert out.detected.tolist() == [True, True, False, True, True, True, False]
    assert out.wrong_type.tolist() == [False, False, True, False, False, False, False]
    np.testing.assert_allclose(out.delay_s[[0, 1, 3, 4, 5]], 5 * DT)
    assert out.false_alarms == 0
    tally = DetectionTally((n,), DT)
    for k in range(steps):
        tally.update(flags[k], plan.kind_at(k))
    assert tally.outcome().detected.tolist() == out.detected.tolist()
    assert plan.last_start_step == k0 and (plan.onset_step[:6] == k0).all()


def test_schedules_refuse_two_windows_of_one_family_and_name_the_arguments():
    with pytest.raises(ValueError, match="deception window"):
        AttackSchedule((Deception((0,), 1.0), Stealthy((0,), 2.0)))
    with pytest.raises(ValueError, match="delay window"):
        AttackSchedule((Delay((0,), 1.0), Delay((0,), 2.0)))
    AttackSchedule((Delay((0,), 1.0), DoS((0,), 1.0), Replay((0,), 1.0, record_s=0.5), Deception((0,), 1.0)))
    with pytest.raises(ValueError, match="steps"):
        Delay((0,), 1.0, steps=0)
    with pytest.raises(ValueError, match="steps"):
        Delay((0,), 1.0, steps=(5, 2))
    with pytest.raises(TypeError, match="measurements"):
        Delay((0,), 1.0, measurements=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="record_s"):
        Replay((0,), 1.0, record_s=2.0)
    with pytest.raises(ValueError, match="targets"):
        Coordinated((), 1.0)
    with pytest.raises(TypeError, match="attacks\\[0\\]"):
        AttackSchedule(("deception",))  # type: ignore[arg-type]


def test_a_plan_without_the_new_attacks_draws_only_the_two_streams():
    plan = AttackSchedule((Deception((0,), 0.1), DoS((1,), 0.1))).compile(3, DT)
    streams = Streams(np.random.default_rng(0))
    state = layer.init_attack_state(plan)
    for k in range(5):
        _, stale, state = layer.attack_measurements(plan, k, np.zeros((3, 2)), state, streams)
        layer.attack_commands(plan, k, np.zeros((3, 2)), state, stale)
    assert streams.names == ("attack", "dos")
    assert state.sent_u == () and state.delay_steps is None and state.recorded == ()


@pytest.mark.parametrize("kind", ["delay", "replay", "stealthy", "coordinated"])
def test_checked_and_kernel_forms_agree_for_the_new_kinds(kind):
    from resilient.method import scenarios

    n = 6
    plan = scenarios.random_schedule(n, 0.5, kind, np.random.default_rng(2), start_range_s=(0.5, 1.0)).compile(n, DT)
    s1, s2 = Streams(np.random.default_rng(7)), Streams(np.random.default_rng(7))
    a1, a2 = layer.init_attack_state(plan), layer.init_attack_state(plan)
    rng = np.random.default_rng(1)
    for k in range(80):
        y, u = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
        ya1, st1, a1 = layer.attack_measurements(plan, k, y, a1, s1)
        ya2, st2, a2 = layer.attack_measurements_kernel(plan, k, y, a2, s2)
        assert np.array_equal(ya1, ya2) and np.array_equal(st1, st2)
        ua1, a1 = layer.attack_commands(plan, k, u, a1, st1)
        ua2, a2 = layer.attack_commands_kernel(u, a2, st2)
        assert np.array_equal(ua1, ua2)
    assert plan.attacked.sum() == 3


def test_different_user_attacks_in_one_batch_give_each_run_its_numbers_alone():
    n = 3
    plans = [AttackSchedule((UserDefined(_Scale(gain=g), (1,), 0.2),)).compile(n, DT) for g in (2.0, 3.0)]
    plans.append(AttackSchedule().compile(n, DT))
    batch = AttackPlan.stack(plans)
    assert batch.user_attacks == (_Scale(gain=2.0), _Scale(gain=3.0)) and batch.usr_index[:, 1].tolist() == [0, 1, -1]
    assert batch.take([1]).run(0).kind.tolist() == [0, KIND_DOS, 0]
    y_of, u_of = _ramp_inputs(n, (3,))
    yb, _, ub, _ = _link(batch, 40, y_of, u_of, Streams([np.random.default_rng(b) for b in range(3)]))
    for b, plan in enumerate(plans):
        y1, u1 = _ramp_inputs(n)
        ys, _, us, _ = _link(plan, 40, y1, u1, Streams(np.random.default_rng(b)))
        np.testing.assert_array_equal(ys, yb[:, b])
        np.testing.assert_array_equal(us, ub[:, b])
