"""Golden probes: named calls of the public Robotarium simulator V2 API, run on either `rps`.

This module is our own code. It imports ``rps`` lazily, so the same probes run against the
official simulator (``scripts/make_golden.py`` puts it on ``sys.path`` in a subprocess and
writes ``tests/golden/``) and against ours (``tests/rps_shim/test_golden.py``). It depends on
numpy and the standard library only, and touches nothing but the public V2 surface plus the
documented attributes ``_iteration`` and ``_errors`` of a Robotarium.

Each probe seeds the global ``np.random`` and Python ``random`` with its own seed, makes its
calls and returns a flat dict of plain outputs (arrays, numbers, strings, captured stdout,
raised error classes). The runner then adds fingerprints of both global random states, so a
probe also checks that ``rps`` draws the same random numbers, in the same order, as the
official. Probe inputs come from private ``np.random.RandomState`` streams, never from the
global one.

Every probe has a ``cert`` kind saying how a certificate enters it:

``"none"``
    no certificate QP: compared everywhere to 1e-9 (exact for integers, strings, states).
``"qp"``
    one certificate call: in our default (exact) mode compared through the QP objective
    (keys ``qp_*``, see :func:`si_objective`; the raw answer, keys ``cert_*``, is not
    compared there); under ``solver="testbed"`` everything to 1e-9.
``"loop"``
    a user's closed loop through certificates: compared only under the testbed-identical
    certificate (``solver="testbed"``), to 1e-9.
``"startup"``
    the start-up drive of ``Robotarium(...)``: an official call, so compared to 1e-9 in
    the default mode (our extras must not change it) and under ``RPS_CERTIFICATE=testbed``.

Run as a script (``python probes.py --out DIR [--only SUBSTR]``) it writes ``DIR/golden.npz``
and ``DIR/golden.json`` for whatever ``rps`` it imports.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import platform
import random
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CERT_OPTIONS",
    "PROBES",
    "ErrorOut",
    "Probe",
    "encode",
    "environment",
    "run_probe",
    "si_objective",
    "source_digest",
]

#: Extra keyword arguments given to every certificate factory a probe creates. Empty for the
#: official; the tests set ``{"solver": "testbed"}`` to reach our testbed-identical solver.
CERT_OPTIONS: dict[str, Any] = {}

Out = dict[str, Any]


@dataclass(frozen=True)
class ErrorOut:
    """A call raised: ``names`` is the exception class and its bases (most derived first)."""

    names: tuple[str, ...]


@dataclass(frozen=True)
class Probe:
    """A named probe: ``func(**kwargs)`` run after seeding both global generators with ``seed``."""

    id: str
    func: Callable[..., Out]
    kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    cert: str = "none"

    @property
    def area(self) -> str:
        return self.id.split("-", 1)[0]


# ----------------------------------------------------------------------------- helpers


def _rps(name: str) -> Any:
    """Import ``rps.<name>`` from whichever rps is on the path."""
    import importlib

    return importlib.import_module(f"rps.{name}")


def _attempt(fn: Callable[[], Any]) -> Any:
    """``fn()``, or an :class:`ErrorOut` naming what it raised."""
    try:
        return fn()
    except Exception as exc:  # noqa: BLE001 - the class is the output
        return ErrorOut(tuple(c.__name__ for c in type(exc).__mro__ if c is not object))


def _cert(factory: Callable[..., Any], **kwargs: Any) -> Any:
    """A certificate from ``factory`` with the probe's arguments plus :data:`CERT_OPTIONS`."""
    return factory(**kwargs, **CERT_OPTIONS)


def _poses(rs: np.random.RandomState, n: int, w: float = 2.6, h: float = 1.6) -> np.ndarray:
    """``n`` uniform poses in a ``w`` x ``h`` box, headings in [-pi, pi)."""
    return np.vstack((rs.uniform(-w / 2, w / 2, n), rs.uniform(-h / 2, h / 2, n), rs.uniform(-np.pi, np.pi, n)))


def _spaced_poses(rs: np.random.RandomState, n: int, spacing: float, w: float = 2.8, h: float = 1.6) -> np.ndarray:
    """``n`` poses at least ``spacing`` apart (own rejection sampler on a private stream)."""
    pts: list[np.ndarray] = []
    while len(pts) < n:
        c = np.array([rs.uniform(-w / 2, w / 2), rs.uniform(-h / 2, h / 2)])
        if all(np.linalg.norm(c - p) >= spacing for p in pts):
            pts.append(c)
    return np.vstack((np.array(pts).T, rs.uniform(-np.pi, np.pi, n)))


def _capture(fn: Callable[[], Any]) -> tuple[Any, str]:
    """``fn()`` with its stdout captured (and warnings silenced)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        value = _attempt(fn)
    return value, buf.getvalue()


def _robotarium(**kwargs: Any) -> tuple[Any, str]:
    """A headless, unpaced Robotarium and what its constructor printed."""
    robotarium = _rps("robotarium")
    kwargs.setdefault("show_figure", False)
    kwargs.setdefault("sim_in_real_time", False)
    return _capture(lambda: robotarium.Robotarium(**kwargs))


def si_objective(dxi_out: np.ndarray, dxi_hat: np.ndarray) -> Out:
    """QP diagnostics in the single-integrator domain where the certificates solve.

    ``qp_J`` is the certificate's objective ``||v - v_hat||^2`` (summed over robots),
    ``qp_vhat2`` is ``||v_hat||^2`` (so ``qp_J - qp_vhat2`` is the cvxopt primal objective
    ``v'v - 2 v_hat'v`` whose relative gap the official stops at), ``qp_v`` the solution
    itself (2 x N, m/s).
    """
    v = np.asarray(dxi_out, dtype=float)
    vh = np.asarray(dxi_hat, dtype=float)
    return {"qp_J": float(np.sum((v - vh) ** 2)), "qp_vhat2": float(np.sum(vh**2)), "qp_v": v.copy()}


def _uni_si(dxu: np.ndarray, x: np.ndarray, d: float) -> np.ndarray:
    """Unicycle commands mapped to the velocity of the point ``d`` ahead (public V2 mapping)."""
    t = _rps("utilities.transformations")
    uni_to_si_dyn, _ = t.create_uni_to_si_mapping(projection_distance=d)
    return np.asarray(uni_to_si_dyn(dxu, x))


# ----------------------------------------------------------------------------- constants

_CONSTANTS = (
    "TIME_STEP MAX_LINEAR_VELOCITY ROBOT_DIAMETER WHEEL_RADIUS BASE_LENGTH COLLISION_DIAMETER COLLISION_OFFSET "
    "BOUNDARIES CENTER_OFFSET DISTANCE_SENSOR_ERROR DISTANCE_SENSOR_DROPOUT_PROB DISTANCE_SENSOR_OUTLIER_PROB "
    "DISTANCE_SENSOR_RANGE DISTANCE_SENSORS_ORIENTATION ENCODER_COUNTS_PER_REVOLUTION MOTOR_GEAR_RATIO "
    "IMU_ORIENTATION ENCODER_NOISE_STD ACCELEROMETER_NOISE_STDS GYRO_NOISE_STDS MAGNETOMETER_NOISE_STDS "
    "MAGNETOMETER_Z_AVG MAGNETOMETER_XY_AVG ORIENTATION_NOISE_STD MAX_WHEEL_VELOCITY MAX_ANGULAR_VELOCITY"
).split()


def p_constants(owner: str) -> Out:
    mod = _rps(owner)
    cls = mod.ARobotarium if owner == "robotarium_abc" else mod.Robotarium
    return {name: getattr(cls, name) for name in _CONSTANTS}


# ----------------------------------------------------------------------------- surface


def p_star_import(module: str) -> Out:
    """What ``from rps.<module> import *`` gives a script: the names of rps's own functions and classes.

    Compared as a subset (keys ``subset_*``): ours may offer more, never less.
    """
    ns: dict[str, Any] = {}
    exec(f"from rps.{module} import *", ns)  # noqa: S102 - the star import is what is probed
    own = sorted(k for k, v in ns.items()
                 if not k.startswith("__") and str(getattr(v, "__module__", "") or "").split(".")[0] == "rps")
    return {"subset_names": "\n".join(own)}


def p_public_attributes() -> Out:
    """Public names of the Robotarium class and of an instance (subset: ours may offer more)."""
    robotarium = _rps("robotarium")
    r, _ = _robotarium(number_of_robots=2, initial_conditions=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]]),
                       skip_initialization=True, use_distance_sensors=True)
    cls_names = sorted(n for n in dir(robotarium.Robotarium) if not n.startswith("_"))
    inst_names = sorted({n for n in vars(r) if not n.startswith("_")} | set(cls_names))
    documented = [n for n in ("_iteration", "_errors") if hasattr(r, n)]
    return {"subset_class": "\n".join(cls_names), "subset_instance": "\n".join(inst_names),
            "subset_documented": "\n".join(documented)}


# ----------------------------------------------------------------------------- misc


def p_generate_initial_poses(n: int, **kw: Any) -> Out:
    misc = _rps("utilities.misc")
    return {"poses": _attempt(lambda: misc.generate_initial_poses(n, **kw))}


def p_generate_random_poses(n: int, **kw: Any) -> Out:
    misc = _rps("utilities.misc")
    return {"poses": _attempt(lambda: misc.generate_random_poses(n, **kw))}


def p_generate_random_positions(n: int, **kw: Any) -> Out:
    misc = _rps("utilities.misc")
    return {"positions": _attempt(lambda: misc.generate_random_positions(n, **kw))}


def p_at_pose(seed: int, n: int, **kw: Any) -> Out:
    misc = _rps("utilities.misc")
    rs = np.random.RandomState(seed)
    goal = _poses(rs, n)
    # states near the goal: position offsets straddle 0.05, heading offsets straddle 0.2 and wrap past pi
    offsets = np.vstack((rs.uniform(-0.06, 0.06, (2, n)), rs.uniform(-0.3, 0.3, n) + 2 * np.pi * rs.randint(-1, 2, n)))
    states = goal + offsets
    check = misc.create_at_pose(**kw)
    done, idxs = check(states, goal)
    d2, i2 = check(goal, goal)
    return {"done": done, "idxs": idxs, "done_at_goal": d2, "idxs_at_goal": i2,
            "bad_rows": _attempt(lambda: check(states[:2], goal))}


def p_at_position(seed: int, n: int, **kw: Any) -> Out:
    misc = _rps("utilities.misc")
    rs = np.random.RandomState(seed)
    goal = _poses(rs, n)[:2]
    states = _poses(rs, n)
    states[:2] = goal + rs.uniform(-0.06, 0.06, (2, n))
    check = misc.create_at_position(**kw)
    done, idxs = check(states, goal)
    d2, i2 = check(states[:2], goal)
    return {"done": done, "idxs": idxs, "done_2row": d2, "idxs_2row": i2,
            "bad_rows": _attempt(lambda: check(states, states))}


def p_rotation_matrix() -> Out:
    misc = _rps("utilities.misc")
    return {"scalar": misc.rotation_matrix(0.3), "vector": misc.rotation_matrix(np.array([-4.0, 0.0, np.pi, 7.5])),
            "matrix": misc.rotation_matrix(np.array([[0.1, 0.2], [0.3, 0.4]])),
            "empty": misc.rotation_matrix(np.array([])), "list": misc.rotation_matrix([0.5, -0.5])}


def p_unique_filename() -> Out:
    misc = _rps("utilities.misc")
    name = misc.unique_filename("run")
    # the time stamp varies; its shape does not
    import re

    ok = re.fullmatch(r"run_\d{4}_\d{2}_\d{2}_\d{2}_\d{2}_\d{2}\.npy", name)
    return {"pattern_ok": ok is not None, "length": len(name)}


def p_determine_font_size() -> Out:
    misc = _rps("utilities.misc")
    r, _ = _robotarium(number_of_robots=2, show_figure=True, skip_initialization=True,
                       initial_conditions=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]]))
    import matplotlib.pyplot as plt

    out = {"size_0_1": misc.determine_font_size(r, 0.1), "size_0_25": misc.determine_font_size(r, 0.25)}
    plt.close("all")
    return out


# ----------------------------------------------------------------------------- graph


def p_graph_laplacians(n: int) -> Out:
    g = _rps("utilities.graph")
    return {"complete": _attempt(lambda: g.completeGL(n)), "cycle": _attempt(lambda: g.cycleGL(n)),
            "line": _attempt(lambda: g.lineGL(n))}


def p_random_connectedGL(v: int, e: int) -> Out:
    g = _rps("utilities.graph")
    return {"L": _attempt(lambda: g.random_connectedGL(v, e))}


def p_randomGL(v: int, e: int) -> Out:
    g = _rps("utilities.graph")
    return {"L": _attempt(lambda: g.randomGL(v, e))}


def p_neighbors(seed: int, n: int, delta: float) -> Out:
    g = _rps("utilities.graph")
    rs = np.random.RandomState(seed)
    x = _poses(rs, n, 1.5, 1.0)
    L = g.cycleGL(n) if n >= 3 else g.completeGL(n)
    out: Out = {}
    for a in range(n):
        out[f"disk_{a}"] = g.delta_disk_neighbors(x, a, delta)
        out[f"topo_{a}"] = g.topological_neighbors(L, a)
    out["disk_2row"] = g.delta_disk_neighbors(x[:2], 0, delta)
    out["disk_bad_agent"] = _attempt(lambda: g.delta_disk_neighbors(x, n, delta))
    out["topo_bad_agent"] = _attempt(lambda: g.topological_neighbors(L, -1))
    return out


# ----------------------------------------------------------------------------- transformations


def _si_inputs(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rs = np.random.RandomState(seed)
    x = _poses(rs, n)
    x[2] += 2 * np.pi * rs.randint(-2, 3, n)  # unwrapped headings
    dxi = rs.uniform(-0.3, 0.3, (2, n))
    if n >= 3:
        dxi[:, 0] = 0.0  # zero command
        dxi[:, 1] = 0.1 * np.array([np.cos(x[2, 1] + np.pi / 2), np.sin(x[2, 1] + np.pi / 2)])  # exactly sideways
        dxi[:, 2] = -0.1 * np.array([np.cos(x[2, 2]), np.sin(x[2, 2])])  # exactly backwards
    return dxi, x


def p_si_to_uni_dynamics(seed: int, n: int, **kw: Any) -> Out:
    t = _rps("utilities.transformations")
    dxi, x = _si_inputs(seed, n)
    f = t.create_si_to_uni_dynamics(**kw)
    return {"dxu": f(dxi, x), "bad": _attempt(lambda: f(dxi[:1], x))}


def p_si_to_uni_backwards(seed: int, n: int, **kw: Any) -> Out:
    t = _rps("utilities.transformations")
    dxi, x = _si_inputs(seed, n)
    f = t.create_si_to_uni_dynamics_with_backwards_motion(**kw)
    return {"dxu": f(dxi, x), "bad": _attempt(lambda: f(dxi, x[:2]))}


def p_si_to_uni_mapping(seed: int, n: int, **kw: Any) -> Out:
    t = _rps("utilities.transformations")
    dxi, x = _si_inputs(seed, n)
    dyn, states = t.create_si_to_uni_mapping(**kw)
    return {"dxu": dyn(dxi, x), "xi": states(x), "bad": _attempt(lambda: dyn(dxi, x[:, :-1]))}


def p_uni_to_si_mapping(seed: int, n: int, **kw: Any) -> Out:
    t = _rps("utilities.transformations")
    dxu, x = _si_inputs(seed, n)
    dyn, states = t.create_uni_to_si_mapping(**kw)
    xi = x[:2] + 0.01
    return {"dxi": dyn(dxu, x), "x": states(x, xi), "bad": _attempt(lambda: states(x[:2], xi))}


def p_transformation_args() -> Out:
    t = _rps("utilities.transformations")
    return {
        "dyn_gain0": _attempt(lambda: t.create_si_to_uni_dynamics(linear_velocity_gain=0)),
        "dyn_avl_neg": _attempt(lambda: t.create_si_to_uni_dynamics(angular_velocity_limit=-1)),
        "back_gain0": _attempt(lambda: t.create_si_to_uni_dynamics_with_backwards_motion(linear_velocity_gain=0)),
        "map_d0": _attempt(lambda: t.create_si_to_uni_mapping(projection_distance=0)),
        "umap_d0": _attempt(lambda: t.create_uni_to_si_mapping(projection_distance=0)),
    }


# ----------------------------------------------------------------------------- controllers


def _goal_inputs(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """States and goal poses with near-goal cases: at the goal, within 0.02-0.06 m, heading errors past pi."""
    rs = np.random.RandomState(seed)
    goal = _poses(rs, n)
    x = _poses(rs, n)
    if n >= 4:
        x[:, 0] = goal[:, 0]  # exactly at the goal
        x[:2, 1] = goal[:2, 1] + [0.02, 0.0]  # inside the position error, heading off
        x[:2, 2] = goal[:2, 2] + [0.0, 0.045]
        x[2, 2] = goal[2, 2] + 3.0  # heading error that wraps
        x[:2, 3] = goal[:2, 3] + [0.05, 0.05]
    x[2] += 2 * np.pi * rs.randint(-1, 2, n)
    return x, goal


def p_si_position_controller(seed: int, n: int, **kw: Any) -> Out:
    c = _rps("utilities.controllers")
    x, goal = _goal_inputs(seed, n)
    f = c.create_si_position_controller(**kw)
    return {"dxi": f(x[:2], goal[:2]), "dxi_at_goal": f(goal[:2], goal[:2]), "bad": _attempt(lambda: f(x, goal[:2]))}


def p_uni_position_controller(seed: int, n: int, **kw: Any) -> Out:
    c = _rps("utilities.controllers")
    x, goal = _goal_inputs(seed, n)
    f = c.create_uni_position_controller(**kw)
    return {"dxu": f(x, goal[:2]), "bad": _attempt(lambda: f(x, goal))}


def p_pose_controller_clf(seed: int, n: int, **kw: Any) -> Out:
    c = _rps("utilities.controllers")
    x, goal = _goal_inputs(seed, n)
    f = c.create_pose_controller_clf(**kw)
    # a robot exactly on the line of approach (alpha ~ 0)
    ahead = goal.copy()
    ahead[:2] -= 0.3 * np.vstack((np.cos(goal[2]), np.sin(goal[2])))
    return {"dxu": f(x, goal), "dxu_ahead": f(ahead, goal), "bad": _attempt(lambda: f(x[:2], goal))}


def p_pose_parking_clf(seed: int, n: int, **kw: Any) -> Out:
    c = _rps("utilities.controllers")
    x, goal = _goal_inputs(seed, n)
    f = c.create_pose_parking_controller_clf(**kw)
    return {"dxu": f(x, goal)}


def p_pose_controller_hybrid(seed: int, n: int, **kw: Any) -> Out:
    """Several calls of one controller: its approach state persists, and resets when N changes."""
    c = _rps("utilities.controllers")
    x, goal = _goal_inputs(seed, n)
    f = c.create_pose_controller_hybrid(**kw)
    out: Out = {"call0": f(x, goal)}
    near = goal.copy()
    near[:2] += 0.015
    near[2] += 1.0
    out["call1_near"] = f(near, goal)
    out["call2_far"] = f(x, goal)  # robots whose approach state dropped stay rotating
    out["call3_fewer"] = f(x[:, :1], goal[:, :1])
    state = np.ones(n)
    dxu, new_state = f(near, goal, state)
    out["explicit_dxu"] = dxu
    out["explicit_state"] = np.asarray(new_state)
    out["explicit_state_is_input"] = new_state is state
    out["explicit_input_after"] = state
    dxu0, st0 = f(x, goal, np.zeros(n))
    out["explicit0_dxu"] = dxu0
    out["explicit0_state"] = np.asarray(st0)
    return out


def p_pose_parking_hybrid(seed: int, n: int, **kw: Any) -> Out:
    c = _rps("utilities.controllers")
    x, goal = _goal_inputs(seed, n)
    f = c.create_pose_parking_controller_hybrid(**kw)
    near = goal.copy()
    near[:2] += 0.02
    near[2] -= 2.5
    return {"call0": f(x, goal), "call1_near": f(near, goal), "call2": f(x, goal)}


def p_controller_args() -> Out:
    c = _rps("utilities.controllers")
    return {
        "si_gain0": _attempt(lambda: c.create_si_position_controller(x_velocity_gain=0)),
        "si_ygain_neg": _attempt(lambda: c.create_si_position_controller(y_velocity_gain=-1.0)),
        "si_limit_neg": _attempt(lambda: c.create_si_position_controller(velocity_magnitude_limit=-0.1)),
        "si_limit0": c.create_si_position_controller(velocity_magnitude_limit=0)(np.zeros((2, 1)), np.ones((2, 1))),
    }


# ----------------------------------------------------------------------------- sensors (functions)


def _segments(kind: str) -> np.ndarray | None:
    if kind == "none":
        return None
    if kind == "empty":
        return np.zeros((0, 2, 2))
    walls = [[[-1.6, -1.0], [1.6, -1.0]], [[1.6, -1.0], [1.6, 1.0]], [[1.6, 1.0], [-1.6, 1.0]],
             [[-1.6, 1.0], [-1.6, -1.0]]]
    inner = [[[-0.3, -0.4], [0.3, 0.4]], [[0.5, 0.0], [0.9, 0.0]], [[-1.0, 0.5], [-1.0, 0.5]]]  # last: degenerate
    return np.array(walls + inner if kind == "arena" else inner, dtype=float)


def p_distance_sensors(seed: int, n: int, obstacles: str, robots: bool, dropout: float, outlier: float) -> Out:
    s = _rps("utilities.sensors")
    abc = _rps("robotarium_abc").ARobotarium
    rs = np.random.RandomState(seed)
    x = _poses(rs, n, 2.6, 1.6) if n > 3 else _poses(rs, n, 0.5, 0.4)  # small teams close together
    obs = _segments(obstacles)
    common = dict(poses=x, obstacles=obs, distance_sensors_orientation=abc.DISTANCE_SENSORS_ORIENTATION,
                  distance_sensor_range=abc.DISTANCE_SENSOR_RANGE, distance_sensor_error=abc.DISTANCE_SENSOR_ERROR,
                  distance_sensor_dropout_prob=dropout, distance_sensor_outlier_prob=outlier)
    if robots:
        d = s.simulate_distance_sensors(robot_diameter=abc.ROBOT_DIAMETER, robot_center_offset=abc.CENTER_OFFSET,
                                        **common)
    else:
        d = s.simulate_distance_sensors_without_robots(**common)
    return {"distances": d, "poses_after": x}


# ----------------------------------------------------------------------------- Robotarium


def _getters(r: Any, prefix: str = "", endpoints: bool = False) -> Out:
    """Every sensor getter; get_distance_endpoints only when asked (it raises without distance sensors)."""
    out: Out = {}
    names = ["get_distances", "get_accelerations", "get_orientations", "get_magnetic_fields", "get_gyros",
             "get_encoders"]
    if endpoints:
        names.insert(1, "get_distance_endpoints")
    for name in names:
        out[prefix + name[4:]] = _attempt(getattr(r, name))
    return out


def p_robotarium_attributes(sensors: bool = False) -> Out:
    """Attributes, colour map and getters before and after the first step; get_poses/step order checks."""
    ic = np.array([[0.0, 0.5, -0.5], [0.0, 0.2, -0.2], [0.0, 1.0, -1.0]])
    r, printed = _robotarium(number_of_robots=3, initial_conditions=ic, skip_initialization=True,
                             use_distance_sensors=sensors)
    cm = r.robot_colormap()
    out: Out = {"printed": printed, "number_of_robots": r.number_of_robots, "show_figure": r.show_figure,
                "obstacles_is_none": r.obstacles is None, "initializing": r.initializing,
                "iteration": r._iteration, "errors": json.dumps(r._errors, sort_keys=True),
                "cmap_name": cm.name, "cmap_N": cm.N, "cmap_colors": np.array([cm(i) for i in range(25)])}
    out.update(_getters(r, "before_", endpoints=sensors))
    if not sensors:
        out["endpoints_without_sensors"] = _attempt(r.get_distance_endpoints)
    out["poses"] = r.get_poses()
    out["poses_twice"] = _attempt(r.get_poses)
    r.step()
    out["step_twice"] = _attempt(r.step)
    out.update(_getters(r, "after_", endpoints=sensors))
    return out


def p_robotarium_args(counts: bool = False) -> Out:
    """Argument checks of the constructor: wrong types, or (``counts``) robot counts the official refuses."""
    robotarium = _rps("robotarium")

    def make(**kw: Any) -> Any:
        kw.setdefault("sim_in_real_time", False)
        return _capture(lambda: robotarium.Robotarium(**kw))[0]

    if counts:
        return {"n_zero": make(number_of_robots=0), "n_negative": make(number_of_robots=-1, skip_initialization=True),
                "n_missing": make(skip_initialization=True)}
    ic = np.zeros((3, 1))
    return {
        "n_float": make(number_of_robots=2.0, skip_initialization=True),
        "show_figure_int": make(number_of_robots=1, show_figure=1, initial_conditions=ic, skip_initialization=True),
        "realtime_int": make(number_of_robots=1, sim_in_real_time=1, initial_conditions=ic, skip_initialization=True),
        "sensors_int": make(number_of_robots=1, use_distance_sensors=1, initial_conditions=ic,
                            skip_initialization=True),
        "ic_list": make(number_of_robots=1, initial_conditions=[[0.0], [0.0], [0.0]], skip_initialization=True),
    }


def p_initial_conditions() -> Out:
    """What the constructor keeps of the given poses: unwrapped headings, obstacles, given arrays."""
    ic = np.array([[-0.5, 0.5], [0.0, 0.2], [4.0, -7.0]])  # headings outside [-pi, pi)
    segs = _segments("inner")
    r, printed = _robotarium(number_of_robots=2, initial_conditions=ic, skip_initialization=True, obstacles=segs)
    out: Out = {"printed": printed, "poses": r.get_poses(), "obstacles": np.asarray(r.obstacles),
                "ic_untouched": ic}
    r.set_velocities(np.arange(2), np.array([[0.1, 0.1], [0.0, 0.0]]))
    r.step()
    out["poses_after"] = r.get_poses()
    return out


def p_set_velocities(n_cols: int) -> Out:
    """set_velocities with id subsets and too many columns, then one step."""
    ic = np.array([[-1.0, 0.0, 1.0], [0.0, 0.3, 0.0], [0.0, np.pi / 2, -3.0]])
    r, _ = _robotarium(number_of_robots=3, initial_conditions=ic, skip_initialization=True)
    r.get_poses()
    out: Out = {"too_many": _attempt(lambda: r.set_velocities(np.arange(4), np.ones((2, 4))))}
    if n_cols == 1:
        out["set"] = _attempt(lambda: r.set_velocities(np.array([1]), np.array([[0.1], [0.5]])))
    elif n_cols == 3:  # ids as a Python list, as many official examples pass them
        out["set"] = _attempt(lambda: r.set_velocities([0, 1, 2], np.array([[0.1, 0.0, -0.1], [0.0, 1.0, 9.0]])))
    else:
        out["set"] = _attempt(lambda: r.set_velocities(np.array([2, 0]), np.array([[0.1, -0.15], [2.0, -0.4]])))
    r.step()
    out["poses"] = r.get_poses()
    out.update(_getters(r))
    return out


def _drive(r: Any, steps: int, policy: Callable[[int, np.ndarray], np.ndarray]) -> Out:
    """``steps`` get_poses/set_velocities/step rounds; the poses of each step are returned."""
    traj = []
    for k in range(steps):
        x = r.get_poses()
        traj.append(x)
        r.set_velocities(np.arange(x.shape[1]), policy(k, x))
        r.step()
    return {"trajectory": np.array(traj), "final": r.get_poses(), "iteration": r._iteration,
            "errors": json.dumps(r._errors, sort_keys=True)}


def p_step_dynamics(n: int, steps: int, scale: float) -> Out:
    """Open-loop commands (over the limits when ``scale`` > 1) through step(): poses, tally, getters."""
    rs = np.random.RandomState(100 + n)
    ic = _spaced_poses(rs, n, 0.4, 2.0, 1.2)
    cmds = rs.uniform(-1, 1, (steps, 2, n)) * np.array([[0.2 * scale], [3.6 * scale]])
    r, printed = _robotarium(number_of_robots=n, initial_conditions=ic, skip_initialization=True)
    out = _drive(r, steps, lambda k, x: cmds[k])
    out["printed"] = printed
    out.update(_getters(r))
    r.step()
    _, out["debug"] = _capture(r.debug)
    return out


def p_debug_verdict(verdict: str) -> Out:
    """Scripts that end in each of debug()'s verdicts."""
    if verdict == "clean":
        ic = np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, np.pi]])
        r, _ = _robotarium(number_of_robots=2, initial_conditions=ic, skip_initialization=True)
        out = _drive(r, 30, lambda k, x: np.array([[0.05, 0.05], [0.1, -0.1]]))
    elif verdict == "actuator":
        ic = np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, np.pi]])
        r, _ = _robotarium(number_of_robots=2, initial_conditions=ic, skip_initialization=True)
        out = _drive(r, 40, lambda k, x: np.array([[0.25 if k % 3 == 0 else 0.0, 0.0], [0.0, 5.0 if k < 5 else 0.0]]))
    elif verdict == "errors":
        # two robots driven into each other, one out through the left wall, and over the limits
        ic = np.array([[-0.3, 0.3, -1.45], [0.0, 0.0, 0.5], [0.0, np.pi, np.pi]])
        r, _ = _robotarium(number_of_robots=3, initial_conditions=ic, skip_initialization=True)
        out = _drive(r, 60, lambda k, x: np.array([[0.2, 0.2, 0.25], [0.0, 0.0, 0.0]]))
    elif verdict == "outside":
        ic = np.array([[1.55], [0.0], [0.0]])
        r, _ = _robotarium(number_of_robots=1, initial_conditions=ic, skip_initialization=True)
        out = _drive(r, 20, lambda k, x: np.array([[0.2], [0.0]]))
    elif verdict == "collide":
        ic = np.array([[-0.2, 0.2], [0.0, 0.0], [0.0, np.pi]])
        r, _ = _robotarium(number_of_robots=2, initial_conditions=ic, skip_initialization=True)
        out = _drive(r, 40, lambda k, x: np.array([[0.1, 0.1], [0.0, 0.0]]))
    else:  # "nosteps": debug straight after construction
        r, _ = _robotarium(number_of_robots=2, initial_conditions=np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, 0.0]]),
                           skip_initialization=True)
        out = {"iteration": r._iteration}
    _, out["debug"] = _capture(r.debug)
    return out


def p_debug_edges(case: str) -> Out:
    """Edges of debug()'s text and tally: a percentage that rounds half, commands exactly at the limits."""
    r, _ = _robotarium(number_of_robots=1, initial_conditions=np.array([[0.0], [0.0], [0.0]]), skip_initialization=True)
    abc = _rps("robotarium_abc").ARobotarium
    if case == "half":  # 1 of 200 steps over the limit: 0.5 %
        out = _drive(r, 200, lambda k, x: np.array([[0.3 if k == 7 else 0.0], [0.0]]))
    elif case == "five":  # 5 of 200: 2.5 %
        out = _drive(r, 200, lambda k, x: np.array([[0.3 if k % 40 == 3 else 0.0], [0.0]]))
    else:  # at the limits exactly: the tally counts only what the float arithmetic puts over
        cmds = [[abc.MAX_LINEAR_VELOCITY, 0.0], [0.0, abc.MAX_ANGULAR_VELOCITY], [0.0, -abc.MAX_ANGULAR_VELOCITY],
                [-abc.MAX_LINEAR_VELOCITY, 0.0], [0.1, abc.MAX_ANGULAR_VELOCITY / 2], [0.2 + 1e-12, 0.0]]
        out = _drive(r, 12, lambda k, x: np.array(cmds[k % len(cmds)]).reshape(2, 1))
    _, out["debug"] = _capture(r.debug)
    return out


def p_sensors_robotarium(n: int, sensors: bool, obstacles: str, steps: int, figure: bool = False,
                         spacing: float = 0.3) -> Out:
    """Every getter after seeded steps (and the simulate_* methods called directly).

    ``figure`` draws (Agg) with the distance rays on; a small ``spacing`` packs the robots
    so that their rays hit each other.
    """
    rs = np.random.RandomState(200 + n)
    box = (2.4, 1.4) if spacing >= 0.3 else (0.8, 0.6)
    ic = _spaced_poses(rs, n, spacing, *box)
    cmds = rs.uniform(-1, 1, (steps, 2, n)) * np.array([[0.15], [2.0]])
    kw: Out = {"use_distance_sensors": sensors}
    if figure:
        kw.update(show_figure=True, show_distance_rays=True)
    if obstacles != "none":
        kw["obstacles"] = _segments(obstacles)
    r, _ = _robotarium(number_of_robots=n, initial_conditions=ic, skip_initialization=True, **kw)
    out = _drive(r, steps, lambda k, x: cmds[k])
    out.update(_getters(r, endpoints=sensors))
    for name in ("simulate_encoder_readings", "simulate_accelerations", "simulate_gyros", "simulate_magnetometers",
                 "simulate_orientations"):
        getattr(r, name)()
    out.update(_getters(r, "direct_", endpoints=sensors))
    if figure:
        import matplotlib.pyplot as plt

        plt.close("all")
    return out


def p_closed_loop(kind: str, n: int, steps: int) -> Out:
    """A user script's loop: controller, certificate, step; the last poses, tally and debug text."""
    c = _rps("utilities.controllers")
    bc = _rps("utilities.barrier_certificates")
    t = _rps("utilities.transformations")
    misc = _rps("utilities.misc")
    rs = np.random.RandomState(300 + n)
    ic = _spaced_poses(rs, n, 0.35, 2.6, 1.5)
    goal = _spaced_poses(rs, n, 0.35, 2.6, 1.5)
    obstacles = None
    if kind == "uni_boundary_obstacles":
        obstacles = np.array([[0.0, 0.3], [0.0, -0.2]])
    kw: Out = {}
    if kind == "uni_boundary_obstacles":
        kw = {"use_distance_sensors": True, "obstacles": _segments("inner")}
    r, _ = _robotarium(number_of_robots=n, initial_conditions=ic, skip_initialization=True, **kw)
    if kind == "si":
        ctl = c.create_si_position_controller()
        cert = _cert(bc.create_si_barrier_certificate)
        si_to_uni, uni_to_si = t.create_si_to_uni_mapping()

        def policy(k: int, x: np.ndarray) -> np.ndarray:
            xi = uni_to_si(x)
            return np.asarray(si_to_uni(cert(ctl(xi, goal[:2]), xi), x))
    elif kind == "si_boundary":
        ctl = c.create_si_position_controller(velocity_magnitude_limit=0.2)
        cert = _cert(bc.create_si_barrier_certificate_with_boundary)
        dyn = t.create_si_to_uni_dynamics_with_backwards_motion()

        def policy(k: int, x: np.ndarray) -> np.ndarray:
            return np.asarray(dyn(cert(ctl(x[:2], goal[:2]), x[:2]), x))
    elif kind == "uni":
        ctl = c.create_pose_controller_hybrid()
        cert = _cert(bc.create_uni_barrier_certificate)

        def policy(k: int, x: np.ndarray) -> np.ndarray:
            return np.asarray(cert(ctl(x, goal), x))
    else:
        ctl = c.create_uni_position_controller()
        cert = _cert(bc.create_uni_barrier_certificate_with_boundary)

        def policy(k: int, x: np.ndarray) -> np.ndarray:
            dxu = ctl(x, goal[:2])
            return np.asarray(cert(dxu, x) if obstacles is None else cert(dxu, x, obstacles))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = _drive(r, steps, policy)
    out["at_pose"] = misc.create_at_pose()(out["final"], goal)[1]
    out.update(_getters(r, endpoints=kind == "uni_boundary_obstacles"))
    r.step()
    _, out["debug"] = _capture(r.debug)
    return out


def p_startup(n: int, given: bool, extra_steps: int) -> Out:
    """The start-up drive as Robotarium(...) does it: end poses, step count, printed text, draws."""
    ic = None
    if given:
        rs = np.random.RandomState(400 + n)
        ic = _spaced_poses(rs, n, 0.45, 2.4, 1.4)
    kw: Out = {"number_of_robots": n}
    if ic is not None:
        kw["initial_conditions"] = ic
    r, printed = _robotarium(**kw)
    if isinstance(r, ErrorOut):
        return {"printed": printed, "error": r}
    out: Out = {"printed": printed, "iteration": r._iteration, "errors": json.dumps(r._errors, sort_keys=True),
                "initializing": r.initializing}
    out.update(_getters(r, "start_"))
    out["poses"] = r.get_poses()
    if extra_steps:
        r.set_velocities(np.arange(n), np.vstack((np.full(n, 0.1), np.full(n, 0.5))))
        r.step()
        for _ in range(extra_steps - 1):
            r.get_poses()
            r.step()
        out["poses_after"] = r.get_poses()
    r.step()
    _, out["debug"] = _capture(r.debug)
    return out


def p_initialize_explicit(n: int, swap: bool = False, already: bool = False) -> Out:
    """initialize() called by the user on a Robotarium placed with skip_initialization.

    With ``swap`` two robots face each other 0.6 m apart and must trade places: the
    certificate stalls them head-on, so the start-up's deadlock waypoints (random draws)
    come into play.
    """
    if swap:
        ic = np.array([[-0.3, 0.3], [0.0, 0.0], [0.0, np.pi]])
        goal = np.array([[0.3, -0.3], [0.0, 0.0], [0.0, np.pi]])
        n = 2
    else:
        rs = np.random.RandomState(500 + n)
        ic = _spaced_poses(rs, n, 0.45, 2.4, 1.4)
        goal = _spaced_poses(rs, n, 0.45, 2.4, 1.4)
    if already:  # at the goal from the start: the drive loop never runs
        goal = ic + np.array([[0.01], [-0.01], [0.05]])
    r, printed = _robotarium(number_of_robots=n, initial_conditions=ic, skip_initialization=True)
    _, printed2 = _capture(lambda: r.initialize(goal))
    return {"printed": printed, "printed_initialize": printed2, "iteration": r._iteration, "poses": r.get_poses(),
            "initializing": r.initializing}


def p_startup_figure() -> Out:
    """The start-up drive with the figure on (Agg): the same drive, and the label removed at the end.

    Drawing costs, so the goal is 0.2 m from the charger that seed 55 picks (-1.236, -0.945).
    """
    ic = np.array([[-1.1], [-0.8], [1.0]])
    r, printed = _robotarium(number_of_robots=1, show_figure=True, initial_conditions=ic)
    out: Out = {"printed": printed, "iteration": r._iteration, "poses": r.get_poses(),
                "texts_left": len(r._axes_handle.texts) if hasattr(r, "_axes_handle") else -1}
    import matplotlib.pyplot as plt

    plt.close("all")
    return out


def p_startup_skip(n: int, given: bool) -> Out:
    """skip_initialization: the poses, and the draws the constructor still makes."""
    kw: Out = {"number_of_robots": n, "skip_initialization": True}
    if given:
        kw["initial_conditions"] = _spaced_poses(np.random.RandomState(600 + n), n, 0.3)
    r, printed = _robotarium(**kw)
    if isinstance(r, ErrorOut):
        return {"printed": printed, "error": r}
    return {"printed": printed, "iteration": r._iteration, "poses": r.get_poses()}


# ----------------------------------------------------------------------------- certificates


#: Poses recorded (rounded to 0.1 mm) from the official's closed loops of ``loop-uni_boundary-n5``
#: (step 30) and ``loop-uni-n4`` (step 50).
_RECORDED = {
    "recorded5": [[-0.934, 0.126, 1.2016, 0.8477, -1.1222], [0.4753, -0.1935, -0.0911, -0.1231, 0.2504],
                  [-1.9529, -0.9781, 3.1057, 1.8375, -1.3909]],
    "recorded4": [[-0.1413, 1.0047, -0.4999, 0.228], [0.4615, -0.2699, -0.0514, 0.4228],
                  [-0.7011, -2.5085, 2.1423, -1.4352]],
}


def _cert_config(seed: int, n: int, layout: str) -> tuple[np.ndarray, np.ndarray]:
    """Poses and unicycle nominal commands: random, head-on, crowded, near the walls, a ring
    closing in, robots in the corners, pairs at and inside the safety distance, or recorded poses."""
    rs = np.random.RandomState(seed)
    ahead = np.vstack((np.full(n, 0.15), np.zeros(n)))
    if layout == "headon":
        return np.vstack((np.linspace(-0.3, 0.3, n), np.zeros(n), np.where(np.arange(n) % 2 == 0, 0.0, np.pi))), ahead
    if layout == "ring":
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        x = np.vstack((0.35 * np.cos(a), 0.35 * np.sin(a), a + np.pi))  # facing the centre
        return x, np.vstack((np.full(n, 0.2), rs.uniform(-0.5, 0.5, n)))
    if layout == "corners":
        cx, cy = np.array([-1.5, 1.5, 1.5, -1.5]), np.array([-0.9, -0.9, 0.9, 0.9])
        k = np.arange(n) % 4
        x = np.vstack((cx[k] * (1 - 0.1 * (np.arange(n) // 4)), cy[k], np.arctan2(cy[k], cx[k])))
        return x, ahead  # heading out of the arena
    if layout == "touching":
        # pair 0-1 exactly 0.25 m apart (the uni certificate's 0.15 + 2 x 0.05), pair 2-3 0.1 m, driving together
        x = np.array([[-0.6, -0.35, 0.5, 0.6], [0.0, 0.0, 0.3, 0.3], [0.0, np.pi, 0.0, np.pi]])[:, :n]
        return x, ahead
    if layout in _RECORDED:
        x = np.array(_RECORDED[layout])[:, :n]
    elif layout == "crowded":
        x = _poses(rs, n, 0.9, 0.6)
    elif layout == "walls":
        x = _poses(rs, n, 3.0, 1.8)
        x[0, 0] = 1.5
        x[1, 1 % n] = -0.93
    else:
        x = _spaced_poses(rs, n, 0.2, 2.8, 1.6)
    return x, np.vstack((rs.uniform(-0.2, 0.25, n), rs.uniform(-3, 3, n)))


def p_cert_si(seed: int, n: int, layout: str, boundary: bool, **kw: Any) -> Out:
    bc = _rps("utilities.barrier_certificates")
    x, dxu = _cert_config(seed, n, layout)
    rs = np.random.RandomState(seed + 7)
    dxi = rs.uniform(-0.3, 0.3, (2, n))
    if layout == "headon":
        dxi = np.vstack((np.where(np.arange(n) % 2 == 0, 0.15, -0.15), np.zeros(n)))
    factory = bc.create_si_barrier_certificate_with_boundary if boundary else bc.create_si_barrier_certificate
    f = _cert(factory, **kw)
    given = dxi.copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        raw = f(given, x[:2].copy())
    out = np.asarray(raw)
    res: Out = {"cert_dxi": out, "returns_input": raw is given, "input_untouched": given}
    res.update(si_objective(out, dxi))
    return res


def p_cert_uni(seed: int, n: int, layout: str, boundary: bool, obstacles: int = 0, **kw: Any) -> Out:
    bc = _rps("utilities.barrier_certificates")
    x, dxu = _cert_config(seed, n, layout)
    factory = bc.create_uni_barrier_certificate_with_boundary if boundary else bc.create_uni_barrier_certificate
    f = _cert(factory, **kw)
    d = kw.get("projection_distance", 0.03 if boundary else 0.05)
    args: list[Any] = [dxu.copy(), x.copy()]
    obs = None
    if obstacles < 0:  # an empty 2 x 0 array of obstacle points
        args.append(np.zeros((2, 0)))
    elif obstacles:
        rs = np.random.RandomState(seed + 11)
        obs = np.vstack((rs.uniform(-1.2, 1.2, obstacles), rs.uniform(-0.8, 0.8, obstacles)))
        args.append(obs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        raw = f(*args)
    out = np.asarray(raw)
    res: Out = {"cert_dxu": out, "returns_input": raw is args[0], "input_untouched": args[0]}
    res.update(si_objective(_uni_si(out, x, d), _uni_si(dxu, x, d)))
    return res


def p_solve_qp(seed: int, n: int) -> Out:
    """``_solve_qp(N, vhat, A, b)`` (an official example imports it) on a small random QP."""
    bc = _rps("utilities.barrier_certificates")
    rs = np.random.RandomState(seed)
    vhat = rs.uniform(-0.3, 0.3, (2, n))
    A = rs.normal(size=(3 * n, 2 * n))
    b = rs.uniform(-0.05, 0.1, 3 * n)
    v = bc._solve_qp(n, vhat, A, b)
    if v is None:
        return {"solved": False}
    res: Out = {"solved": True, "cert_v": np.asarray(v)}
    res.update(si_objective(np.asarray(v), vhat))
    res["qp_violation"] = float(max(0.0, np.max(A @ np.asarray(v).reshape(-1, order="F") - b)))
    return res


# ----------------------------------------------------------------------------- the probe list


_Add = Callable[..., None]


def _misc_probes(add: _Add) -> None:
    # n > 22 is left out: the official fails there (random.sample), ours goes on to 50 robots
    for n, s in ((1, 1), (5, 2), (22, 3), (8, 5)):
        add(f"misc-generate_initial_poses-n{n}-seed{s}", p_generate_initial_poses, s, n=n)
    add("misc-generate_initial_poses-wh-seed6", p_generate_initial_poses, 6, n=4, width=2.0, height=0.5)
    rp: list[tuple[int, int, dict[str, float]]] = [
        (1, 1, {}), (6, 2, {}), (10, 3, {"spacing": 0.3}), (4, 4, {"width": 1.0, "height": 0.8, "spacing": 0.2}),
        (19, 5, {"spacing": 0.5, "width": 2.75, "height": 1.75}), (30, 6, {}), (0, 7, {}),
        (2, 8, {"spacing": 0.0}), (20, 9, {"spacing": 0.5, "width": 3.0, "height": 1.8})]
    for n, s, kw in rp:
        add(f"misc-generate_random_poses-n{n}-seed{s}", p_generate_random_poses, s, n=n, **kw)
    rq: list[tuple[int, int, dict[str, float]]] = [
        (1, 1, {}), (7, 2, {}), (12, 3, {"spacing": 0.25, "width": 1.5, "height": 1.5}), (25, 4, {})]
    for n, s, kw in rq:
        add(f"misc-generate_random_positions-n{n}-seed{s}", p_generate_random_positions, s, n=n, **kw)
    ap: list[tuple[int, int, dict[str, float]]] = [
        (1, 1, {}), (12, 2, {}), (12, 3, {"position_error": 0.03, "rotation_error": 0.1})]
    for n, s, kw in ap:
        add(f"misc-create_at_pose-n{n}-seed{s}", p_at_pose, seed=s, n=n, **kw)
        add(f"misc-create_at_position-n{n}-seed{s}", p_at_position, seed=s, n=n,
            **{k: v for k, v in kw.items() if k == "position_error"})
    add("misc-rotation_matrix", p_rotation_matrix)
    add("misc-unique_filename", p_unique_filename)
    add("misc-determine_font_size", p_determine_font_size)


def _graph_probes(add: _Add) -> None:
    for n in (1, 2, 3, 6):
        add(f"graph-laplacians-n{n}", p_graph_laplacians, n=n)
    for v, e, s in ((1, 0, 1), (2, 3, 2), (5, 0, 3), (6, 4, 4), (8, 100, 5), (10, 7, 6), (1, 5, 7), (4, 6, 8),
                    (12, 3, 9), (3, 0, 10)):
        add(f"graph-random_connectedGL-v{v}-e{e}-seed{s}", p_random_connectedGL, s, v=v, e=e)
        add(f"graph-randomGL-v{v}-e{e}-seed{s}", p_randomGL, s, v=v, e=e)
    for n, d, s in ((1, 0.5, 1), (2, 0.1, 2), (6, 0.6, 3), (9, 0.8, 4)):
        add(f"graph-neighbors-n{n}-seed{s}", p_neighbors, seed=s, n=n, delta=d)


def _transformation_probes(add: _Add) -> None:
    for n, s in ((1, 1), (3, 2), (8, 3)):
        add(f"transformations-si_to_uni_dynamics-n{n}-seed{s}", p_si_to_uni_dynamics, seed=s, n=n)
        add(f"transformations-si_to_uni_backwards-n{n}-seed{s}", p_si_to_uni_backwards, seed=s, n=n)
        add(f"transformations-si_to_uni_mapping-n{n}-seed{s}", p_si_to_uni_mapping, seed=s, n=n)
        add(f"transformations-uni_to_si_mapping-n{n}-seed{s}", p_uni_to_si_mapping, seed=s, n=n)
    add("transformations-si_to_uni_dynamics-gains-seed4", p_si_to_uni_dynamics, seed=4, n=6,
        linear_velocity_gain=0.5, angular_velocity_limit=np.pi / 2)
    add("transformations-si_to_uni_backwards-gains-seed5", p_si_to_uni_backwards, seed=5, n=6,
        linear_velocity_gain=2, angular_velocity_limit=1.0)
    add("transformations-si_to_uni_mapping-d-seed6", p_si_to_uni_mapping, seed=6, n=5, projection_distance=0.1)
    add("transformations-uni_to_si_mapping-d-seed7", p_uni_to_si_mapping, seed=7, n=5, projection_distance=0.02)
    add("transformations-arguments", p_transformation_args)


def _controller_probes(add: _Add) -> None:
    for n, s in ((1, 1), (4, 2), (9, 3)):
        add(f"controllers-si_position-n{n}-seed{s}", p_si_position_controller, seed=s, n=n)
        add(f"controllers-uni_position-n{n}-seed{s}", p_uni_position_controller, seed=s, n=n)
        add(f"controllers-pose_clf-n{n}-seed{s}", p_pose_controller_clf, seed=s, n=n)
        add(f"controllers-pose_parking_clf-n{n}-seed{s}", p_pose_parking_clf, seed=s, n=n)
        add(f"controllers-pose_hybrid-n{n}-seed{s}", p_pose_controller_hybrid, seed=s, n=n)
        add(f"controllers-pose_parking_hybrid-n{n}-seed{s}", p_pose_parking_hybrid, seed=s, n=n)
    add("controllers-si_position-gains-seed4", p_si_position_controller, seed=4, n=6, x_velocity_gain=2,
        y_velocity_gain=0.3, velocity_magnitude_limit=0.05)
    add("controllers-uni_position-gains-seed5", p_uni_position_controller, seed=5, n=6, x_velocity_gain=1.5,
        velocity_magnitude_limit=0.2, projection_distance=0.05)
    add("controllers-pose_clf-limits-seed6", p_pose_controller_clf, seed=6, n=6, approach_angle_gain=2,
        desired_angle_gain=1.0, rotation_error_gain=3, wheel_velocity_limit=4.0, base_length=0.11)
    add("controllers-pose_hybrid-startup_gains-seed7", p_pose_controller_hybrid, seed=7, n=6,
        angular_velocity_limit=np.pi / 3.0, position_epsilon=0.03, position_error=0.05, rotation_error=0.1)
    add("controllers-pose_parking_hybrid-gains-seed8", p_pose_parking_hybrid, seed=8, n=6,
        linear_velocity_gain=1.2, angular_velocity_limit=2.0, velocity_magnitude_limit=0.1)
    add("controllers-arguments", p_controller_args)


def _sensor_probes(add: _Add) -> None:
    cases = ((1, "none", True, 0.035, 0.014, 1), (3, "inner", True, 0.035, 0.014, 2),
             (8, "arena", True, 0.035, 0.014, 3), (8, "arena", True, 0.3, 0.3, 4), (6, "none", True, 0.2, 0.2, 5),
             (3, "empty", True, 0.035, 0.014, 6), (8, "arena", False, 0.035, 0.014, 7),
             (3, "inner", False, 0.3, 0.3, 8), (2, "arena", True, 0.5, 0.5, 9), (10, "arena", True, 0.035, 0.014, 10),
             (5, "empty", False, 0.1, 0.1, 11))
    for n, obs, robots, dp, op, s in cases:
        name = "sensors-distance" if robots else "sensors-distance_without_robots"
        add(f"{name}-n{n}-{obs}-seed{s}", p_distance_sensors, s, seed=s, n=n, obstacles=obs, robots=robots,
            dropout=dp, outlier=op)


def _robotarium_probes(add: _Add) -> None:
    add("robotarium-attributes-seed1", p_robotarium_attributes, 1)
    add("robotarium-attributes-sensors-seed8", p_robotarium_attributes, 8, sensors=True)
    for i, case in enumerate(("half", "five", "limits")):
        add(f"robotarium-debug-{case}-seed{16 + i}", p_debug_edges, 16 + i, case=case)
    add("robotarium-arguments-seed2", p_robotarium_args, 2)
    add("robotarium-arguments-counts-seed9", p_robotarium_args, 9, counts=True)
    add("robotarium-set_velocities-one-seed3", p_set_velocities, 3, n_cols=1)
    add("robotarium-set_velocities-two-seed4", p_set_velocities, 4, n_cols=2)
    add("robotarium-set_velocities-list-seed5", p_set_velocities, 5, n_cols=3)
    add("robotarium-initial_conditions-seed6", p_initial_conditions, 6)
    add("robotarium-getters-n4-figure-rays-seed25", p_sensors_robotarium, 25, n=4, sensors=True, obstacles="arena",
        steps=5, figure=True)
    add("robotarium-getters-n5-crowded-seed26", p_sensors_robotarium, 26, n=5, sensors=True, obstacles="inner",
        steps=6, spacing=0.14)
    for n, steps, scale, s in ((1, 20, 0.5, 5), (4, 40, 1.0, 6), (5, 60, 3.0, 7)):
        add(f"robotarium-step-n{n}-x{scale}-seed{s}", p_step_dynamics, s, n=n, steps=steps, scale=scale)
    for i, verdict in enumerate(("clean", "actuator", "errors", "outside", "collide", "nosteps")):
        add(f"robotarium-debug-{verdict}-seed{10 + i}", p_debug_verdict, 10 + i, verdict=verdict)
    for n, sensors, obs, steps, s in ((1, False, "none", 5, 20), (3, True, "none", 8, 21), (4, True, "arena", 10, 22),
                                      (6, True, "inner", 6, 23), (2, False, "arena", 4, 24)):
        tag = ("sensors" if sensors else "nosensors") + "-" + obs
        add(f"robotarium-getters-n{n}-{tag}-seed{s}", p_sensors_robotarium, s, n=n, sensors=sensors, obstacles=obs,
            steps=steps)


def _certificate_probes(add: _Add) -> None:
    for n, lay, bnd, s in ((1, "random", False, 1), (2, "headon", False, 2), (5, "random", False, 3),
                           (6, "crowded", False, 4), (2, "headon", True, 5), (5, "walls", True, 6),
                           (6, "crowded", True, 7), (10, "random", True, 8)):
        tag = "si_boundary" if bnd else "si"
        add(f"certificates-{tag}-n{n}-{lay}-seed{s}", p_cert_si, s, cert="qp", seed=s, n=n, layout=lay, boundary=bnd)
        tag = "uni_boundary" if bnd else "uni"
        add(f"certificates-{tag}-n{n}-{lay}-seed{s}", p_cert_uni, s, cert="qp", seed=s, n=n, layout=lay, boundary=bnd)
    add("certificates-si-params-seed9", p_cert_si, 9, cert="qp", seed=9, n=4, layout="crowded", boundary=False,
        safety_radius=0.2, barrier_gain=10.0, magnitude_limit=0.1)
    add("certificates-si_boundary-params-seed10", p_cert_si, 10, cert="qp", seed=10, n=4, layout="walls",
        boundary=True, boundary_points=np.array([-1.0, 1.0, -0.8, 0.8]), barrier_gain=50.0)
    add("certificates-uni-params-seed11", p_cert_uni, 11, cert="qp", seed=11, n=4, layout="crowded", boundary=False,
        safety_radius=0.12, projection_distance=0.03, barrier_gain=50.0)
    for n, lay, bnd, s in ((8, "ring", False, 17), (8, "ring", True, 18), (6, "corners", True, 19),
                           (6, "corners", False, 20), (4, "touching", False, 21), (4, "touching", True, 22),
                           (5, "recorded5", True, 23), (4, "recorded4", False, 24), (3, "random", False, 25),
                           (7, "random", False, 26), (12, "random", True, 27), (8, "crowded", True, 28)):
        tag = "si_boundary" if bnd else "si"
        add(f"certificates-{tag}-n{n}-{lay}-seed{s}", p_cert_si, s, cert="qp", seed=s, n=n, layout=lay, boundary=bnd)
        tag = "uni_boundary" if bnd else "uni"
        add(f"certificates-{tag}-n{n}-{lay}-seed{s}", p_cert_uni, s, cert="qp", seed=s, n=n, layout=lay, boundary=bnd)
    for n, m, s in ((3, 1, 12), (4, 3, 13), (1, 2, 14), (6, 4, 29), (5, 2, 30), (4, -1, 31)):
        add(f"certificates-uni_boundary-obstacles-n{n}-m{m if m >= 0 else 'empty'}-seed{s}", p_cert_uni, s, cert="qp",
            seed=s, n=n,
            layout="random", boundary=True, obstacles=m)
    for n, s in ((2, 15), (4, 16)):
        add(f"certificates-solve_qp-n{n}-seed{s}", p_solve_qp, s, cert="qp", seed=s, n=n)


def _loop_probes(add: _Add) -> None:
    for kind, n, steps in (("si", 4, 120), ("si_boundary", 5, 120), ("uni", 4, 150), ("uni_boundary", 5, 150),
                           ("uni_boundary_obstacles", 3, 100)):
        add(f"loop-{kind}-n{n}", p_closed_loop, 30 + n, cert="loop", kind=kind, n=n, steps=steps)


def _startup_probes(add: _Add) -> None:
    add("startup-n1-random", p_startup, 41, n=1, given=False, extra_steps=3)
    add("startup-n1-given", p_startup, 42, n=1, given=True, extra_steps=0)
    for n, given, s in ((2, True, 43), (3, False, 44), (6, False, 46)):
        add(f"startup-n{n}-{'given' if given else 'random'}", p_startup, s, cert="startup", n=n, given=given,
            extra_steps=2)
    add("startup-initialize-n2", p_initialize_explicit, 47, cert="startup", n=2)
    add("startup-initialize-deadlock-n2", p_initialize_explicit, 53, cert="startup", n=2, swap=True)
    add("startup-initialize-already-n3", p_initialize_explicit, 54, cert="startup", n=3, already=True)
    add("startup-n1-figure", p_startup_figure, 55)
    # n > 19 without poses is left out: the official fails there, ours places up to 50 robots
    for n, given, s in ((1, False, 48), (5, True, 49), (5, False, 50), (19, False, 51), (22, True, 52)):
        add(f"startup-skip-n{n}-{'given' if given else 'random'}", p_startup_skip, s, n=n, given=given)


def _build() -> list[Probe]:
    probes: list[Probe] = []

    def add(pid: str, func: Callable[..., Out], pseed: int = 0, cert: str = "none", **kwargs: Any) -> None:
        probes.append(Probe(pid, func, kwargs, pseed, cert))

    add("constants-ARobotarium", p_constants, owner="robotarium_abc")
    add("constants-Robotarium", p_constants, owner="robotarium")
    for module in ("robotarium", "robotarium_abc", "utilities.misc", "utilities.graph", "utilities.controllers",
                   "utilities.transformations", "utilities.barrier_certificates", "utilities.sensors"):
        add(f"surface-import_star-{module.split('.')[-1]}", p_star_import, module=module)
    add("surface-public_attributes", p_public_attributes)
    for part in (_misc_probes, _graph_probes, _transformation_probes, _controller_probes, _sensor_probes,
                 _robotarium_probes, _certificate_probes, _loop_probes, _startup_probes):
        part(add)
    ids = [p.id for p in probes]
    assert len(set(ids)) == len(ids), "probe ids must be unique"
    return probes


PROBES: list[Probe] = _build()


# ----------------------------------------------------------------------------- running and encoding


def _np_fingerprint() -> Out:
    kind, keys, pos, has_gauss, cached = np.random.get_state()
    digest = hashlib.sha256(np.asarray(keys, dtype=np.uint32).tobytes()).hexdigest()[:16]
    return {"rng_np_state": f"{kind}:{digest}:pos={pos}:gauss={has_gauss}:{float(cached)!r}"}


def _py_fingerprint() -> Out:
    version, internal, gauss = random.getstate()
    digest = hashlib.sha256(repr(internal).encode()).hexdigest()[:16]
    return {"rng_py_state": f"{version}:{digest}:{gauss!r}"}


def run_probe(probe: Probe) -> Out:
    """Seed, run ``probe`` and add the random-state fingerprints (``rng_*``)."""
    np.random.seed(probe.seed)
    random.seed(probe.seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = dict(probe.func(**probe.kwargs))
    out.update(_np_fingerprint())
    out.update(_py_fingerprint())
    out["rng_np_next"] = np.random.random_sample(4)
    out["rng_py_next"] = [random.random() for _ in range(3)]
    return out


def encode(value: Any) -> tuple[dict[str, Any], np.ndarray | None]:
    """JSON description of one output, and the array to store in the npz (if any)."""
    if isinstance(value, ErrorOut):
        return {"kind": "error", "names": list(value.names)}, None
    if isinstance(value, (np.ndarray, np.generic)):
        arr = np.asarray(value)
        if arr.dtype == object:
            raise TypeError("object arrays cannot be stored without pickle")
        return {"kind": "array", "dtype": arr.dtype.str, "shape": list(arr.shape)}, arr
    if value is None:
        return {"kind": "none"}, None
    if isinstance(value, bool):
        return {"kind": "bool", "value": value}, None
    if isinstance(value, int):
        return {"kind": "int", "value": value}, None
    if isinstance(value, float):
        return {"kind": "float", "value": value}, None
    if isinstance(value, str):
        return {"kind": "str", "value": value}, None
    if isinstance(value, (list, tuple)) and all(isinstance(v, float) for v in value):
        return {"kind": "floats", "value": list(value)}, None
    if isinstance(value, (list, tuple)):
        arr = np.asarray(value)
        return {"kind": "array", "dtype": arr.dtype.str, "shape": list(arr.shape)}, arr
    if isinstance(value, dict):
        return {"kind": "str", "value": json.dumps(value, sort_keys=True)}, None
    raise TypeError(f"cannot encode {type(value).__name__}")


def source_digest() -> str:
    """sha256 of this file: the golden files hold outputs of exactly this probe set."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


def environment() -> dict[str, str]:
    """Versions of the interpreter and of the numerical packages in use."""
    import importlib

    env = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "matplotlib", "cvxopt"):
        try:
            env[name] = str(importlib.import_module(name).__version__)
        except Exception:  # noqa: BLE001 - a missing package is recorded as such
            env[name] = "missing"
    return env


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--out", required=True, type=Path, help="folder for golden.npz and golden.json")
    parser.add_argument("--only", default="", help="run only probes whose id contains this text")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import rps

    arrays: dict[str, np.ndarray] = {}
    probes: dict[str, Any] = {}
    for probe in PROBES:
        if args.only not in probe.id:
            continue
        outputs = run_probe(probe)
        enc: dict[str, Any] = {}
        for key, value in outputs.items():
            desc, arr = encode(value)
            if arr is not None:
                arrays[f"{probe.id}/{key}"] = arr
            enc[key] = desc
        probes[probe.id] = {"area": probe.area, "cert": probe.cert, "seed": probe.seed, "outputs": enc}
        print(probe.id, file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    save: Any = np.savez_compressed  # numpy's stub types the keyword arrays poorly
    save(args.out / "golden.npz", **arrays)
    meta = {"rps_path": str(Path(rps.__file__).resolve().parent), "environment": environment(), "probes": probes,
            "probes_sha256": source_digest()}
    (args.out / "golden.json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

