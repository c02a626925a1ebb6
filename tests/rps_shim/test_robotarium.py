"""Behaviour of rps.robotarium.Robotarium: arguments, call order, thresholding, validation, debug, report, start-up."""

import json
import warnings

import numpy as np
import pytest
import rps.robotarium as robotarium
from rps.errors import ArgumentError, CallOrderError, LegacyNameWarning, NonFiniteVelocityError

OK = "No errors or warnings in your simulation!  Your script will run on the Robotarium!"
WARN = "No hard errors detected, your script will run on the Robotarium!"
ERR = "Errors detected, your script will NOT run on the Robotarium!"


def run(r, dxu, steps):
    n = r.number_of_robots
    for _ in range(steps):
        r.get_poses()
        r.set_velocities(np.arange(n), dxu)
        r.step()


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
    with pytest.raises(ArgumentError, match=name) as info:
        robotarium.Robotarium(skip_initialization=True, **kwargs)
    assert isinstance(info.value, AssertionError)


def test_unknown_keyword_suggests_the_right_one():
    with pytest.raises(ArgumentError, match="did you mean 'show_figure'"):
        robotarium.Robotarium(number_of_robots=1, show_figures=True)


def test_number_of_robots_default_comes_from_initial_conditions():
    ic = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]])
    r = robotarium.Robotarium(initial_conditions=ic, skip_initialization=True)
    assert r.number_of_robots == 2


def test_integer_initial_conditions_are_accepted(make_r):
    ic = np.array([[0, 1], [0, 0], [0, 3]])
    r = make_r(poses=ic)
    x = r.get_poses()
    assert x.dtype == np.float64
    np.testing.assert_allclose(x, [[0, 1], [0, 0], [0, 3]])


def test_v1_positional_call_warns_once_and_maps_arguments():
    ic = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]])
    with pytest.warns(LegacyNameWarning, match="positional"):
        r = robotarium.Robotarium(2, False, False, ic)
    assert r.sim_in_real_time is False or r._requested["sim_in_real_time"] is False
    assert r._requested["show_figure"] is False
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


def test_set_velocities_by_ids_and_checks(make_r):
    r = make_r(3)
    r.set_velocities([2], np.array([[0.1], [0.0]]))
    r.set_velocities(0, np.array([0.05, 0.0]))
    np.testing.assert_allclose(r._velocities, [[0.05, 0, 0.1], [0, 0, 0]])
    with pytest.raises(ArgumentError, match="velocities"):
        r.set_velocities(np.arange(3), np.zeros((2, 2)))
    with pytest.raises(ArgumentError, match="ids"):
        r.set_velocities([3], np.zeros((2, 1)))
    with pytest.raises(ArgumentError, match="ids"):
        r.set_velocities([0, 0], np.zeros((2, 2)))
    with pytest.raises(ArgumentError, match="ids"):
        r.set_velocities(np.array([0.0]), np.zeros((2, 1)))


def test_nonfinite_velocity_names_robot_and_step(make_r):
    r = make_r(3)
    run(r, np.zeros((2, 3)), 4)
    with pytest.raises(NonFiniteVelocityError, match=r"robot 1 at step 4"):
        r.set_velocities(np.arange(3), np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]]))
    with pytest.raises(NonFiniteVelocityError, match="robot 2"):
        r.set_velocities([2], np.array([[0.0], [np.inf]]))


# ---------------------------------------------------------------- dynamics
def test_euler_step_and_heading_wrap(make_r):
    r = make_r(poses=np.array([[0.0], [0.0], [np.pi - 0.01]]))
    r.get_poses()
    r.set_velocities([0], np.array([[0.1], [1.0]]))
    r.step()
    x = r.get_poses()
    dt = r.TIME_STEP
    np.testing.assert_allclose(x[:2, 0], [dt * 0.1 * np.cos(np.pi - 0.01), dt * 0.1 * np.sin(np.pi - 0.01)], atol=1e-15)
    expected = np.pi - 0.01 + dt * 1.0 - 2 * np.pi
    assert x[2, 0] == pytest.approx(expected, abs=1e-12)
    assert -np.pi < x[2, 0] <= np.pi


def test_wheel_thresholding_clips_and_counts(make_r):
    r = make_r(poses=np.zeros((3, 1)))
    r.get_poses()
    r.set_velocities([0], np.array([[0.5], [0.0]]))  # 31.25 rad/s per wheel, over 12.5
    r.step()
    x = r.get_poses()
    assert x[0, 0] == pytest.approx(r.TIME_STEP * r.MAX_LINEAR_VELOCITY, rel=1e-12)
    rep = r.validation_report()
    assert rep["errors"]["exceeded_actuator_limits"] == 1
    assert rep["first_error_step"]["exceeded_actuator_limits"] == 0
    # Spinning: each wheel clipped separately, curvature kept for a pure turn.
    r.set_velocities([0], np.array([[0.0], [50.0]]))
    r.step()
    x2 = r.get_poses()
    omega_max = 2 * r.WHEEL_RADIUS * r.MAX_WHEEL_VELOCITY / r.BASE_LENGTH
    assert x2[2, 0] == pytest.approx(r.TIME_STEP * omega_max, rel=1e-12)
    assert omega_max == pytest.approx(r.MAX_ANGULAR_VELOCITY)


def test_command_exactly_at_the_limit_is_not_counted(make_r):
    r = make_r(poses=np.zeros((3, 1)))
    run(r, np.array([[r.MAX_LINEAR_VELOCITY], [0.0]]), 3)
    assert r.validation_report()["verdict"] == "ok"


# ---------------------------------------------------------------- validation tallies
def test_collision_counts_once_per_pair_per_step(make_r):
    # Three robots 0.1 m apart on a line facing +x: pairs (0,1), (1,2) collide; (0,2) 0.2 m apart does not.
    poses = np.array([[0.0, 0.1, 0.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    r = make_r(poses=poses)
    run(r, np.zeros((2, 3)), 5)
    rep = r.validation_report()
    assert rep["errors"] == {"robots_too_close": 10, "robots_outside_boundaries": 0, "exceeded_actuator_limits": 0}
    assert rep["first_error_step"]["robots_too_close"] == 0
    assert rep["verdict"] == "errors"


def test_collision_uses_offset_circle_centres(make_r):
    # Centres 0.15 m apart, facing each other: collision circles (0.025 m ahead) are 0.10 m apart -> collision.
    facing = np.array([[0.0, 0.15], [0.0, 0.0], [0.0, np.pi]])
    r = make_r(poses=facing)
    run(r, np.zeros((2, 2)), 1)
    assert r.validation_report()["errors"]["robots_too_close"] == 1
    # Back to back: circles 0.20 m apart -> no collision.
    back = np.array([[0.0, 0.15], [0.0, 0.0], [np.pi, 0.0]])
    r = make_r(poses=back)
    run(r, np.zeros((2, 2)), 1)
    assert r.validation_report()["errors"]["robots_too_close"] == 0


def test_boundary_counts_once_per_step_and_first_step(make_r):
    # Two robots at the right wall driving out: counted once per step however many are outside.
    poses = np.array([[1.59, 1.59], [0.5, -0.5], [0.0, 0.0]])
    r = make_r(poses=poses)
    run(r, np.array([[0.1, 0.1], [0.0, 0.0]]), 10)
    rep = r.validation_report()
    # x after k steps: 1.59 + 0.0033 k > 1.6 from k = 4 on; validation sees the pose before each step: steps 4..9.
    assert rep["errors"]["robots_outside_boundaries"] == 6
    assert rep["first_error_step"]["robots_outside_boundaries"] == 4
    assert rep["errors"]["robots_too_close"] == 0


def test_startup_is_not_validated():
    np.random.seed(3)
    ic = np.array([[0.3, -0.3], [0.2, -0.2], [0.0, 1.0]])
    r = robotarium.Robotarium(number_of_robots=2, initial_conditions=ic)
    rep = r.validation_report()
    assert rep["iterations"] == 0 and rep["startup"]["steps"] > 0
    assert rep["errors"] == dict.fromkeys(rep["errors"], 0)


# ---------------------------------------------------------------- debug and report
@pytest.mark.parametrize(
    "poses, dxu, verdict, lines",
    [
        (np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]]), np.zeros((2, 2)), "ok", [OK]),
        (np.array([[0.0, 0.5], [0.0, 0.0], [np.pi / 2, np.pi / 2]]), np.array([[0.0, 0.0], [5.0, 0.0]]), "warnings", [WARN, "Warning: 4 steps (100.00% of 4)"]),
        (np.array([[0.0, 0.1], [0.0, 0.0], [0.0, 0.0]]), np.zeros((2, 2)), "errors", [ERR, "4 times robots were too close"]),
        (np.array([[1.7 - 0.09, 0.0], [0.0, 0.0], [0.0, 0.0]]), np.zeros((2, 2)), "errors", [ERR, "4 steps with robots outside"]),
    ],
    ids=["ok", "actuator-warnings", "collisions", "boundary"],
)
def test_debug_verdicts(make_r, capsys, poses, dxu, verdict, lines):
    r = make_r(poses=poses) if verdict != "errors" or poses[0, 0] < 1.6 else None
    if r is None:  # a pose outside the arena cannot be an initial condition: push it out
        r = make_r(poses=np.array([[1.6, 0.0], [0.0, 0.0], [0.0, 0.0]]))
        r.get_poses()
        r.set_velocities([0], np.array([[0.1], [0.0]]))
        r.step()
        r._errors = dict.fromkeys(r._errors, 0)
        r._first_error = dict.fromkeys(r._first_error, None)
        r._iterations = 0
        r.get_poses = r.get_poses  # keep the public path below
        r._called_get_poses = False
    run(r, dxu, 4)
    before = r.validation_report()
    r.debug()
    out = capsys.readouterr().out
    assert "Your simulation will take approximately 1 real seconds" in out
    for line in lines:
        assert line in out
    assert before["verdict"] == verdict
    after = r.validation_report()
    assert after["errors"] == before["errors"] and after["iterations"] == before["iterations"]


def test_report_keys_and_json(make_r):
    r = make_r(3)
    run(r, np.zeros((2, 3)), 7)
    rep = r.validation_report()
    assert set(rep) >= {
        "n_robots", "iterations", "duration_s", "verdict", "errors", "actuator_limit_fraction", "first_error_step",
        "wall_time_s", "step_compute_s", "rps", "rps_version",
    }
    assert rep["n_robots"] == 3 and rep["iterations"] == 7
    assert rep["duration_s"] == pytest.approx(7 * 0.033)
    assert rep["rps"] == "local-shim"
    assert rep["first_error_step"] == {"robots_too_close": None, "robots_outside_boundaries": None, "exceeded_actuator_limits": None}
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


# ---------------------------------------------------------------- start-up
@pytest.mark.parametrize("n", [1, 8, 20, 50])
def test_startup_reaches_initial_conditions(n):
    from rps.utilities.misc import create_at_pose, generate_initial_poses

    np.random.seed(10 + n)
    if n <= 20:
        r = robotarium.Robotarium(number_of_robots=n)  # random poses
        ic = r.initial_conditions
    else:
        # Near the chargers (fast): 0.15 m ahead of each charger, turned by up to 0.5 rad.
        ch = generate_initial_poses(n, width=robotarium._CHARGER_WIDTH, height=robotarium._CHARGER_HEIGHT)
        ahead = ch[:2] + 0.15 * np.vstack((np.cos(ch[2]), np.sin(ch[2])))
        ic = np.vstack((ahead, ch[2] + np.random.uniform(-0.5, 0.5, n)))
        r = robotarium.Robotarium(number_of_robots=n, initial_conditions=ic)
    rep = r.validation_report()
    assert rep["startup"]["robots_placed_directly"] == []
    done, _ = create_at_pose(position_error=0.05, rotation_error=0.2)(r.get_poses(), ic)
    assert done


def test_random_poses_work_up_to_50_without_initial_conditions():
    np.random.seed(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # dense starts may fall back to placing robots
        r = robotarium.Robotarium(number_of_robots=50)
    x = r.get_poses()
    assert x.shape == (3, 50)
    d = np.hypot(*(r.initial_conditions[:2, :, None] - r.initial_conditions[:2, None, :]))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.25 - 1e-9


def test_same_seed_same_trajectory():
    def trajectory():
        np.random.seed(42)
        r = robotarium.Robotarium(number_of_robots=4, use_distance_sensors=True)
        out = [r.get_poses()]
        r.step()
        for _ in range(20):
            x = r.get_poses()
            r.set_velocities(np.arange(4), np.vstack((0.05 * np.ones(4), 0.3 * np.ones(4))))
            r.step()
            out.append(x)
        return np.array(out), r.get_distances(), r.get_encoders()

    a, b = trajectory(), trajectory()
    for u, v in zip(a, b):
        np.testing.assert_array_equal(u, v)


# ---------------------------------------------------------------- charger assignment (no scipy.optimize)
def test_min_cost_assignment_matches_scipy():
    from rps.robotarium import min_cost_assignment
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(7)
    for _ in range(60):
        n = int(rng.integers(1, 51))
        m = n + int(rng.integers(0, 3))
        cost = rng.random((n, m)) * rng.choice([1e-3, 1.0, 50.0])
        cols = min_cost_assignment(cost)
        _, ref = linear_sum_assignment(cost)
        assert cols.shape == (n,) and len(set(cols.tolist())) == n
        np.testing.assert_array_equal(cols, ref)
    # Tie-heavy costs (small integers, squared distances on a coarse grid): still scipy's choice,
    # so start-up paths (and every seeded run) are the ones the scipy version gave.
    for t in range(300):
        n = int(rng.integers(1, 20))
        m = n + int(rng.integers(0, 3))
        if t % 2:
            cost = rng.integers(0, 3, (n, m)).astype(float)
        else:
            g, h = 0.5 * rng.integers(0, 4, (2, n)), 0.5 * rng.integers(0, 4, (2, m))
            cost = ((g[:, :, None] - h[:, None, :]) ** 2).sum(axis=0)
        np.testing.assert_array_equal(min_cost_assignment(cost), linear_sum_assignment(cost)[1])


def test_min_cost_assignment_ties_and_edges():
    from rps.errors import ArgumentError
    from rps.robotarium import min_cost_assignment

    # All assignments cost the same: any permutation is optimal, it must still be one.
    cols = min_cost_assignment(np.ones((5, 5)))
    assert sorted(cols.tolist()) == list(range(5))
    # The squared distances of robots on a line to chargers on the same line: identity is optimal.
    x = np.arange(6.0)
    cost = (x[:, None] - x[None, ::-1]) ** 2
    assert cost[np.arange(6), min_cost_assignment(cost)].sum() == 0.0
    assert min_cost_assignment(np.zeros((0, 3))).shape == (0,)
    with pytest.raises(ArgumentError, match="cost"):
        min_cost_assignment(np.zeros((3, 2)))
    with pytest.raises(ArgumentError, match="cost"):
        min_cost_assignment(np.array([[0.0, np.nan]]))


def test_startup_assigns_chargers_like_scipy():
    """The start-up path (which robot leaves which charger) is the one scipy's assignment gave."""
    import rps.robotarium as robotarium
    from rps.utilities.misc import generate_initial_poses, generate_random_poses
    from scipy.optimize import linear_sum_assignment

    np.random.seed(4)
    goals = generate_random_poses(12, spacing=0.5, width=2.75, height=1.75)
    chargers = generate_initial_poses(12, width=3.0, height=1.6)
    cost = ((goals[:2, :, None] - chargers[:2, None, :]) ** 2).sum(axis=0)
    _, ref = linear_sum_assignment(cost)
    np.testing.assert_array_equal(robotarium.Robotarium._assign_chargers(chargers, goals), chargers[:, ref])
