"""rps.examples: every example runs headless to its end, and the official EKF example's import path works."""

import importlib
import inspect
import os
import pkgutil
import runpy
import subprocess
import sys

import numpy as np
import pytest
import rps.examples
import rps.robotarium as robotarium
from rps.examples._common import DURATION_ENV, duration_s, iterations, limit_wheel_speeds

OK = "No errors or warnings in your simulation!  Your script will run on the Robotarium!"
_NOT_SCRIPTS = ("_common", "uni_ekf")


def _example_modules():
    names = []
    for info in pkgutil.walk_packages(rps.examples.__path__, prefix="rps.examples."):
        if not info.ispkg and info.name.rsplit(".", 1)[-1] not in _NOT_SCRIPTS:
            names.append(info.name)
    return sorted(names)


EXAMPLES = _example_modules()


@pytest.fixture
def quick(monkeypatch, tmp_path):
    """Examples run short, in a scratch folder, with the robots placed directly (no start-up drive)."""
    monkeypatch.setenv(DURATION_ENV, "2")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["example"])
    init = robotarium.Robotarium.__init__

    def placed(self, *args, **kwargs):
        kwargs["skip_initialization"] = True
        init(self, *args, **kwargs)

    monkeypatch.setattr(robotarium.Robotarium, "__init__", placed)
    np.random.seed(3)


def _run_main(module):
    """``python -m module`` in this process (a fresh copy: runpy warns when the module is already imported)."""
    sys.modules.pop(module, None)
    runpy.run_module(module, run_name="__main__")


def test_the_examples_cover_the_official_topics():
    tails = {name.split(".", 2)[2] for name in EXAMPLES}
    for wanted in ("consensus.consensus", "formation_control.formation_control", "leader_follower.leader_follower",
                   "go_to_goal.go_to_point_si", "go_to_goal.go_to_point_uni", "go_to_goal.go_to_pose_clf",
                   "go_to_goal.go_to_pose_hybrid", "barrier_certificates.si_barriers",
                   "barrier_certificates.uni_barriers", "plotting.go_to_pose_with_plotting",
                   "sensors.sensor_readings", "sensors.distance_sensor_avoidance",
                   "state_estimation.dead_reckoning.dead_reckoning",
                   "state_estimation.extended_kalman_filter.ekf_experiment"):
        assert wanted in tails


@pytest.mark.parametrize("module", EXAMPLES)
def test_example_runs_headless_to_its_end(module, quick, capsys):
    _run_main(module)
    out = capsys.readouterr().out
    assert "Your simulation took approximately" in out
    assert OK in out


@pytest.mark.parametrize("module", EXAMPLES)
def test_importing_an_example_runs_nothing(module, monkeypatch):
    def refuse(self, *args, **kwargs):
        raise AssertionError("importing an example built a Robotarium")

    monkeypatch.setattr(robotarium.Robotarium, "__init__", refuse)
    mod = importlib.import_module(module)
    assert callable(mod.main) and mod.__doc__ and "main" in mod.__all__


def test_formation_reaches_its_hexagon(quick, monkeypatch, capsys):
    monkeypatch.setenv(DURATION_ENV, "15")
    _run_main("rps.examples.formation_control.formation_control")
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("Largest formation error"))
    assert float(line.split(":")[1].split()[0]) < 0.03


def test_the_ekf_beats_encoders_alone(quick, monkeypatch, capsys):
    monkeypatch.setenv(DURATION_ENV, "40")
    _run_main("rps.examples.state_estimation.extended_kalman_filter.ekf_experiment")
    rms = {}
    for line in capsys.readouterr().out.splitlines():
        if line.startswith("RMS error, "):
            name, rest = line[len("RMS error, "):].split(": ")
            rms[name] = float(rest.split()[1])
    assert rms["encoders + gyro + GPS"] < rms["encoders only"]


def test_data_saving_writes_its_log(quick, tmp_path):
    from rps.examples.data_saving import leader_follower_save_data as ex

    ex.main()
    with np.load(tmp_path / ex.OUTPUT) as saved:
        steps = iterations(2.0)
        assert saved["spacing"].shape == (ex.N - 1, steps)
        assert saved["poses"].shape == (3, ex.N, steps)


def test_python_dash_m_with_the_start_up_drive(tmp_path):
    env = dict(os.environ, RPS_HEADLESS="1", RPS_REALTIME="0", MPLBACKEND="Agg", **{DURATION_ENV: "1"})
    proc = subprocess.run([sys.executable, "-m", "rps.examples.sensors.sensor_readings"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert OK in proc.stdout


def test_resilient_run_gives_the_verdict(tmp_path):
    import rps.examples.sensors.distance_sensor_avoidance as ex

    from resilient.run import dry_run as runner

    opts = runner.RunOptions(echo=False, figures=False, timeout_s=300.0, env=((DURATION_ENV, "1"),))
    result = runner.run_script(ex.__file__, tmp_path / "run", opts)
    summary = runner.summarize(result)
    assert result.returncode == 0
    assert summary["verdict"] == "ok"


# ---------------------------------------------------------------- the official EKF example's companion module
def test_official_import_path_and_constructor():
    from rps.examples.state_estimation.extended_kalman_filter.uni_ekf import UnicycleEKF

    x0 = np.array([[-1.25], [-0.75], [0.0]])
    ekf = UnicycleEKF(initial_state=x0.flatten(), initial_covariance=np.zeros((3, 3)), b=0.11, r=0.016,
                      M=np.eye(2) * 1e-3, Q=np.eye(3) * 1e-4)
    assert ekf.state.shape == (3,) and ekf.P.shape == (3, 3)
    ekf.state[0] = 5.0
    assert x0[0, 0] == -1.25  # the filter keeps its own copy


def test_method_signatures_match_the_official():
    from rps.examples.state_estimation.extended_kalman_filter.uni_ekf import UnicycleEKF

    expected = {
        "__init__": ["self", "initial_state", "initial_covariance", "b", "r", "M", "Q"],
        "predict": ["self", "v", "w", "dt"],
        "update_gps": ["self", "gps_measurement", "R_gps"],
        "update_gyro": ["self", "yaw_rate", "dt", "R_gyro"],
        "update_orientation": ["self", "orientation", "R_orientation"],
        "update_range": ["self", "beacon_position", "range_measurement", "R_range"],
    }
    for name, params in expected.items():
        assert list(inspect.signature(getattr(UnicycleEKF, name)).parameters) == params


def _ekf(P=None):
    from rps.examples.state_estimation.extended_kalman_filter.uni_ekf import UnicycleEKF

    P = np.zeros((3, 3)) if P is None else P
    return UnicycleEKF(np.array([0.0, 0.0, np.pi / 2]), P, b=0.11, r=0.016, M=np.eye(2) * 1e-2, Q=np.eye(3) * 1e-3)


def test_predict_moves_along_the_heading_and_grows_the_covariance():
    ekf = _ekf()
    ekf.predict(0.1, 0.5, 0.033)
    np.testing.assert_allclose(ekf.state, [0.0, 0.0033, np.pi / 2 + 0.0165], atol=1e-15)
    assert np.all(np.linalg.eigvalsh(ekf.P) > 0)
    np.testing.assert_allclose(ekf.P, ekf.P.T, rtol=0, atol=1e-15)
    ekf.predict(0.0, 100.0, 0.1)  # a turn past pi wraps
    assert -np.pi <= ekf.state[2] <= np.pi


def test_gps_update_pulls_toward_the_fix_and_shrinks_the_covariance():
    ekf = _ekf(P=np.eye(3) * 0.01)
    before = np.trace(ekf.P)
    ekf.update_gps(np.array([0.1, -0.1]), np.eye(2) * 0.01)
    np.testing.assert_allclose(ekf.state[:2], [0.05, -0.05])
    assert np.trace(ekf.P) < before
    np.testing.assert_allclose(ekf.covariance, ekf.P)


def test_gyro_and_orientation_updates_correct_the_heading():
    ekf = _ekf(P=np.eye(3) * 0.01)
    ekf.update_gyro(1.0, 0.1, 0.01)  # the gyro turned 0.1 rad, the estimate did not: half of it is believed
    np.testing.assert_allclose(ekf.state[2], np.pi / 2 + 0.05)
    ekf.update_gyro(0.0, 0.1, np.array([[0.01]]))  # a 1 x 1 variance works too
    ekf = _ekf(P=np.eye(3) * 0.01)
    ekf.update_orientation(np.pi / 2 + 0.2, 0.01)
    np.testing.assert_allclose(ekf.state[2], np.pi / 2 + 0.1)
    with pytest.raises(ValueError, match="R_orientation"):
        ekf.update_orientation(0.0, np.eye(2))


def test_range_and_bearing_updates_agree_with_a_true_beacon():
    ekf = _ekf(P=np.eye(3) * 0.01)
    beacon = np.array([1.0, 0.0])
    ekf.update_range(beacon, 1.0, 1e-4)  # the measured range is the predicted one: no change
    np.testing.assert_allclose(ekf.state, [0.0, 0.0, np.pi / 2], atol=1e-12)
    ekf.update_bearing(beacon, -np.pi / 2, 1e-4)
    np.testing.assert_allclose(ekf.state, [0.0, 0.0, np.pi / 2], atol=1e-12)
    ekf.update_range(beacon, 0.9, 1e-4)  # 0.1 m closer than predicted: the estimate moves toward the beacon
    assert 0.04 < ekf.state[0] < 0.1  # by P / (P + R) of the 0.1 m (P already halved twice by the updates above)


def test_bad_constructor_arguments_are_named():
    from rps.examples.state_estimation.extended_kalman_filter.uni_ekf import UnicycleEKF

    with pytest.raises(ValueError, match="initial_state"):
        UnicycleEKF(np.zeros(2), np.zeros((3, 3)), 0.11, 0.016, np.eye(2), np.eye(3))
    with pytest.raises(ValueError, match="M"):
        UnicycleEKF(np.zeros(3), np.zeros((3, 3)), 0.11, 0.016, np.eye(3), np.eye(3))


# ---------------------------------------------------------------- helpers
def test_limit_wheel_speeds_scales_only_what_is_over():
    r = robotarium.Robotarium
    dxu = np.array([[0.1, 0.2, -0.2, 0.0], [0.0, 3.0, -3.0, 20.0]])
    out = limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY)
    np.testing.assert_array_equal(out[:, 0], dxu[:, 0])
    wheels = np.abs(np.vstack((2 * out[0] - r.BASE_LENGTH * out[1], 2 * out[0] + r.BASE_LENGTH * out[1])))
    assert np.all(wheels / (2 * r.WHEEL_RADIUS) <= r.MAX_WHEEL_VELOCITY)
    for k in (1, 2, 3):  # same direction: a scaled copy
        a, b = out[:, k], dxu[:, k]
        assert abs(a[0] * b[1] - a[1] * b[0]) < 1e-12 and a @ b > 0


def test_duration_env(monkeypatch):
    monkeypatch.delenv(DURATION_ENV, raising=False)
    assert duration_s(7.0) == 7.0
    monkeypatch.setenv(DURATION_ENV, "0.99")
    assert iterations(60.0) == 30
    for bad in ("soon", "-1", "0", "nan"):
        monkeypatch.setenv(DURATION_ENV, bad)
        with pytest.raises(ValueError, match=DURATION_ENV):
            duration_s(1.0)


# ---------------------------------------------------------------- scripts/official_examples.py's parsing
def _side_by_side():
    import importlib.util
    from pathlib import Path

    if "official_examples" not in sys.modules:
        path = Path(__file__).resolve().parents[2] / "scripts" / "official_examples.py"
        spec = importlib.util.spec_from_file_location("official_examples", path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules["official_examples"] = mod  # dataclasses look their module up there
        spec.loader.exec_module(mod)
    return sys.modules["official_examples"]


def test_parse_debug_reads_steps_verdict_and_tally():
    parse = _side_by_side().parse_debug
    warn = ["Your simulation took approximately 42.90 real seconds to execute.", "",
            "No hard errors detected, your script will run on the Robotarium!", "",
            "WARNING: 19 out of 1300 (~1%) timesteps had velocity command(s) exceed actuator limits."]
    got = parse(warn)
    assert got["steps"] == 1300 and got["verdict"] == "warnings"
    assert got["tally"] == {"robots_too_close": 0, "robots_outside_boundaries": 0, "exceeded_actuator_limits": 19}
    errors = ["Your simulation took approximately 64.98 real seconds to execute.", "",
              "Errors detected, your script will NOT run on the Robotarium!", "", "Errors:",
              "\t Simulation had 42594 time steps where robots were too close (potential collision).", "",
              "Please fix the noted errors in your simulation; otherwise, your experiment will be rejected."]
    got = parse(errors)
    assert got["steps"] == 1969 and got["verdict"] == "errors"
    assert got["tally"] == {"robots_too_close": 42594, "robots_outside_boundaries": 0,
                            "exceeded_actuator_limits": None}  # not printed with hard errors
    assert parse(["Your simulation took approximately 0.33 real seconds to execute.", OK])["tally"] == dict.fromkeys(
        ("robots_too_close", "robots_outside_boundaries", "exceeded_actuator_limits"), 0)
    assert parse(["no debug here"])["verdict"] is None


def test_first_difference():
    first = _side_by_side().first_difference
    assert first(["a", "b"], ["a", "b"]) is None
    assert first(["a", "b"], ["a", "c"]) == (2, "b", "c")
    assert first(["a"], ["a", "x"]) == (2, None, "x")


def test_sitecustomize_quiets_pyplot_only_when_a_script_imports_it(tmp_path):
    # The harness must not charge a script that never plots for pyplot's import (ours needs none
    # headless), and a script that does plot gets the no-op draw_idle / show on both sides.
    import subprocess
    from pathlib import Path

    (tmp_path / "sitecustomize.py").write_text(_side_by_side()._SITECUSTOMIZE, encoding="utf-8")
    probe = (
        "import sys\n"
        "print('matplotlib.pyplot' in sys.modules)\n"
        "import matplotlib.pyplot as plt\n"
        "from matplotlib.backend_bases import FigureCanvasBase\n"
        "fig = plt.figure()\n"
        "print(plt.show.__name__, type(fig.canvas).draw_idle.__name__, FigureCanvasBase.draw_idle.__name__)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "MPLBACKEND": "Agg", "OFFICIAL_EXAMPLES_PATCH": "canvases"}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True,
                         cwd=Path(tmp_path))
    assert out.stdout.split() == ["False", "<lambda>", "<lambda>", "<lambda>"], out.stderr
    env["OFFICIAL_EXAMPLES_PATCH"] = ""  # negative control: matplotlib's own methods
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True,
                         cwd=Path(tmp_path))
    assert out.stdout.split() == ["False", "show", "draw_idle", "draw_idle"], out.stderr
