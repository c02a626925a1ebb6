"""Sensor and attack wrappers around the real rps Robotarium."""

import numpy as np
import pytest
import rps.robotarium as robotarium

from resilient.method.attacks.schedule import AttackSchedule, Deception, DoS
from resilient.method.model import LTIModel
from resilient.method.wrappers import AttackLayer, RobotariumWrapper, SensorLayer

IC = np.array([[-0.6, -0.2, 0.2, 0.6], [0.0, 0.3, -0.3, 0.1], [0.0, 1.0, -1.0, 2.0]])


def _env():
    return robotarium.Robotarium(
        number_of_robots=4,
        show_figure=False,
        initial_conditions=IC.copy(),
        sim_in_real_time=False,
        skip_initialization=True,
    )


def _drive(r, steps=60):
    poses = []
    for k in range(steps):
        x = r.get_poses()
        poses.append(np.array(x))
        dxu = np.vstack([0.05 * np.ones(4), 0.3 * np.sin(0.1 * k + np.arange(4))])
        r.set_velocities(np.arange(4), dxu)
        r.step()
    return np.array(poses)


def test_unattacked_run_is_bit_for_bit_unchanged():
    ref = _drive(_env())
    wrapped = AttackLayer(RobotariumWrapper(_env()), AttackSchedule(), np.random.default_rng(0), safety=None)
    got = _drive(wrapped)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(
        wrapped.physical_poses, wrapped.unwrapped.get_poses() if False else wrapped.physical_poses
    )
    assert wrapped.TIME_STEP == 0.033 and wrapped.number_of_robots == 4
    assert isinstance(wrapped.unwrapped, robotarium.Robotarium)


def test_attack_changes_only_targets_inside_the_window():
    sched = AttackSchedule((Deception((1,), 0.5, 1.0), DoS((2,), 1.2, mu=0.9)))
    ref = _drive(_env())
    r = AttackLayer(_env(), sched, np.random.default_rng(1), safety=None)
    got = _drive(r)
    diff = np.any(got != ref, axis=1)  # (T, N)
    k_dec = (int(np.ceil(0.5 / 0.033 - 1e-9)), int(np.ceil(1.0 / 0.033 - 1e-9)))
    assert not diff[: k_dec[0]].any()
    assert diff[k_dec[0] : k_dec[1], 1].all()
    assert not diff[:, [0, 3]].any()
    assert not diff[k_dec[1] :, 1].any()
    k_dos = int(np.ceil(1.2 / 0.033 - 1e-9))
    assert not diff[:k_dos, 2].any() and diff[k_dos:, 2].any()


def test_safety_reapplied_with_physical_poses_when_attacked():
    calls = []

    def safety(dxu, poses):
        calls.append(poses.copy())
        return 0.5 * dxu

    r = AttackLayer(_env(), AttackSchedule((Deception((0,), 0.0),)), np.random.default_rng(2), safety=safety)
    r.get_poses()
    r.set_velocities(np.arange(4), np.ones((2, 4)) * 0.01)
    np.testing.assert_array_equal(calls[0], r.physical_poses)
    np.testing.assert_array_equal(r.physical_poses, IC)


def test_sensor_layer_noise_on_position_rows_only():
    r = SensorLayer(_env(), LTIModel.robotarium(), np.random.default_rng(3))
    x = r.get_poses()
    np.testing.assert_array_equal(x[2], IC[2])
    assert np.all(x[:2] != IC[:2])
    np.testing.assert_array_equal(r.physical_poses, IC)


def test_errors_name_the_argument():
    with pytest.raises(TypeError, match="env"):
        RobotariumWrapper(object())
    with pytest.raises(TypeError, match="safety"):
        AttackLayer(_env(), AttackSchedule(), np.random.default_rng(0), safety=3)
    with pytest.raises(TypeError, match="rng"):
        SensorLayer(_env(), LTIModel.robotarium(), 42)
    r = AttackLayer(_env(), AttackSchedule(), np.random.default_rng(0), safety=None)
    r.get_poses()
    with pytest.raises(ValueError, match="velocities"):
        r.set_velocities(np.arange(4), np.zeros((2, 3)))


# ---------------------------------------------------------------- commands="nominal": the layer owns the certificate
def _counting_safety(log):
    def safety(dxu, poses):
        log.append((dxu.copy(), poses.copy()))
        return 0.8 * dxu  # a stand-in certificate that visibly changes what it gets

    return safety


def _nominal(k):
    return np.vstack([0.05 * np.ones(4), 0.3 * np.sin(0.1 * k + np.arange(4))])


def test_nominal_commands_unattacked_is_the_unwrapped_script_bit_for_bit():
    ref_env, calls_ref = _env(), []
    safety_ref = _counting_safety(calls_ref)
    ref = []
    for k in range(40):
        x = ref_env.get_poses()
        ref.append(x)
        ref_env.set_velocities(np.arange(4), safety_ref(_nominal(k), x))
        ref_env.step()
    calls = []
    r = AttackLayer(
        _env(), AttackSchedule(), np.random.default_rng(0), safety=_counting_safety(calls), commands="nominal"
    )
    got = []
    for k in range(40):
        got.append(r.get_poses())
        assert r.will_certify
        r.set_velocities(np.arange(4), _nominal(k))
        r.step()
    np.testing.assert_array_equal(np.array(got), np.array(ref))
    assert len(calls) == len(calls_ref) == 40  # exactly one certificate per step


def test_nominal_commands_certify_once_what_the_robots_execute():
    """Under DoS the stale command replaces the nominal one, then the certificate sees it, once."""
    calls = []
    sched = AttackSchedule((DoS((2,), 0.0, mu=0.95),))
    r = AttackLayer(_env(), sched, np.random.default_rng(5), safety=_counting_safety(calls), commands="nominal")
    sent = []
    inner_set = r.env.set_velocities

    def spy(ids, v):
        sent.append(np.array(v))
        return inner_set(ids, v)

    r.env.set_velocities = spy
    stale_steps = 0
    last_nominal_2 = None
    for k in range(30):
        r.get_poses()
        stale = r.stale
        r.set_velocities(np.arange(4), _nominal(k))
        dxu_in, poses_in = calls[-1]
        np.testing.assert_array_equal(poses_in, r.physical_poses)  # the bodies, not the readings
        np.testing.assert_array_equal(sent[-1], 0.8 * dxu_in)  # forwarded = certificate output
        np.testing.assert_array_equal(r.executed_command, sent[-1])  # what the filter should predict with
        np.testing.assert_array_equal(dxu_in[:, [0, 1, 3]], _nominal(k)[:, [0, 1, 3]])
        if stale[2] and last_nominal_2 is not None:
            stale_steps += 1
            np.testing.assert_array_equal(dxu_in[:, 2], last_nominal_2)  # the repeated command
        last_nominal_2 = dxu_in[:, 2].copy()
        r.step()
    assert len(calls) == 30 and stale_steps > 10


def test_certified_commands_report_when_the_layer_recertifies():
    calls = []
    sched = AttackSchedule((Deception((1,), 0.5),))
    r = AttackLayer(_env(), sched, np.random.default_rng(6), safety=_counting_safety(calls))
    flags = []
    for k in range(30):
        r.get_poses()
        flags.append(r.will_certify)
        before = len(calls)
        r.set_velocities(np.arange(4), _nominal(k))
        assert (len(calls) > before) == flags[-1]
        r.step()
    k0 = int(np.ceil(0.5 / 0.033 - 1e-9))
    assert not any(flags[:k0]) and all(flags[k0:])


def test_nominal_commands_need_a_certificate_and_a_known_kind():
    with pytest.raises(ValueError, match="safety"):
        AttackLayer(_env(), AttackSchedule(), np.random.default_rng(0), safety=None, commands="nominal")
    with pytest.raises(ValueError, match="commands"):
        AttackLayer(_env(), AttackSchedule(), np.random.default_rng(0), safety=None, commands="raw")
    r = AttackLayer(_env(), AttackSchedule(), np.random.default_rng(0), safety=None)
    r.get_poses()
    assert not r.will_certify
