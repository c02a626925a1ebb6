"""Behaviour of rps.robotarium.Robotarium: arguments, call order, set_velocities, dynamics, validation, sensors,
debug text, report, start-up, and facts measured side by side with the official simulator V2.

Literal expected values in the ``official`` tests were measured by running the official simulator (commit
b23069e, numpy 2.2.6, cvxopt 1.3.2) on the same calls and seeds; everything else is a property.
"""

import json
import random
import warnings

import numpy as np
import pytest
import rps.robotarium as robotarium
from rps._quantiles import linear_quantile
from rps.errors import ArgumentError, CallOrderError, LegacyNameWarning, NonFiniteVelocityError

OK = "No errors or warnings in your simulation!  Your script will run on the Robotarium!"
WARN = "No hard errors detected, your script will run on the Robotarium!"
ERR = "Errors detected, your script will NOT run on the Robotarium!"
START = ["Initializing {n} robots to initial conditions...", "At initial conditions... Starting Experiment"]


def run(r, dxu, steps):
    n = r.number_of_robots
    for _ in range(steps):
        r.get_poses()
        r.set_velocities(np.arange(n), dxu)
        r.step()


def seed(s):
    np.random.seed(s)
    random.seed(s)


# ---------------------------------------------------------------- arguments
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"number_of_robots": 51}, "number_of_robots"),
        ({"number_of_robots": 2.0}, "number_of_robots"),
        ({"number_of_robots": True}, "number_of_robots"),
        ({"number_of_robots": 2, "show_figure": 1}, "show_figure"),
        ({"number_of_robots": 2, "sim_in_real_time": "yes"}, "sim_in_real_time"),
        ({"number_of_robots": 2, "use_distance_sensors": None}, "use_distance_sensors"),
        ({"number_of_robots": 2, "initial_conditions": [[0, 0], [0, 0], [0, 0]]}, "initial_conditions"),
        ({"number_of_robots": 2, "initial_conditions": np.zeros((2, 2))}, "initial_conditions"),
        ({"number_of_robots": 3, "initial_conditions": np.zeros((3, 2))}, "initial_conditions"),
        ({"number_of_robots": 1, "initial_conditions": np.array([[5.0], [0.0], [0.0]])}, "initial_conditions"),
        ({"number_of_robots": 1, "initial_conditions": np.array([[np.nan], [0.0], [0.0]])}, "initial_conditions"),
        ({"number_of_robots": 1, "obstacles": np.zeros((2, 2))}, "obstacles"),
        ({"number_of_robots": 1, "numer_of_robots": 1}, "numer_of_robots"),
        ({}, "number_of_robots"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs, name):
    state = np.random.get_state()[1].copy(), random.getstate()
    with pytest.raises(ArgumentError, match=name) as info:
        robotarium.Robotarium(skip_initialization=True, **kwargs)
    assert isinstance(info.value, AssertionError)
    # Checked before anything is drawn.
    assert np.array_equal(np.random.get_state()[1], state[0]) and random.getstate() == state[1]


def test_unknown_keyword_suggests_the_right_one():
    with pytest.raises(ArgumentError, match="did you mean 'show_figure'"):
        robotarium.Robotarium(number_of_robots=1, show_figures=True)


def test_number_of_robots_default_comes_from_initial_conditions():
    ic = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]])
    r = robotarium.Robotarium(initial_conditions=ic, skip_initialization=True)
    assert r.number_of_robots == 2


def test_initial_conditions_are_kept_as_given(make_r):
    # Integers become floats; headings are not wrapped (the official copies them as they are).
    ic = np.array([[0, 1], [0, 0], [0, 5]])
    r = make_r(poses=ic)
    x = r.get_poses()
    assert x.dtype == np.float64
    np.testing.assert_array_equal(x, [[0, 1], [0, 0], [0, 5]])


def test_v1_positional_call_warns_once_and_maps_arguments():
    ic = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]])
    with pytest.warns(LegacyNameWarning, match="positional"):
        r = robotarium.Robotarium(2, False, False, ic, skip_initialization=True)
    assert r._requested == {"show_figure": False, "sim_in_real_time": False}
    np.testing.assert_allclose(r.initial_conditions, ic)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LegacyNameWarning)
        robotarium.Robotarium(2, False, True, ic, skip_initialization=True)


# ---------------------------------------------------------------- call order
def test_get_poses_and_step_must_alternate(make_r):
    r = make_r(2)
    with pytest.raises(CallOrderError, match="step"):
        r.step()
    x = r.get_poses()
    assert x.shape == (3, 2) and x.dtype == np.float64
    with pytest.raises(CallOrderError, match="get_poses"):
        r.get_poses()
    r.step()
    with pytest.raises(CallOrderError):
        r.step()
    assert isinstance(CallOrderError("x"), AssertionError)


def test_get_poses_returns_a_copy(make_r):
    r = make_r(2)
    x = r.get_poses()
    x[:] = 99.0
    r.step()
    assert np.all(np.abs(r.get_poses()) < 2)


# ---------------------------------------------------------------- set_velocities
def test_set_velocities_takes_what_numpy_indexing_takes(make_r):
    r = make_r(4)
    r.set_velocities(np.arange(4), np.array([[0.1], [0.2]]))  # one column broadcast to all
    np.testing.assert_array_equal(r._velocities, [[0.1] * 4, [0.2] * 4])
    r.set_velocities([-1, 0], np.array([[0.05, 0.02], [0.1, 0.3]]))  # negative ids
    np.testing.assert_array_equal(r._velocities[:, [3, 0]], [[0.05, 0.02], [0.1, 0.3]])
    r.set_velocities([1, 1], np.array([[0.05, 0.07], [0.1, 0.3]]))  # repeated: the last one wins
    np.testing.assert_array_equal(r._velocities[:, 1], [0.07, 0.3])
    r.set_velocities(np.array([True, False, True, False]), np.array([[0.01, 0.03], [0.0, 0.3]]))  # a mask
    np.testing.assert_array_equal(r._velocities[:, [0, 2]], [[0.01, 0.03], [0.0, 0.3]])
    r.set_velocities(np.arange(2), np.zeros((2, 2), dtype=int))
    assert r._velocities.dtype == np.float64 and not r._velocities[:, :2].any()


def test_set_velocities_extras_and_errors(make_r):
    r = make_r(3)
    r.set_velocities(0, np.array([0.05, 0.0]))  # ours: a flat pair for one id
    r.set_velocities(2, np.array([[0.1], [0.0]]))  # ours: one id, 2 x 1
    np.testing.assert_array_equal(r._velocities, [[0.05, 0, 0.1], [0, 0, 0]])
    with pytest.raises(ArgumentError, match="velocities"):
        r.set_velocities(np.arange(4), np.zeros((2, 4)))  # more columns than robots
    with pytest.raises(ArgumentError, match="velocities"):
        r.set_velocities(np.arange(3), np.zeros((2, 2)))
    with pytest.raises(ArgumentError, match="velocities"):
        r.set_velocities(np.arange(3), [[0, 0, 0], [0, 0, 0]])
    with pytest.raises(ArgumentError, match="ids"):
        r.set_velocities([3], np.zeros((2, 1)))
    with pytest.raises(ArgumentError, match="ids"):
        r.set_velocities(np.array([0.0]), np.zeros((2, 1)))
    np.testing.assert_array_equal(r._velocities, [[0.05, 0, 0.1], [0, 0, 0]])  # a refused call changes nothing


def test_nonfinite_velocity_names_robot_and_step(make_r):
    r = make_r(3)
    run(r, np.zeros((2, 3)), 4)
    with pytest.raises(NonFiniteVelocityError, match=r"robot 1 at step 4"):
        r.set_velocities(np.arange(3), np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]]))
    with pytest.raises(NonFiniteVelocityError, match="robot 2"):
        r.set_velocities([-1], np.array([[0.0], [np.inf]]))
    assert np.isfinite(r._velocities).all()


# ---------------------------------------------------------------- dynamics
def _wheels(r, dxu):
    return r._uni_to_diff(np.asarray(dxu, dtype=float))


def test_euler_step_and_heading_wrap(make_r):
    r = make_r(poses=np.array([[0.0], [0.0], [np.pi - 0.01]]))
    r.get_poses()
    r.set_velocities([0], np.array([[0.1], [1.0]]))
    r.step()
    x = r.get_poses()
    v = r._velocities[:, 0]  # the thresholded command: the wheel round trip rounds
    dt = r.TIME_STEP
    assert v == pytest.approx([0.1, 1.0], rel=1e-14)
    np.testing.assert_array_equal(x[:2, 0], [dt * v[0] * np.cos(np.pi - 0.01), dt * v[0] * np.sin(np.pi - 0.01)])
    h = np.pi - 0.01 + dt * v[1]
    assert x[2, 0] == np.arctan2(np.sin(h), np.cos(h))
    assert -np.pi < x[2, 0] <= np.pi


def test_thresholding_clips_each_wheel_and_persists(make_r):
    r = make_r(poses=np.zeros((3, 1)))
    r.get_poses()
    r.set_velocities([0], np.array([[0.5], [0.0]]))  # 31.25 rad/s per wheel, over 12.5
    r.step()
    assert r._velocities[0, 0] == pytest.approx(r.MAX_LINEAR_VELOCITY, rel=1e-12)  # kept for the next steps
    x = r.get_poses()
    assert x[0, 0] == pytest.approx(r.TIME_STEP * r.MAX_LINEAR_VELOCITY, rel=1e-12)
    r.step()  # no new command: the thresholded one drives on
    assert r.get_poses()[0, 0] == pytest.approx(2 * r.TIME_STEP * r.MAX_LINEAR_VELOCITY, rel=1e-12)
    assert r._errors["exceeded_actuator_limits"] >= 1
    r.set_velocities([0], np.array([[0.0], [50.0]]))  # spinning: each wheel clipped, a pure turn stays one
    r.step()
    omega_max = 2 * r.WHEEL_RADIUS * r.MAX_WHEEL_VELOCITY / r.BASE_LENGTH
    assert r._velocities[1, 0] == pytest.approx(omega_max, rel=1e-12)
    assert omega_max == pytest.approx(r.MAX_ANGULAR_VELOCITY)


def test_actuator_limit_has_no_tolerance(make_r):
    r = make_r(poses=np.zeros((3, 1)))
    v = r.MAX_LINEAR_VELOCITY
    while np.abs(_wheels(r, [[v], [0.0]])).max() <= r.MAX_WHEEL_VELOCITY:
        v = np.nextafter(v, 1.0)
    r.get_poses()
    r.set_velocities([0], np.array([[v], [0.0]]))  # the first command whose wheels exceed the limit, by rounding
    r.step()
    assert r._errors == {"exceeded_actuator_limits": 1}


# ---------------------------------------------------------------- validation tallies
def test_errors_dict_gets_a_key_on_its_first_count(make_r):
    r = make_r(2)
    run(r, np.zeros((2, 2)), 3)
    assert r._errors == {}
    assert r.validation_report()["errors"] == dict.fromkeys(
        ("robots_too_close", "robots_outside_boundaries", "exceeded_actuator_limits"), 0
    )


def test_collision_counts_once_per_pair_per_step(make_r):
    # Three robots 0.1 m apart on a line facing +x: pairs (0,1), (1,2) collide; (0,2) 0.2 m apart does not.
    poses = np.array([[0.0, 0.1, 0.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    r = make_r(poses=poses)
    run(r, np.zeros((2, 3)), 5)
    rep = r.validation_report()
    assert r._errors == {"robots_too_close": 10}
    assert rep["first_error_step"]["robots_too_close"] == 0
    assert rep["verdict"] == "errors"


def test_collision_distance_equal_to_the_diameter_counts(make_r):
    d = robotarium.Robotarium.COLLISION_DIAMETER
    x1 = d
    while (x1 + 0.025) - 0.025 != d:  # collision centres exactly one diameter apart
        x1 = np.nextafter(x1, 1.0)
    r = make_r(poses=np.array([[0.0, x1], [0.0, 0.0], [0.0, 0.0]]))
    run(r, np.zeros((2, 2)), 1)
    assert r._errors == {"robots_too_close": 1}
    r = make_r(poses=np.array([[0.0, np.nextafter(x1 + 1e-15, 1.0)], [0.0, 0.0], [0.0, 0.0]]))
    run(r, np.zeros((2, 2)), 1)
    assert r._errors == {}


def test_collision_uses_offset_circle_centres(make_r):
    # Centres 0.15 m apart, facing each other: collision circles (0.025 m ahead) are 0.10 m apart -> collision.
    r = make_r(poses=np.array([[0.0, 0.15], [0.0, 0.0], [0.0, np.pi]]))
    run(r, np.zeros((2, 2)), 1)
    assert r._errors == {"robots_too_close": 1}
    # Back to back: circles 0.20 m apart -> no collision.
    r = make_r(poses=np.array([[0.0, 0.15], [0.0, 0.0], [np.pi, 0.0]]))
    run(r, np.zeros((2, 2)), 1)
    assert r._errors == {}


def test_boundary_counts_once_per_step(make_r):
    # Two robots at the right wall driving out: counted once per step however many are outside.
    r = make_r(poses=np.array([[1.59, 1.59], [0.5, -0.5], [0.0, 0.0]]))
    run(r, np.array([[0.1, 0.1], [0.0, 0.0]]), 10)
    rep = r.validation_report()
    # x after k steps: 1.59 + 0.0033 k > 1.6 from k = 4 on; validation sees the pose before each step: steps 4..9.
    assert r._errors == {"robots_outside_boundaries": 6}
    assert rep["first_error_step"]["robots_outside_boundaries"] == 4


# ---------------------------------------------------------------- sensors
def test_each_step_draws_twelve_normals_per_robot(make_r):
    r = make_r(4)
    x = r.get_poses()
    state = np.random.get_state()
    r.set_velocities(np.arange(4), np.array([[0.1], [0.5]]))
    r.step()
    after = np.random.rand()
    np.random.set_state(state)
    np.random.randn(12 * 4)  # encoders 2N, accelerometer 3N, gyro 3N, magnetometer 3N, orientation N
    assert np.random.rand() == after
    assert x.shape == (3, 4)


def test_sensor_models_follow_the_official_formulas(make_r):
    r = make_r(poses=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, np.pi / 2]]))
    np.random.seed(5)
    run(r, np.array([[0.1, 0.0], [0.0, 1.0]]), 1)
    np.random.seed(5)
    noise = np.random.randn(12 * 2)
    enc, acc, gyro, mag, ori = np.split(noise, np.cumsum([4, 6, 6, 6]))
    v = r._velocities
    wheels = r._uni_to_diff(v)
    delta = wheels * r.TIME_STEP * 28 * 100.37 / (2 * np.pi)
    expected_enc = np.round(delta + 0.25 * np.sqrt(np.maximum(np.abs(delta), 1.0)) * enc.reshape(2, 2))
    np.testing.assert_array_equal(r.get_encoders(), expected_enc.astype(np.int32))
    assert r.get_encoders().dtype == np.int32
    imu = r.IMU_ORIENTATION
    w2 = v[1] ** 2
    clean = np.vstack((-w2 * imu[0], -w2 * imu[1], [-9.81, -9.81]))  # the change of command is zero here, as there
    np.testing.assert_allclose(r.get_accelerations(), clean + r.ACCELEROMETER_NOISE_STDS[:, None] * acc.reshape(3, 2))
    np.testing.assert_allclose(
        r.get_gyros(), np.vstack(([0, 0], [0, 0], v[1])) + r.GYRO_NOISE_STDS[:, None] * gyro.reshape(3, 2)
    )
    th = r.get_poses()[2]
    field = np.vstack((6.0712 * np.cos(th), -6.0712 * np.sin(th), [-39.8594, -39.8594]))
    np.testing.assert_allclose(r.get_magnetic_fields(), field + r.MAGNETOMETER_NOISE_STDS[:, None] * mag.reshape(3, 2))
    np.testing.assert_allclose(r.get_orientations(), np.mod(np.degrees(th) + 0.31083 * ori, 360.0))
    # Reading twice gives the same values (the draws happen in step()).
    np.testing.assert_array_equal(r.get_gyros(), r.get_gyros())


def test_sensor_methods_are_public_and_draw(make_r):
    r = make_r(2)
    before = r.get_gyros()
    state = np.random.get_state()
    r.simulate_gyros()
    assert not np.array_equal(r.get_gyros(), before)
    np.random.set_state(state)
    np.random.randn(3, 2)
    after = np.random.rand()
    np.random.set_state(state)
    r.simulate_gyros()
    assert np.random.rand() == after
    for name in (
        "simulate_encoder_readings",
        "simulate_accelerations",
        "simulate_magnetometers",
        "simulate_orientations",
    ):
        getattr(r, name)()


def test_distances_and_endpoints(make_r):
    wall = np.array([[[-1.5, 0.3], [1.5, 0.3]]])
    r = make_r(poses=np.array([[0.0], [0.0], [np.pi / 2]]), use_distance_sensors=True, obstacles=wall)
    assert np.isnan(r.get_distances()).all()  # NaN until the first step
    np.random.seed(0)
    run(r, np.zeros((2, 1)), 1)
    d, e = r.get_distances(), r.get_distance_endpoints()
    assert d.shape == (7, 1) and e.shape == (2, 7, 1)
    hit = d[:, 0] >= 0
    assert hit[3] and (~hit[[0, 6]]).all()  # the front sensor sees the wall, the rear ones see nothing
    np.testing.assert_array_equal(np.isnan(e[0, :, 0]), ~hit)
    assert e[1, 3, 0] == pytest.approx(0.3, abs=0.05)


# ---------------------------------------------------------------- debug text and report
def _debug_text(r, capsys):
    capsys.readouterr()
    r.debug()
    return capsys.readouterr().out


def test_debug_ok_text(make_r, capsys):
    r = make_r(2)
    run(r, np.zeros((2, 2)), 4)
    assert _debug_text(r, capsys) == (
        "Your simulation took approximately 0.13 real seconds to execute.\n\n" + OK + "\n\n"
    )


def test_debug_warning_text(make_r, capsys):
    r = make_r(poses=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]]))
    run(r, np.array([[0.0, 0.0], [5.0, 0.0]]), 3)
    run(r, np.zeros((2, 2)), 7)
    assert _debug_text(r, capsys) == (
        "Your simulation took approximately 0.33 real seconds to execute.\n\n" + WARN + "\n\n"
        "WARNING: 3 out of 10 (~30%) timesteps had velocity command(s) exceed actuator limits.\n"
        "         A large percentage of exceeded actuator commands will cause noticeable\n"
        "         differences between this simulation and the physical Robotarium.\n"
    )


def test_debug_error_text(make_r, capsys):
    r = make_r(poses=np.array([[0.0, 0.1, 1.59], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    run(r, np.array([[0.0, 0.0, 0.1], [5.0, 0.0, 0.0]]), 6)
    text = _debug_text(r, capsys)
    assert r._errors == {"robots_too_close": 6, "robots_outside_boundaries": 2, "exceeded_actuator_limits": 6}
    assert text == (
        "Your simulation took approximately 0.20 real seconds to execute.\n\n" + ERR + "\n\n"
        "Errors:\n"
        "\t Simulation had 6 time steps where robots were too close (potential collision).\n"
        "\t Simulation had 2 time steps where robots were outside boundaries.\n"
        "\nPlease fix the noted errors in your simulation; otherwise, your experiment will be rejected.\n"
    )
    assert r.validation_report()["verdict"] == "errors"
    assert _debug_text(r, capsys) == text  # debug() changes no tally


def test_report_keys_and_json(make_r):
    r = make_r(3)
    run(r, np.zeros((2, 3)), 7)
    rep = r.validation_report()
    assert set(rep) >= {
        "n_robots",
        "iterations",
        "duration_s",
        "total_iterations",
        "debug_duration_s",
        "verdict",
        "errors",
        "actuator_limit_fraction",
        "first_error_step",
        "wall_time_s",
        "step_compute_s",
        "startup",
        "rps",
        "rps_version",
    }
    assert rep["n_robots"] == 3 and rep["iterations"] == 7 and rep["total_iterations"] == 7
    assert rep["duration_s"] == pytest.approx(7 * 0.033)
    assert rep["startup"] == {
        "steps": 0, "wall_time_s": 0.0, "robots_placed_directly": [], "source": "skipped", "drive_wall_time_s": 0.0
    }
    assert rep["rps"] == "local-shim"
    assert rep["first_error_step"] == {
        "robots_too_close": None,
        "robots_outside_boundaries": None,
        "exceeded_actuator_limits": None,
    }
    c = rep["step_compute_s"]
    assert 0 <= c["median"] <= c["p99"] <= c["max"]
    assert rep["wall_time_s"] >= 0
    assert json.loads(r.validation_report_json()) == json.loads(json.dumps(rep))


def test_actuator_fraction(make_r):
    r = make_r(poses=np.zeros((3, 1)))
    run(r, np.array([[1.0], [0.0]]), 3)
    run(r, np.zeros((2, 1)), 1)
    rep = r.validation_report()
    assert rep["actuator_limit_fraction"] == pytest.approx(0.75)
    assert rep["verdict"] == "warnings"


def test_call_at_scripts_end_warns_and_debugs(make_r, capsys):
    r = make_r(2)
    run(r, np.zeros((2, 2)), 1)
    with pytest.warns(LegacyNameWarning, match=r"Robotarium.debug\(\)"):
        r.call_at_scripts_end()
    assert OK in capsys.readouterr().out


# ---------------------------------------------------------------- pacing
def test_realtime_pacing_sleeps_not_spins(make_r, monkeypatch):
    monkeypatch.setenv("RPS_REALTIME", "1")
    r = make_r(2)
    assert r.sim_in_real_time
    import time

    slept = []
    real_sleep = time.sleep
    monkeypatch.setattr(time, "sleep", lambda s: (slept.append(s), real_sleep(s)))
    t0 = time.perf_counter()
    run(r, np.zeros((2, 2)), 6)
    elapsed = time.perf_counter() - t0
    assert elapsed >= 5 * r.TIME_STEP * 0.95
    assert len(slept) >= 4 and all(0 < s <= r.TIME_STEP + 1e-6 for s in slept)
    rep = r.validation_report()
    assert rep["step_compute_s"]["max"] < r.TIME_STEP  # pacing excluded from the compute time


# ---------------------------------------------------------------- the start-up, against the official
def test_official_startup_two_robots(capsys):
    seed(0)
    ic = np.array([[0.3, -0.3], [0.2, -0.2], [0.0, 1.0]])
    r = robotarium.Robotarium(number_of_robots=2, show_figure=False, sim_in_real_time=False, initial_conditions=ic)
    assert capsys.readouterr().out.splitlines() == [START[0].format(n=2), START[1]]
    assert r._iteration == 418 and not r.initializing
    np.testing.assert_allclose(
        r.get_poses(), [[0.3001382, -0.28865611], [0.18002339, -0.18391896], [0.09622429, 1.17704689]], atol=5e-9
    )
    np.testing.assert_array_equal(r.get_encoders(), [[33741, 41517], [29077, 30534]])  # counted from construction
    assert np.random.rand() == 0.04728418130307299 and random.random() == 0.04048437818077755
    rep = r.validation_report()
    assert rep["iterations"] == 0 and rep["total_iterations"] == 418 and rep["startup"]["steps"] == 418
    assert r._errors == {}  # the start-up is not validated
    r.step()
    assert _debug_text(r, capsys).startswith("Your simulation took approximately 13.83 real seconds to execute.\n\n")


def test_official_startup_eight_random_robots(capsys):
    seed(3)
    r = robotarium.Robotarium(number_of_robots=8, show_figure=False, sim_in_real_time=False)
    assert capsys.readouterr().out.splitlines() == [START[0].format(n=8), START[1]]
    assert r._iteration == 789
    x = r.get_poses()
    np.testing.assert_allclose(x[:, 0], [1.20180615e-01, 3.68271826e-01, 2.89711508e00], atol=5e-9)
    np.testing.assert_allclose(x[:, 7], [-3.06735733e-01, 7.83623519e-01, 2.67974105e-01], atol=5e-9)
    np.testing.assert_array_equal(r.get_encoders()[:, 0], [26052, 39693])
    assert np.random.rand() == 0.6206223757923461 and random.random() == 0.013167991554874137


def test_official_startup_one_robot():
    seed(1)
    r = robotarium.Robotarium(
        number_of_robots=1, sim_in_real_time=False, initial_conditions=np.array([[0.2], [0.1], [0.5]])
    )
    assert r._iteration == 409
    np.testing.assert_allclose(r.get_poses(), [[0.16098623], [0.07148649], [0.63441364]], atol=5e-9)
    assert np.random.rand() == 0.589918991241211 and random.random() == 0.5692038748222122


def test_startup_steps_are_real_steps(monkeypatch):
    calls = []
    real_step = robotarium.Robotarium.step

    def counting(self):
        calls.append(self.initializing)
        real_step(self)

    monkeypatch.setattr(robotarium.Robotarium, "step", counting)
    seed(1)
    r = robotarium.Robotarium(number_of_robots=1, initial_conditions=np.array([[0.2], [0.1], [0.5]]))
    assert len(calls) == r._iteration == r.validation_report()["startup"]["steps"] and all(calls)


def test_startup_step_cap_places_the_robots(monkeypatch, capsys):
    monkeypatch.setattr(robotarium, "STARTUP_MAX_STEPS", 5)
    seed(0)
    ic = np.array([[0.3, -0.3], [0.2, -0.2], [0.0, 1.0]])
    with pytest.warns(RuntimeWarning, match=r"robots \[0, 1\] did not reach"):
        r = robotarium.Robotarium(number_of_robots=2, initial_conditions=ic)
    assert capsys.readouterr().out.splitlines()[-1] == START[1]
    np.testing.assert_array_equal(r.get_poses(), ic)
    assert r._iteration == 6 and r.validation_report()["startup"]["robots_placed_directly"] == [0, 1]


# ---------------------------------------------------------------- where the official fails: our extensions
def test_teams_over_22_get_chargers(capsys):
    seed(2)
    r = robotarium.Robotarium(number_of_robots=30, skip_initialization=True)
    x = r.get_poses()
    assert x.shape == (3, 30)
    d = np.hypot(*(x[:2, :, None] - x[:2, None, :]))
    np.fill_diagonal(d, np.inf)
    assert d.min() > 0.2  # random goals at a spacing the sampler manages
    assert (np.abs(x[:2]) <= [[1.6], [1.0]]).all()
    assert capsys.readouterr().out == ""  # no start-up, no prints


def test_twenty_robots_without_initial_conditions_get_random_goals():
    seed(0)
    a = robotarium.Robotarium(number_of_robots=20, skip_initialization=True).get_poses()
    seed(0)
    b = robotarium.Robotarium(number_of_robots=20, skip_initialization=True).get_poses()
    np.testing.assert_array_equal(a, b)
    d = np.hypot(*(a[:2, :, None] - a[:2, None, :]))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.3


@pytest.mark.parametrize("kwargs", [{"number_of_robots": 0}, {"number_of_robots": -2}, {}])
def test_robot_counts_the_official_refuses(kwargs):
    from rps.errors import RobotCountError

    with pytest.raises(RobotCountError, match="number_of_robots") as info:
        robotarium.Robotarium(sim_in_real_time=False, **kwargs)
    # The official fails with ValueError (random.sample) or AssertionError (random goals for N = 0).
    assert isinstance(info.value, ValueError) and isinstance(info.value, AssertionError)


def test_distance_endpoints_need_the_sensors(make_r):
    r = make_r(2)
    with pytest.raises(AttributeError, match="use_distance_sensors"):
        r.get_distance_endpoints()
    with pytest.warns(UserWarning, match="use_distance_sensors"):
        assert np.isnan(r.get_distances()).all()


def test_same_seed_same_trajectory():
    def trajectory():
        seed(42)
        r = robotarium.Robotarium(number_of_robots=3, use_distance_sensors=True, skip_initialization=True)
        out = []
        for _ in range(20):
            x = r.get_poses()
            r.set_velocities(np.arange(3), np.vstack((0.05 * np.ones(3), 0.3 * np.ones(3))))
            r.step()
            out.append(x)
        return np.array(out), r.get_distances(), r.get_encoders(), np.random.rand()

    for u, v in zip(trajectory(), trajectory(), strict=True):
        np.testing.assert_array_equal(u, v)


def test_the_reports_step_statistics_are_numpys_quantiles() -> None:
    # validation_report's median and p99 are written out (numpy's quantiles import numpy.ma): the same numbers.
    rng = np.random.default_rng(3)
    for n in (*range(1, 60), 1817, 1818):
        c = np.sort(rng.random(n) * 1e-3)
        assert linear_quantile(c, 0.5) == np.median(c), n
        assert linear_quantile(c, 0.99) == np.percentile(c, 99), n


def test_a_run_report_does_not_import_numpy_ma() -> None:
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import rps.robotarium as robotarium\n"
        "r = robotarium.Robotarium(number_of_robots=2, show_figure=False)\n"
        "for _ in range(5):\n"
        "    r.get_poses(); r.step()\n"
        "report = r.validation_report()\n"
        "assert report['step_compute_s']['median'] is not None, report\n"
        "print('numpy.ma' in sys.modules)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "False"
