"""V1 legacy names, the RPS_* environment variables, and import hygiene."""

import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rps import compat
from rps.errors import ArgumentError, LegacyNameWarning

V1_DEFAULTS = {
    "create_single_integrator_barrier_certificate": {
        "barrier_gain": 100,
        "safety_radius": 0.17,
        "magnitude_limit": 0.2,
    },
    "create_unicycle_barrier_certificate": {
        "barrier_gain": 100,
        "safety_radius": 0.12,
        "projection_distance": 0.05,
        "magnitude_limit": 0.2,
    },
    "create_uni_to_si_dynamics": {"projection_distance": 0.05},
    "create_clf_unicycle_position_controller": {"linear_velocity_gain": 0.8, "angular_velocity_gain": 3},
    "create_clf_unicycle_pose_controller": {
        "approach_angle_gain": 1,
        "desired_angle_gain": 2.7,
        "rotation_error_gain": 1,
    },
    "generate_initial_conditions": {"spacing": 0.3, "width": 3, "height": 1.8},
    "at_pose": {"position_error": 0.05, "rotation_error": 0.2},
    "at_position": {"position_error": 0.02},
}

V1_HOMES = {
    "rps.utilities.transformations": ["create_uni_to_si_dynamics"],
    "rps.utilities.controllers": [
        "create_clf_unicycle_position_controller",
        "create_clf_unicycle_pose_controller",
        "create_hybrid_unicycle_pose_controller",
    ],
    "rps.utilities.graph": ["cycle_GL"],
    "rps.utilities.misc": ["generate_initial_conditions", "at_pose", "at_position", "determine_marker_size"],
}


@pytest.mark.parametrize("name", sorted(V1_DEFAULTS))
def test_v1_defaults(name):
    params = inspect.signature(getattr(compat, name)).parameters
    for p, default in V1_DEFAULTS[name].items():
        assert params[p].default == default, (name, p)


@pytest.mark.parametrize("module, names", sorted(V1_HOMES.items()))
def test_v1_names_importable_where_v1_had_them(module, names):
    namespace = {}
    exec(f"from {module} import *", namespace)
    for name in names:
        assert namespace[name] is getattr(compat, name)


def test_each_legacy_name_warns_once_naming_the_replacement():
    x = np.array([[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    with pytest.warns(LegacyNameWarning, match="cycleGL") as record:
        L = compat.cycle_GL(4)
        compat.cycle_GL(5)
    assert len(record) == 1
    np.testing.assert_array_equal(L, __import__("rps.utilities.graph", fromlist=["cycleGL"]).cycleGL(4))
    with pytest.warns(LegacyNameWarning, match="create_at_pose"):
        done = compat.at_pose(x, x)
    assert np.size(done) == 2  # the V1 idiom: np.size(at_pose(...)) == N
    with pytest.warns(LegacyNameWarning, match="generate_random_poses"):
        p = compat.generate_initial_conditions(4)
    assert p.shape == (3, 4)


def test_v1_controllers_and_maps_work():
    x = np.array([[0.0], [0.0], [0.0]])
    with pytest.warns(LegacyNameWarning):
        f = compat.create_clf_unicycle_position_controller()
    np.testing.assert_allclose(f(x, np.array([[1.0], [0.0]])), [[0.8], [0.0]])
    with pytest.warns(LegacyNameWarning):
        g = compat.create_uni_to_si_dynamics()
    np.testing.assert_allclose(g(np.array([[1.0], [2.0]]), x), [[1.0], [0.1]])
    with pytest.warns(LegacyNameWarning):
        h = compat.create_hybrid_unicycle_pose_controller()
    assert h(x, np.array([[0.5], [0.0], [0.0]])).shape == (2, 1)


def test_v1_barrier_wrappers_call_v2():
    with pytest.warns(LegacyNameWarning, match="create_uni_barrier_certificate_with_boundary"):
        f = compat.create_unicycle_barrier_certificate_with_boundary()
    x = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, np.pi]])
    out = f(np.array([[0.1, 0.1], [0.0, 0.0]]), x)
    assert out.shape == (2, 2) and np.all(np.isfinite(out))


def test_figure_and_axes_v1_attributes_warn(make_r):
    r = make_r(2, show_figure=True)
    with pytest.warns(LegacyNameWarning, match="_axes_handle"):
        assert r.axes is r._axes_handle
    with pytest.warns(LegacyNameWarning, match="_fig"):
        assert r.figure is r._fig


# ---------------------------------------------------------------- environment
def test_headless_figure_is_usable_without_pyplot(make_r):
    import matplotlib
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    r = make_r(3, show_figure=True)
    assert r._fig.canvas.__class__.__name__ == "FigureCanvasAgg"
    r._axes_handle.scatter([0.0], [0.0])
    r._axes_handle.text(0.0, 0.5, "goal")
    r._fig.canvas.draw()
    assert plt.get_fignums() == before and matplotlib.get_backend().lower() == "agg"
    assert r._axes_handle.get_xlim() == pytest.approx((-1.65, 1.65))
    assert not r._axes_handle.axison


def test_axes_exist_even_with_show_figure_off(make_r):
    r = make_r(2, show_figure=False)
    assert r._figure is None
    r._axes_handle.plot([0, 1], [0, 1])  # as on the testbed, where the figure is always drawn
    assert r._figure is not None


@pytest.mark.parametrize(
    "var, value, attr, expected",
    [
        ("RPS_SHOW_FIGURE", "1", "show_figure", True),
        ("RPS_SHOW_FIGURE", "0", "show_figure", False),
        ("RPS_REALTIME", "1", "sim_in_real_time", True),
        ("RPS_REALTIME", "off", "sim_in_real_time", False),
    ],
)
def test_overrides(monkeypatch, make_r, var, value, attr, expected):
    monkeypatch.setenv(var, value)
    r = make_r(2, show_figure=not expected, sim_in_real_time=not expected)
    assert getattr(r, attr) is expected


def test_bad_environment_value_names_the_variable(monkeypatch, make_r):
    monkeypatch.setenv("RPS_REALTIME", "maybe")
    with pytest.raises(ArgumentError, match="RPS_REALTIME"):
        make_r(2)
    monkeypatch.setenv("RPS_REALTIME", "0")
    monkeypatch.setenv("RPS_VIDEO", "out.avi")
    with pytest.raises(ArgumentError, match="RPS_VIDEO"):
        make_r(2)


def test_video_is_written(monkeypatch, make_r, tmp_path):
    target = tmp_path / "run.gif"
    monkeypatch.setenv("RPS_VIDEO", str(target))
    r = make_r(2, show_figure=False)
    assert r.show_figure  # a video forces the figure on
    for _ in range(7):
        r.get_poses()
        r.set_velocities([0, 1], np.array([[0.1, 0.1], [0.2, 0.0]]))
        r.step()
    r.debug()
    from PIL import Image

    with Image.open(target) as im:
        assert im.n_frames == 3  # every third step


def test_mp4_without_ffmpeg_falls_back_to_gif(monkeypatch, make_r, tmp_path):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    monkeypatch.setenv("RPS_VIDEO", str(tmp_path / "run.mp4"))
    with pytest.warns(RuntimeWarning, match="ffmpeg"):
        r = make_r(2)
    r.get_poses()
    r.step()
    r.debug()
    assert (tmp_path / "run.gif").exists()


def test_report_file_written_by_debug(monkeypatch, make_r, tmp_path, capsys):
    target = tmp_path / "sub" / "report.json"
    monkeypatch.setenv("RPS_REPORT", str(target))
    r = make_r(2)
    r.get_poses()
    r.step()
    r.debug()
    data = json.loads(target.read_text())
    assert data["iterations"] == 1 and data["verdict"] == "ok" and data["rps"] == "local-shim"
    assert capsys.readouterr().out.startswith("Your simulation took approximately 0.03 real seconds to execute.\n")


# ---------------------------------------------------------------- subprocesses
# The start-up cache's two variables stay (tests/conftest.py: off, in a folder of this session).
ENV = {k: v for k, v in os.environ.items() if not k.startswith("RPS_") or k in ("RPS_STARTUP_CACHE", "RPS_CACHE_DIR")}
ENV.update(RPS_HEADLESS="1", RPS_REALTIME="0")


def _python(*args, code=None, cwd=None, env=None):
    cmd = [sys.executable, *args] + (["-c", code] if code else [])
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env or ENV, timeout=120)


def test_import_changes_no_global_state():
    code = (
        "import numpy as np, matplotlib, sys\n"
        "s = np.random.get_state()[1].copy(); b = matplotlib.get_backend()\n"
        "import rps, rps.robotarium, rps.compat\n"
        "from rps.utilities import misc, controllers, graph, transformations, sensors, barrier_certificates\n"
        "assert (np.random.get_state()[1] == s).all()\n"
        "assert matplotlib.get_backend() == b\n"
        "assert 'matplotlib.pyplot' not in sys.modules or not __import__('matplotlib.pyplot').pyplot.get_fignums()\n"
        "assert 'cvxpy' not in sys.modules, 'cvxpy imported at import time'\n"
        "print('clean')\n"
    )
    env = {k: v for k, v in ENV.items() if k != "MPLBACKEND"}
    res = _python(code=code, env=env)
    assert res.returncode == 0, res.stderr
    assert "clean" in res.stdout


def test_argument_errors_survive_python_O():
    code = (
        "import rps.robotarium as r\n"
        "from rps.errors import ArgumentError\n"
        "try:\n    r.Robotarium(number_of_robots=99)\n"
        "except AssertionError as e:\n    print('raised', type(e).__name__, e)\n"
    )
    res = _python("-O", code=code)
    assert res.returncode == 0, res.stderr
    assert "raised RobotCountError number_of_robots" in res.stdout


SCRIPTS = Path(__file__).parent / "scripts"


@pytest.mark.parametrize(
    "script, verdict",
    [
        ("go_to_point.py", "Your script will run on the Robotarium!"),
        ("consensus_cycle.py", "Your script will run on the Robotarium!"),
        ("formation_control.py", "Your script will run on the Robotarium!"),
        ("leader_follower.py", "your script will run on the Robotarium!"),
    ],
)
def test_example_scripts_run_as_on_the_testbed(script, verdict, tmp_path):
    env = dict(ENV, RPS_REPORT=str(tmp_path / "report.json"))
    res = _python(str(SCRIPTS / script), cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stderr
    assert verdict in res.stdout and "NOT run" not in res.stdout
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["verdict"] in ("ok", "warnings") and report["iterations"] > 100
    assert report["errors"]["robots_too_close"] == 0 and report["errors"]["robots_outside_boundaries"] == 0


def test_v1_script_dry_runs_with_warnings(tmp_path):
    script = tmp_path / "v1.py"
    script.write_text(
        "import numpy as np\n"
        "import rps.robotarium as robotarium\n"
        "from rps.utilities.transformations import *\n"
        "from rps.utilities.barrier_certificates import *\n"
        "from rps.utilities.misc import *\n"
        "N = 3\n"
        "ic = np.array([[0.0, 0.5, -0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])\n"
        "r = robotarium.Robotarium(N, False, False, ic)\n"
        "uni_barrier = create_unicycle_barrier_certificate()\n"
        "uni_to_si = create_uni_to_si_dynamics()\n"
        "for _ in range(20):\n"
        "    x = r.get_poses()\n"
        "    r.set_velocities(np.arange(N), uni_barrier(np.zeros((2, N)), x))\n"
        "    r.step()\n"
        "print('at pose', np.size(at_pose(r.get_poses(), ic, rotation_error=100)))\n"
        "r.call_at_scripts_end()\n"
    )
    res = _python(str(script), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "at pose 3" in res.stdout and "Your script will run on the Robotarium!" in res.stdout
    for name in (
        "positional",
        "create_unicycle_barrier_certificate",
        "create_uni_to_si_dynamics",
        "at_pose",
        "call_at_scripts_end",
    ):
        assert res.stderr.count(f"{name}") >= 1, name
    assert res.stderr.count("LegacyNameWarning") == 5


# ---------------------------------------------------------------- headless drawing costs nothing unseen
def test_headless_figure_is_built_only_when_asked_for(make_r):
    r = make_r(3, show_figure=True)
    assert r.show_figure and r._figure is None  # nobody looked at it yet
    for _ in range(3):
        r.get_poses()
        r.set_velocities(np.arange(3), np.array([[0.1, 0.1, 0.1], [0.5, 0.0, -0.5]]))
        r.step()
    fig = r._fig  # built now, showing the current poses
    assert r._figure is not None and r._axes_handle is fig.axes[0]
    centre = r._figure.chassis[0].get_xy()[:4].mean(axis=0)
    np.testing.assert_allclose(centre, r.get_poses()[:2, 0], atol=1e-12)


def test_headless_import_of_a_figure_script_skips_matplotlib():
    """A headless dry run that never looks at its figure does not import matplotlib."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "import rps.robotarium as robotarium\n"
        "r = robotarium.Robotarium(number_of_robots=2, show_figure=True, sim_in_real_time=True,\n"
        "    initial_conditions=np.array([[0., .5], [0., 0.], [0., 0.]]), skip_initialization=True)\n"
        "for _ in range(3):\n"
        "    r.get_poses(); r.set_velocities(np.arange(2), np.zeros((2, 2))); r.step()\n"
        "print('matplotlib' in sys.modules)\n"
    )
    env = {**os.environ, "RPS_HEADLESS": "1", "RPS_REALTIME": "0"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_lazy_patches_follow_the_poses_when_drawn_or_read(make_r):
    r = make_r(2, show_figure=True)
    ax = r._axes_handle
    half = r.ROBOT_DIAMETER / 2
    for _k in range(5):
        r.get_poses()
        r.set_velocities(np.arange(2), np.array([[0.1, -0.05], [1.0, 0.3]]))
        r.step()
    p = r.get_poses()
    for i in range(2):
        c, s = np.cos(p[2, i]), np.sin(p[2, i])
        # The chassis corner (+half, +half) of the body frame, in the world.
        corner = p[:2, i] + half * np.array([c - s, s + c])
        np.testing.assert_allclose(r._figure.chassis[i].get_xy()[0], corner, atol=1e-12)
    # A patch the script moves itself keeps its vertices until the next step.
    mine = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]])
    r._figure.chassis[0].set_xy(mine)
    np.testing.assert_array_equal(r._figure.chassis[0].get_xy()[:4], mine)
    r.set_velocities(np.arange(2), np.zeros((2, 2)))
    r.step()
    assert not np.allclose(r._figure.chassis[0].get_xy()[:4], mine)
    # Rendering works with the lazy patches (what a video frame or savefig does).
    import io

    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png")
    assert buf.tell() > 0
