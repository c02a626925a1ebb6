"""rps.utilities (transformations, controllers, graph, misc, sensors): behaviour and vectorisation."""

import numpy as np
import pytest
from rps.errors import ArgumentError
from rps.utilities import controllers as C
from rps.utilities import graph as G
from rps.utilities import misc as M
from rps.utilities import sensors as S
from rps.utilities import transformations as T


def poses(n=6, seed=0):
    g = np.random.default_rng(seed)
    return np.vstack((g.uniform(-1, 1, (2, n)), g.uniform(-np.pi, np.pi, n)))


# ---------------------------------------------------------------- transformations
def test_si_uni_mappings_are_inverse():
    x = poses()
    dxi = np.random.default_rng(1).normal(size=(2, 6))
    si_to_uni, uni_to_si_states = T.create_si_to_uni_mapping(projection_distance=0.05)
    uni_to_si, si_to_uni_states = T.create_uni_to_si_mapping(projection_distance=0.05)
    np.testing.assert_allclose(uni_to_si(si_to_uni(dxi, x), x), dxi, atol=1e-12)
    p = uni_to_si_states(x)
    np.testing.assert_allclose(p, x[:2] + 0.05 * np.vstack((np.cos(x[2]), np.sin(x[2]))))
    back = si_to_uni_states(x, p)
    np.testing.assert_allclose(back, x, atol=1e-12)
    assert back is not x


def test_si_to_uni_dynamics_law():
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    dxi = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, 1e-12]])
    dxu = T.create_si_to_uni_dynamics(linear_velocity_gain=2, angular_velocity_limit=1.0)(dxi, x)
    np.testing.assert_allclose(dxu[0], [2.0, 0.0, -2.0])
    np.testing.assert_allclose(dxu[1], [0.0, 1.0, 2.0], atol=1e-9)  # 90 deg -> the limit, 180 deg -> twice
    back = T.create_si_to_uni_dynamics_with_backwards_motion(angular_velocity_limit=1.0)(dxi, x)
    np.testing.assert_allclose(back[:, 2], [-1.0, 0.0], atol=1e-9)  # straight back: no turn


def test_transformations_reject_bad_shapes():
    f = T.create_si_to_uni_dynamics()
    with pytest.raises(ArgumentError, match="states"):
        f(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ArgumentError, match="dxi"):
        f(np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ArgumentError, match="projection_distance"):
        T.create_si_to_uni_mapping(projection_distance=0)


# ---------------------------------------------------------------- controllers
def test_si_position_controller_clamps():
    f = C.create_si_position_controller(velocity_magnitude_limit=0.15)
    out = f(np.zeros((2, 2)), np.array([[1.0, 0.01], [0.0, 0.0]]))
    np.testing.assert_allclose(out, [[0.15, 0.008], [0.0, 0.0]])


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


def test_hybrid_controller_reaches_pose_and_keeps_state():
    f = C.create_pose_controller_hybrid()
    at = M.create_at_pose(position_error=0.03, rotation_error=0.05)
    x = np.array([[0.5, -0.5], [0.2, 0.1], [0.0, 3.0]])
    goal = np.array([[0.0, 0.0], [0.0, 0.5], [1.5, -1.5]])
    for _ in range(1500):
        dxu = f(x, goal)
        x = x + 0.033 * np.vstack((dxu[0] * np.cos(x[2]), dxu[0] * np.sin(x[2]), dxu[1]))
        x[2] = np.arctan2(np.sin(x[2]), np.cos(x[2]))
    assert at(x, goal)[0]
    dxu, state = f(x, goal, in_approach_state=np.array([True, True]))
    assert state.dtype == bool and state.shape == (2,)
    with pytest.raises(ArgumentError, match="position_epsilon"):
        C.create_pose_controller_hybrid(position_error=0.01, position_epsilon=0.02)


def test_parking_controllers_hold_robots_at_pose():
    x = np.array([[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    goal = np.array([[0.01, 0.0], [0.0, 0.0], [0.1, 0.0]])
    for f in (C.create_pose_parking_controller_hybrid(), C.create_pose_parking_controller_clf()):
        dxu = f(x, goal)
        np.testing.assert_array_equal(dxu[:, 0], 0.0)
        assert np.abs(dxu[:, 1]).sum() > 0


# ---------------------------------------------------------------- graph
@pytest.mark.parametrize("make, n, degrees", [(G.completeGL, 5, [4] * 5), (G.cycleGL, 5, [2] * 5), (G.lineGL, 4, [1, 2, 2, 1])])
def test_laplacians(make, n, degrees):
    L = make(n)
    assert L.shape == (n, n)
    np.testing.assert_array_equal(L, L.T)
    np.testing.assert_allclose(L.sum(axis=1), 0)
    np.testing.assert_array_equal(np.diag(L), degrees)


def test_random_graphs_under_seed():
    np.random.seed(5)
    L1 = G.random_connectedGL(8, 3)
    np.random.seed(5)
    np.testing.assert_array_equal(G.random_connectedGL(8, 3), L1)
    assert np.diag(L1).sum() / 2 == 7 + 3
    assert np.sum(np.abs(np.linalg.eigvalsh(L1)) < 1e-9) == 1  # connected: one zero eigenvalue
    L2 = G.randomGL(6, 100)
    assert np.diag(L2).sum() / 2 == 15  # capped at the complete graph
    with pytest.raises(ArgumentError, match="n"):
        G.cycleGL(2)


def test_neighbours():
    p = np.array([[0.0, 0.5, 1.0, 0.3], [0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(G.delta_disk_neighbors(p, 0, 0.5), [1, 3])
    np.testing.assert_array_equal(G.topological_neighbors(G.cycleGL(4), 0), [1, 3])
    with pytest.raises(ArgumentError, match="agent"):
        G.topological_neighbors(G.cycleGL(4), 4)


# ---------------------------------------------------------------- misc
def test_random_poses_spacing_and_seed():
    np.random.seed(1)
    a = M.generate_random_poses(15)
    np.random.seed(1)
    np.testing.assert_array_equal(M.generate_random_poses(15), a)
    d = np.hypot(*(a[:2, :, None] - a[:2, None, :]))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.5 - 1e-12 and np.abs(a[0]).max() <= 1.5 and np.abs(a[1]).max() <= 0.9
    assert np.all((a[2] >= -np.pi) & (a[2] < np.pi))
    with pytest.raises(ArgumentError, match="N"):
        M.generate_random_positions(1000)


@pytest.mark.parametrize("n", [1, 11, 22, 23, 50])
def test_charger_poses_rows(n):
    p = M.generate_initial_poses(n)
    assert p.shape == (3, n)
    d = np.hypot(*(p[:2, :, None] - p[:2, None, :]))
    np.fill_diagonal(d, np.inf)
    assert n == 1 or d.min() >= 0.2 - 1e-12
    assert set(np.round(p[2], 6)) <= {round(np.pi / 2, 6), round(-np.pi / 2, 6)}


def test_at_pose_and_position_checkers():
    x = np.array([[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    goal = np.array([[0.01, 1.0], [0.0, 0.2], [0.1, 0.0]])
    done, mask = M.create_at_pose()(x, goal)
    assert done is False and mask.tolist() == [True, False]
    done, mask = M.create_at_position(position_error=0.25)(x[:2], goal[:2])
    assert done is True and mask.tolist() == [True, True]


def test_rotation_matrix_and_filename(tmp_path):
    R = M.rotation_matrix(np.array([0.0, np.pi / 2]))
    assert R.shape == (3, 3, 2)
    np.testing.assert_allclose(R[:, :, 1] @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    name = M.unique_filename(str(tmp_path / "data"))
    assert name.endswith(".npy") and name.startswith(str(tmp_path / "data_"))


def test_font_size_from_the_axes(make_r):
    r = make_r(2, show_figure=True)
    size = M.determine_font_size(r, 0.1)
    ax, fig = r._axes_handle, r._fig
    ax.apply_aspect()
    expected = 0.1 * ax.get_position().height * fig.get_figheight() * 72 / np.ptp(ax.get_ylim())
    assert size == pytest.approx(expected) and 5 < size < 50


# ---------------------------------------------------------------- sensors
ORIENT = np.array(
    [[-0.04, 0, 0.04, 0.05, 0.04, 0, -0.04], [0.04, 0.06, 0.05, 0, -0.05, -0.06, -0.04],
     [np.pi, np.pi / 2, np.pi / 4, 0, -np.pi / 4, -np.pi / 2, -np.pi]]
)


def test_distance_sensor_geometry_without_noise():
    x = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, np.pi]])
    wall = np.array([[[0.0, 0.3], [1.0, 0.3]]])  # horizontal wall 0.3 m above
    d = S.simulate_distance_sensors(x, wall, ORIENT, 0.11, 0.01, 1.2, 0.0, 0.0, 0.0)
    assert d.shape == (7, 2)
    # Robot 0's front sensor (0.05 m ahead) sees robot 1's circle: centre 0.49, radius 0.055.
    assert d[3, 0] == pytest.approx(0.49 - 0.055 - 0.05)
    # Robot 0's left sensor (0.06 m up) sees the wall 0.24 m away.
    assert d[1, 0] == pytest.approx(0.24)
    d2 = S.simulate_distance_sensors_without_robots(x, wall, ORIENT, 0.11, 0.01, 1.2, 0.0, 0.0, 0.0)
    assert d2[3, 0] == -1.0 and d2[1, 0] == pytest.approx(0.24)
    far = S.simulate_distance_sensors(x, None, ORIENT, 0.11, 0.01, 0.1, 0.0, 0.0, 0.0)
    assert far[1, 0] == -1.0


def test_distance_sensor_noise_rates():
    np.random.seed(0)
    x = np.zeros((3, 400))
    x[0] = np.arange(400) * 10.0  # far apart
    wall = np.array([[[-10.0, 0.5], [5000.0, 0.5]]])
    d = S.simulate_distance_sensors(x, wall, ORIENT, 0.11, 0.01, 1.2, 0.03, 0.035, 0.014)
    left = d[1]  # true distance 0.44
    assert abs(np.mean(left == -1.0) - 0.035) < 0.03
    good = left[(left > 0) & (np.abs(left - 0.44) < 0.1)]
    assert np.std(good) == pytest.approx(0.03 * 0.44, rel=0.25)
    with pytest.raises(ArgumentError, match="distance_sensor_dropout_prob"):
        S.simulate_distance_sensors(x, wall, ORIENT, 0.11, 0.01, 1.2, 0.03, 1.5, 0.0)


def test_robotarium_sensor_getters(make_r):
    r = make_r(2, use_distance_sensors=True, obstacles=np.array([[[-1.5, 0.3], [1.5, 0.3]]]))
    assert np.isnan(r.get_distances()).all() and r.get_distances().shape == (7, 2)
    r.get_poses()
    r.set_velocities([0, 1], np.array([[0.1, 0.1], [0.5, -0.5]]))
    r.step()
    d, e = r.get_distances(), r.get_distance_endpoints()
    assert d.shape == (7, 2) and e.shape == (2, 7, 2) and not np.isnan(d).any()
    np.testing.assert_array_equal(np.isnan(e[0]), d < 0)
    assert r.get_accelerations().shape == (3, 2) and r.get_gyros().shape == (3, 2)
    assert r.get_magnetic_fields().shape == (3, 2)
    o = r.get_orientations()
    assert o.shape == (2,) and np.all((o >= 0) & (o < 360))
    enc = r.get_encoders()
    assert enc.dtype == np.int32 and enc.shape == (2, 2)
    np.testing.assert_array_equal(r.get_accelerations(), r.get_accelerations())  # one reading per step
    acc = r.get_accelerations()
    acc[:] = 0
    assert np.abs(r.get_accelerations()).max() > 1  # a copy; gravity on z
