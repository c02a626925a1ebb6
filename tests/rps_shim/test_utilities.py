"""rps.utilities (transformations, controllers, graph, misc, sensors): the official V2's behaviour.

Expected values marked "official" were printed by the official simulator V2
(robotarium_python_simulator b23069e, numpy 2.2.6) on the same calls; the
rest are properties and the documented laws, checked against small scalar
references written here. The golden tests (test_golden.py) cover many more
recorded cases.
"""

import math
import random

import numpy as np
import pytest
from rps.errors import ArgumentError
from rps.utilities import _range_sensors as RS
from rps.utilities import controllers as C
from rps.utilities import graph as G
from rps.utilities import misc as M
from rps.utilities import sensors as S
from rps.utilities import transformations as T


def poses(n=6, seed=0):
    g = np.random.default_rng(seed)
    return np.vstack((g.uniform(-1, 1, (2, n)), g.uniform(-np.pi, np.pi, n)))


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def next_draws():
    return np.random.rand(), random.random()


# ---------------------------------------------------------------- transformations
def test_si_uni_mappings_are_inverse_and_leave_inputs_alone():
    x = poses()
    dxi = np.random.default_rng(1).normal(size=(2, 6))
    keep_x, keep_dxi = x.copy(), dxi.copy()
    si_to_uni, uni_to_si_states = T.create_si_to_uni_mapping(projection_distance=0.05)
    uni_to_si, si_to_uni_states = T.create_uni_to_si_mapping(projection_distance=0.05)
    np.testing.assert_allclose(uni_to_si(si_to_uni(dxi, x), x), dxi, atol=1e-12)
    p = uni_to_si_states(x)
    np.testing.assert_allclose(p, x[:2] + 0.05 * np.vstack((np.cos(x[2]), np.sin(x[2]))))
    back = si_to_uni_states(x, p)
    assert back.shape == (2, 6)  # positions only, as the official
    np.testing.assert_allclose(back, x[:2], atol=1e-12)
    np.testing.assert_array_equal(x, keep_x)
    np.testing.assert_array_equal(dxi, keep_dxi)


def test_si_to_uni_dynamics_law_unclipped():
    x = np.zeros((3, 4))
    dxi = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 1e-12, 0.0]])
    dxu = T.create_si_to_uni_dynamics(linear_velocity_gain=2, angular_velocity_limit=1.0)(dxi, x)
    np.testing.assert_allclose(dxu[0], [2.0, 0.0, -2.0, 0.0])
    # 90 deg -> the "limit", 180 deg -> twice it (the official does not clip); zero -> 0.
    np.testing.assert_allclose(dxu[1], [0.0, 1.0, 2.0, 0.0], atol=1e-9)
    # A zero command at any heading turns by 0 (the official's dot products give +0.0).
    th = np.linspace(-np.pi, np.pi, 9)
    z = T.create_si_to_uni_dynamics()(np.zeros((2, 9)), np.vstack((np.zeros((2, 9)), th)))
    np.testing.assert_array_equal(z, 0.0)
    assert T.create_si_to_uni_dynamics(angular_velocity_limit=0)(dxi, x)[1].tolist() == [0.0] * 4


def test_backwards_motion_branches():
    f = T.create_si_to_uni_dynamics_with_backwards_motion(linear_velocity_gain=2, angular_velocity_limit=1.0)
    x = np.zeros((3, 5))
    dxi = np.array([[1.0, -1.0, 0.0, 0.0, -1.0], [0.0, 0.0, 1.0, -1.0, 1.0]])
    dxu = f(dxi, x)
    # Forwards only strictly within 90 deg: exactly 90 deg already reverses.
    np.testing.assert_allclose(dxu[0], [2.0, -2.0, 0.0, 0.0, -2.0], atol=1e-12)
    # Reversed heading pi: perpendicular component of [-1, 1] is -1, atan2(-1, v' = 2).
    np.testing.assert_allclose(dxu[1, [0, 1]], [0.0, 0.0], atol=1e-12)
    assert dxu[1, 4] == pytest.approx(math.atan2(-1.0, 2.0) / (math.pi / 2))
    assert abs(dxu[1, 2]) == pytest.approx(1.0) and abs(dxu[1, 3]) == pytest.approx(1.0)


def test_transformation_argument_checks():
    f = T.create_si_to_uni_dynamics()
    with pytest.raises(ArgumentError, match="states"):
        f(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ArgumentError, match="dxi"):
        f(np.zeros((3, 3)), np.zeros((3, 3)))
    for bad in (0, -1.0, np.int64(2), "1", None, np.nan):
        with pytest.raises(ArgumentError, match="projection_distance"):
            T.create_si_to_uni_mapping(projection_distance=bad)
        with pytest.raises(ArgumentError, match="linear_velocity_gain"):
            T.create_si_to_uni_dynamics(linear_velocity_gain=bad)
    with pytest.raises(ArgumentError, match="angular_velocity_limit"):
        T.create_si_to_uni_dynamics_with_backwards_motion(angular_velocity_limit=-0.1)
    # Accepted as the official accepts them: np.float64, ints, bools (ints in Python).
    T.create_si_to_uni_dynamics(np.float64(0.5), True)(np.zeros((2, 1), dtype=int), np.zeros((3, 1)))


# ---------------------------------------------------------------- controllers
def test_si_position_controller_clamps():
    f = C.create_si_position_controller(velocity_magnitude_limit=0.15)
    out = f(np.zeros((2, 2)), np.array([[1.0, 0.01], [0.0, 0.0]]))
    np.testing.assert_allclose(out, [[0.15, 0.008], [0.0, 0.0]])
    with pytest.raises(ArgumentError, match="states"):
        f(np.zeros((3, 2)), np.zeros((2, 2)))  # the official takes 2 x N states only
    with pytest.raises(ArgumentError, match="poses"):
        C.create_uni_position_controller()(np.zeros((3, 2)), np.zeros((3, 2)))


def clf_reference(x, p, gamma=1.0, k=2.7, h=1.0, limit=10.0, r=0.016, L=0.105):
    """One robot at a time, the documented CLF law and wheel scaling."""
    out = np.zeros((2, x.shape[1]))
    for i in range(x.shape[1]):
        c, s = math.cos(-p[2, i]), math.sin(-p[2, i])
        dx, dy = p[0, i] - x[0, i], p[1, i] - x[1, i]
        ex, ey = c * dx - s * dy, s * dx + c * dy
        e, theta = math.hypot(ex, ey), math.atan2(ey, ex)
        alpha = wrap(theta - (x[2, i] - p[2, i]))
        sinc = 1.0 if abs(alpha) < 1e-6 else math.sin(alpha) / alpha
        v = gamma * e * math.cos(alpha)
        w = k * alpha + gamma * math.cos(alpha) * sinc * (alpha + h * theta)
        fastest = max(abs(v / r - w * L / (2 * r)), abs(v / r + w * L / (2 * r)))
        scale = limit / fastest if fastest > limit else 1.0
        out[:, i] = v * scale, w * scale
    return out


@pytest.mark.parametrize("gains", [(1, 2.7, 1), (2.0, 1.0, 3.0), (0.5, 4.0, 0.2)])
def test_clf_matches_scalar_reference(gains):
    g = np.random.default_rng(4)
    x = np.vstack((g.uniform(-1, 1, (2, 40)), g.uniform(-4, 4, 40)))
    p = x + np.vstack((g.normal(size=(2, 40)) * g.choice([1e-7, 0.01, 1.0], 40), g.normal(size=40)))
    p[:, :3] = x[:, :3]  # at the goal: alpha = 0 branch
    ours = C.create_pose_controller_clf(*gains)(x, p)
    np.testing.assert_allclose(ours, clf_reference(x, p, *gains), atol=1e-9, rtol=0)


def test_clf_official_values():
    x = np.array([[0.1, 0.0], [0.2, 0.0], [0.3, 0.0]])
    p = np.array([[0.5, 1e-9], [-0.1, 0.0], [1.0, 0.0]])
    expected = [[9.4741787260227320e-02, 1.0e-09], [-1.2430135759956704e00, 0.0]]  # official
    np.testing.assert_allclose(C.create_pose_controller_clf()(x, p), expected, atol=1e-12, rtol=0)


@pytest.mark.parametrize("factory", [C.create_pose_controller_clf, C.create_pose_parking_controller_clf])
def test_clf_pose_controller_converges_within_wheel_limit(factory):
    f = factory()
    x = np.array([[0.5, -0.4], [0.3, 0.2], [2.0, -1.0]])
    goal = np.array([[0.0, 0.3], [0.0, -0.2], [0.0, 1.0]])
    for _ in range(1500):
        dxu = f(x, goal)
        wheels = np.abs(np.vstack((2 * dxu[0] - 0.105 * dxu[1], 2 * dxu[0] + 0.105 * dxu[1])) / (2 * 0.016))
        assert wheels.max() <= 10.0 + 1e-9
        x = x + 0.033 * np.vstack((dxu[0] * np.cos(x[2]), dxu[0] * np.sin(x[2]), dxu[1]))
    assert np.hypot(*(x[:2] - goal[:2])).max() < 0.05


def test_hybrid_controller_reaches_pose():
    f = C.create_pose_controller_hybrid()
    at = M.create_at_pose(position_error=0.03, rotation_error=0.05)
    x = np.array([[0.5, -0.5], [0.2, 0.1], [0.0, 3.0]])
    goal = np.array([[0.0, 0.0], [0.0, 0.5], [1.5, -1.5]])
    for _ in range(1500):
        dxu = f(x, goal)
        x = x + 0.033 * np.vstack((dxu[0] * np.cos(x[2]), dxu[0] * np.sin(x[2]), dxu[1]))
        x[2] = np.arctan2(np.sin(x[2]), np.cos(x[2]))
    assert at(x, goal)[0]


def test_hybrid_rotate_phase_is_twice_the_error_unclipped():
    x = np.zeros((3, 1))
    goal = np.array([[0.0], [0.0], [3.07]])
    for f in (C.create_pose_controller_hybrid(), C.create_pose_parking_controller_hybrid()):
        np.testing.assert_allclose(f(x, goal), [[0.0], [6.14]])  # over the pi rad/s "limit"


def test_hybrid_approach_state_in_place_and_per_n():
    f = C.create_pose_controller_hybrid()  # position_error 0.03, epsilon 0.01
    x = np.zeros((3, 2))
    goal = np.array([[0.025, 0.5], [0.0, 0.0], [1.0, 0.0]])
    # Robot 0 is beyond 0.03 - 0.01 and flagged: it approaches.
    assert f(x, goal)[0, 0] > 0
    # A caller's state is used, updated in place and returned as the same object.
    state = np.array([False, True])
    dxu, out = f(x, goal, state)
    assert out is state and state.tolist() == [False, True]  # robot 0 turns; within 0.03: stays False
    assert dxu[:, 0].tolist() == [0.0, 2.0]
    flags = [0, 1]
    assert f(x, goal, flags)[1] is flags and flags == [0, 1]
    # The kept state: robot 0 turning near the goal clears its flag, so it keeps turning.
    near = np.array([[0.015, 0.5], [0.0, 0.0], [1.0, 0.0]])
    f(x, near)
    assert f(x, goal)[:, 0].tolist() == [0.0, 2.0]
    # A call with another N starts afresh (all approaching), as the official's start-up relies on.
    f(x[:, :1], goal[:, :1])
    assert f(x, goal)[0, 0] > 0
    with pytest.raises(ArgumentError, match="in_approach_state"):
        f(x, goal, np.array([True]))


def test_parking_controllers_strict_tolerances():
    x = np.zeros((3, 3))
    goal = np.array([[0.05, 0.0, 0.049], [0.0, 0.0, 0.0], [0.0, 0.2, 0.199]])
    for f in (C.create_pose_parking_controller_hybrid(), C.create_pose_parking_controller_clf()):
        dxu = f(x, goal)
        assert np.abs(dxu[:, 0]).sum() > 0  # exactly position_error away: not parked
        np.testing.assert_array_equal(dxu[:, 2], 0.0)
    # Exactly rotation_error off: the CLF is not parked (the hybrid's own rotate test, |e| > 0.2, is false).
    assert np.abs(C.create_pose_parking_controller_clf()(x, goal)[:, 1]).sum() > 0


# ---------------------------------------------------------------- graph
@pytest.mark.parametrize(
    "make, n, degrees", [(G.completeGL, 5, [4] * 5), (G.cycleGL, 5, [2] * 5), (G.lineGL, 4, [1, 2, 2, 1])]
)
def test_laplacians(make, n, degrees):
    L = make(n)
    assert L.shape == (n, n) and L.dtype == np.float64
    np.testing.assert_array_equal(L, L.T)
    np.testing.assert_allclose(L.sum(axis=1), 0)
    np.testing.assert_array_equal(np.diag(L), degrees)


def test_graph_argument_checks():
    for bad in (2, np.int64(5), 3.0, True):
        with pytest.raises(ArgumentError, match="n"):
            G.cycleGL(bad)
    with pytest.raises(ArgumentError, match="e"):
        G.randomGL(3, -1)


def test_random_graphs_official_values_and_draws():
    np.random.seed(1)
    L = G.random_connectedGL(5, 2)
    expected = [[3, -1, 0, -1, -1], [-1, 3, -1, 0, -1], [0, -1, 2, 0, -1], [-1, 0, 0, 1, 0], [-1, -1, -1, 0, 3]]
    np.testing.assert_array_equal(L, expected)  # official
    assert np.random.rand() == 0.3965807272960261  # official's next draw
    np.random.seed(2)
    np.testing.assert_array_equal(G.randomGL(4, 3), [[1, 0, -1, 0], [0, 2, -1, -1], [-1, -1, 2, 0], [0, -1, 0, 1]])
    assert np.random.rand() == 0.42036780208748903


def test_random_connected_graph_recipe():
    """Randint per node, then one shuffle of the free pairs: rebuilt here from the same draws."""
    for v, e in [(8, 3), (6, 100), (1, 4), (2, 0)]:
        np.random.seed(v + e)
        L = G.random_connectedGL(v, e)
        after = np.random.rand()
        np.random.seed(v + e)
        A = np.zeros((v, v), dtype=bool)
        for i in range(1, v):
            j = np.random.randint(0, i)
            A[i, j] = A[j, i] = True
        free = np.argwhere(np.triu(~A, 1))
        if min(e, len(free)):
            np.random.shuffle(free)
            for i, j in free[:e]:
                A[i, j] = A[j, i] = True
        np.testing.assert_array_equal(L, np.diag(A.sum(1)) - A)
        assert np.random.rand() == after
        assert np.sum(np.abs(np.linalg.eigvalsh(L)) < 1e-9) == 1  # connected


def test_neighbours():
    p = np.array([[0.0, 0.5, 1.0, 0.3], [0.0, 0.0, 0.0, 0.0]])
    out = G.delta_disk_neighbors(p, 0, 0.5)
    np.testing.assert_array_equal(out, [1, 3])
    assert out.dtype == np.int64
    assert G.delta_disk_neighbors(np.zeros((3, 1)), 0, 1.0).dtype == np.int64
    np.testing.assert_array_equal(G.topological_neighbors(G.cycleGL(4), 0), [1, 3])
    with pytest.raises(ArgumentError, match="agent"):
        G.topological_neighbors(G.cycleGL(4), 4)
    with pytest.raises(ArgumentError, match="agent"):
        G.delta_disk_neighbors(p, -1, 0.5)


# ---------------------------------------------------------------- misc
def test_random_poses_official_values_and_draws():
    np.random.seed(0)
    p = M.generate_random_poses(3)
    expected = [
        [0.14644051178197426, 1.3909882815030878, 0.8751751142479938],
        [0.38734085947035507, -0.20980526611360015, 0.05201085555522807],
        [0.42753658649887916, 2.6741025445054722, -2.695259936440876],
    ]  # official
    np.testing.assert_allclose(p, expected, atol=1e-15, rtol=0)
    assert np.random.rand() == 0.08712929970154071


def test_random_poses_properties():
    np.random.seed(1)
    a = M.generate_random_poses(15)
    d = np.hypot(*(a[:2, :, None] - a[:2, None, :]))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.5 and np.abs(a[0]).max() <= 1.5 and np.abs(a[1]).max() <= 0.9
    assert np.all((a[2] >= -np.pi) & (a[2] < np.pi))
    np.random.seed(1)
    b = M.generate_random_positions(15)
    np.testing.assert_array_equal(b, a[:2])  # same positions, headings drawn after
    for bad in (0, np.int64(3), 2.0):
        with pytest.raises(ArgumentError, match="N"):
            M.generate_random_poses(bad)
    with pytest.raises(ArgumentError, match="N"):
        M.generate_random_positions(22)  # over the official's bound floor(3 * 1.8 / 0.5**2) = 21
    assert M.random_pose_capacity(0.5, 3.0, 1.8) == 21


def test_random_positions_failure_draws_every_attempt():
    np.random.seed(3)
    with pytest.raises(ArgumentError, match="N"):
        M.generate_random_positions(21)  # under the area bound, but the sampling jams
    after = np.random.rand()
    np.random.seed(3)
    np.random.rand(2 * M.RANDOM_POSE_ATTEMPTS)
    assert np.random.rand() == after


def test_charger_poses_official_sample():
    random.seed(0)
    p = M.generate_initial_poses(3, 3.09, 1.89)
    expected = [
        [0.30900000000000016, 0.30900000000000016, -1.545],
        [-0.945, 0.945, 0.945],
        [np.pi / 2, -np.pi / 2, -np.pi / 2],
    ]  # official
    np.testing.assert_allclose(p, expected, atol=1e-15, rtol=0)
    assert random.random() == 0.25891675029296335
    assert M.generate_initial_poses(0).shape == (0,)  # the official's empty array


@pytest.mark.parametrize("n", [1, 11, 22, 23, 50])
def test_charger_poses_rows(n):
    p = M.generate_initial_poses(n, 3.09, 1.89)
    assert p.shape == (3, n)
    d = np.hypot(*(p[:2, :, None] - p[:2, None, :]))
    np.fill_diagonal(d, np.inf)
    assert n == 1 or d.min() >= 0.2 - 1e-12
    lower = p[1] < 0
    np.testing.assert_array_equal(p[2], np.where(lower, np.pi / 2, -np.pi / 2))
    if n <= 22:
        assert set(np.round(np.abs(p[1]), 9)) == {0.945}
        np.testing.assert_allclose(np.round(p[0] / 0.309, 9) % 1, 0, atol=1e-9)


def test_at_pose_and_position_checkers():
    x = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 2 * np.pi]])
    goal = np.array([[0.05, 1.0, 0.0], [0.0, 0.2, 0.0], [0.2, 0.0, 0.0]])
    done, mask = M.create_at_pose()(x, goal)
    assert done is False and mask.tolist() == [True, False, True]  # <= on both tolerances; wrapped
    done, mask = M.create_at_position(position_error=0.25)(x, goal[:2])
    assert done is True and mask.dtype == bool
    with pytest.raises(ArgumentError, match="positions"):
        M.create_at_position()(x, goal)  # the official takes 2 x N positions only
    with pytest.raises(ArgumentError, match="states"):
        M.create_at_pose()(x[:2], goal)


def test_rotation_matrix_and_filename(tmp_path):
    R = M.rotation_matrix(np.array([0.0, np.pi / 2]))
    assert R.shape == (3, 3, 2) and R.dtype == np.float64
    np.testing.assert_allclose(R[:, :, 1] @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert M.rotation_matrix(0.3).shape == (3, 3, 1)
    with pytest.raises(ArgumentError, match="theta"):
        M.rotation_matrix("a")
    name = M.unique_filename(str(tmp_path / "data"))
    assert name.endswith(".npy") and name.startswith(str(tmp_path / "data_20"))  # %Y first, as the official
    open(name, "w").close()
    again = M.unique_filename(str(tmp_path / "data"))
    assert again != name or again.endswith("_1.npy")


def test_font_size_official_formula(make_r):
    r = make_r(2, show_figure=True)
    size = M.determine_font_size(r, 0.1)
    fig = r._fig
    assert size == pytest.approx(fig.get_size_inches()[1] * fig.dpi * 0.1 / 2.0)


# ---------------------------------------------------------------- sensors
ORIENT = np.array(
    [[-0.04, 0, 0.04, 0.05, 0.04, 0, -0.04], [0.04, 0.06, 0.05, 0, -0.05, -0.06, -0.04],
     [np.pi, np.pi / 2, np.pi / 4, 0, -np.pi / 4, -np.pi / 2, -np.pi]]
)
TWO = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, np.pi]])
WALL = np.array([[[0.0, 0.3], [1.0, 0.3]]])  # horizontal wall 0.3 m above


def test_distance_sensor_geometry_without_noise():
    d = S.simulate_distance_sensors(TWO, WALL, ORIENT, 0.11, 0.01, 1.2, 0.0, 0.0, 0.0)
    assert d.shape == (7, 2)
    # Poses move 0.01 m ahead first: robot 0's front sensor at x = 0.06 sees robot 1's circle
    # (centre 0.49, radius 0.055) at 0.375; its left sensor the wall 0.24 away (official values).
    assert d[3, 0] == pytest.approx(0.375) and d[3, 1] == pytest.approx(0.375)
    assert d[1, 0] == pytest.approx(0.24) and d[2, 0] == pytest.approx(0.3535533905932738)
    d2 = S.simulate_distance_sensors_without_robots(TWO, WALL, ORIENT, 1.2, 0.0, 0.0, 0.0)
    assert d2[3, 0] == -1.0 and d2[1, 0] == pytest.approx(0.24)
    far = S.simulate_distance_sensors(TWO, None, ORIENT, 0.11, 0.01, 0.1, 0.0, 0.0, 0.0)
    assert far[1, 0] == -1.0
    # A sensor inside another robot's circle does not see that robot.
    inside = np.array([[0.0, 0.08], [0.0, 0.0], [0.0, 0.0]])
    assert S.simulate_distance_sensors(inside, None, ORIENT, 0.11, 0.0, 1.2, 0.0, 0.0, 0.0)[3, 0] == -1.0


def test_distance_sensor_noise_official_values_and_draws():
    np.random.seed(3)
    d = S.simulate_distance_sensors(TWO, WALL, ORIENT, 0.11, 0.01, 1.2, 0.03, 0.2, 0.2)
    expected = np.full((7, 2), -1.0)
    expected[1, 0], expected[2, 0] = 0.24069478177011847, 0.33378806568466357
    expected[3, 1], expected[5, 1] = 0.5289718123807637, 0.24676250200313501
    np.testing.assert_allclose(d, expected, atol=1e-12, rtol=0)  # official
    assert np.random.rand() == 0.5908628174163508


def test_distance_sensor_draw_order():
    """Robot-major over the rays that hit: rand (dropout), rand (outlier), then uniform or randn."""
    g = np.random.default_rng(9)
    x = np.vstack((g.uniform(-1, 1, (2, 6)), g.uniform(-np.pi, np.pi, 6)))
    walls = np.array([[[-1.6, -1.0], [1.6, -1.0]], [[1.6, -1.0], [1.6, 1.0]], [[1.6, 1.0], [-1.6, 1.0]]])
    args = (0.11, 0.01, 1.2, 0.03, 0.2, 0.3)
    true = S.simulate_distance_sensors(x, walls, ORIENT, *args[:3], 0.0, 0.0, 0.0)
    exact = RS.true_distances(x, walls, ORIENT, 1.2, (0.11, 0.01))
    np.random.seed(11)
    d = S.simulate_distance_sensors(x, walls, ORIENT, *args)
    after = np.random.rand()
    np.random.seed(11)
    ref = np.full((7, 6), -1.0)
    for i in range(6):
        for j in range(7):
            if exact[j, i] < 1.2:
                if np.random.rand() < 0.2:
                    continue
                if np.random.rand() < 0.3:
                    ref[j, i] = np.random.uniform(0, 1.2)
                else:
                    ref[j, i] = min(max(exact[j, i] + 0.03 * exact[j, i] * np.random.randn(), 0.0), 1.2)
    np.testing.assert_array_equal(d, ref)
    assert np.random.rand() == after
    np.testing.assert_array_equal(true >= 0, exact < 1.2)


def test_robotarium_sensor_getters(make_r):
    r = make_r(2, use_distance_sensors=True, obstacles=np.array([[[-1.5, 0.3], [1.5, 0.3]]]))
    r.get_poses()
    r.set_velocities([0, 1], np.array([[0.1, 0.1], [0.5, -0.5]]))
    r.step()
    d, e = r.get_distances(), r.get_distance_endpoints()
    assert d.shape == (7, 2) and e.shape == (2, 7, 2) and not np.isnan(d).any()
    np.testing.assert_array_equal(np.isnan(e[0]), d < 0)
