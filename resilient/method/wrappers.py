"""Wrappers around a Robotarium-like object: the sensor layer and the attack layer for scripts.

An experiment script builds ``r = robotarium.Robotarium(...)`` and wraps it::

    r = AttackLayer(SensorLayer(r, model, rng), schedule, rng2, safety=uni_barrier_cert)

and then uses ``r`` exactly like the Robotarium object, on the testbed and in
a dry run alike. The wrappers call the same pure functions as the batched
path (:func:`resilient.method.sensing.measure`, :func:`resilient.method.attacks.layer.attack_measurements`,
:func:`resilient.method.attacks.layer.attack_commands`, in their unchecked kernel forms: the
layers' plans, states and streams are their own), transposing at the ``3 x N``
boundary.

* :class:`RobotariumWrapper` forwards the Robotarium API explicitly:
  ``get_poses``, ``set_velocities``, ``step``, ``debug``, the sensor getters,
  ``number_of_robots``; its ``__getattr__`` forwards only the ARobotarium
  constants and the figure handles scripts draw on; ``.unwrapped`` is the
  innermost object and ``.physical_poses`` the true ``3 x N`` poses of the
  last ``get_poses``, for the barrier certificate and the physical channel.
* :class:`SensorLayer` adds ``v ~ N(0, R)`` to the position rows of
  ``get_poses`` (the testbed's poses are the truth for the model).
* :class:`AttackLayer` corrupts ``get_poses`` (deception bias, DoS stale
  sample, replay, measurement delay, user-defined attacks: every entry of an
  :class:`~resilient.method.attacks.schedule.AttackSchedule`), exposes
  ``.stale``, and in ``set_velocities`` substitutes the last delivered command
  on stale steps (the delayed one under a delay attack). An attack never bypasses the barrier
  certificate ``safety(dxu, physical_poses)``; who applies it depends on what
  the script hands over (``commands=``):

  - ``"nominal"`` (what the experiments use): the script gives its nominal
    unicycle commands and the layer owns the certificate. Every step it
    applies the actuator attack, then ``safety`` once, to exactly the
    command the robots execute. An unattacked run is bit-for-bit the
    unwrapped script that calls ``safety`` itself before ``set_velocities``,
    and no step pays for two certificates.
  - ``"certified"`` (the default, for scripts that keep their own
    certificate in the loop): in a step where the attack changed anything
    (a tampered reading or a replaced command) the layer re-applies
    ``safety`` to the whole command; otherwise commands pass through
    untouched (an unattacked run is bit-for-bit the unwrapped one).
    :attr:`AttackLayer.will_certify` says, after ``get_poses``, whether the
    coming ``set_velocities`` will.

A script must give its own barrier certificate ``r.physical_poses`` (not the
measured poses): the certificate protects bodies, which are where they are.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .attacks.layer import attack_commands_kernel, attack_measurements_kernel, init_attack_state
from .attacks.plan import AttackPlan
from .attacks.schedule import AttackSchedule
from .constants import TIME_STEP
from .model import LTIModel
from .sensing import measure_kernel, sensor_matrices
from .streams import Streams
from .validation import as_float_array, check_generator

__all__ = ["RobotariumWrapper", "SensorLayer", "AttackLayer", "ROBOTARIUM_CONSTANTS"]

#: ARobotarium class constants forwarded by every wrapper.
ROBOTARIUM_CONSTANTS = (
    "TIME_STEP",
    "MAX_LINEAR_VELOCITY",
    "ROBOT_DIAMETER",
    "WHEEL_RADIUS",
    "BASE_LENGTH",
    "COLLISION_DIAMETER",
    "COLLISION_OFFSET",
    "BOUNDARIES",
    "CENTER_OFFSET",
    "MAX_WHEEL_VELOCITY",
    "MAX_ANGULAR_VELOCITY",
    "DISTANCE_SENSOR_RANGE",
    "DISTANCE_SENSOR_ERROR",
    "DISTANCE_SENSOR_DROPOUT_PROB",
    "DISTANCE_SENSOR_OUTLIER_PROB",
    "DISTANCE_SENSORS_ORIENTATION",
    "ENCODER_COUNTS_PER_REVOLUTION",
    "MOTOR_GEAR_RATIO",
    "ENCODER_NOISE_STD",
)

Safety = Callable[[np.ndarray, np.ndarray], np.ndarray]
_COMMAND_KINDS = ("certified", "nominal")


def _streams(name: str, rng: Any) -> Streams:
    # A Streams is shared as it is (one run's named streams, as the batched path draws them).
    if isinstance(rng, Streams):
        if rng.batch is not None:
            raise ValueError(f"{name}: expected a single-run Streams, got a batch of {rng.batch}")
        return rng
    return Streams(check_generator(name, rng))


class RobotariumWrapper:
    """Base wrapper: explicit forwarding to ``env`` (a Robotarium or another wrapper).

    Parameters
    ----------
    env : object
        Has ``get_poses``, ``set_velocities``, ``step``, ``debug`` and ``number_of_robots``.
    """

    def __init__(self, env: Any):
        for name in ("get_poses", "set_velocities", "step", "debug"):
            if not callable(getattr(env, name, None)):
                raise TypeError(f"env: expected a Robotarium-like object with {name}(), got {type(env).__name__}")
        self.env = env
        self._physical: np.ndarray | None = None

    # -- identity -----------------------------------------------------------
    @property
    def unwrapped(self) -> Any:
        """The innermost (Robotarium) object."""
        env = self.env
        while isinstance(env, RobotariumWrapper):
            env = env.env
        return env

    @property
    def number_of_robots(self) -> int:
        """N."""
        return int(self.env.number_of_robots)

    @property
    def physical_poses(self) -> np.ndarray:
        """True ``3 x N`` poses of the last :meth:`get_poses` (a copy)."""
        if isinstance(self.env, RobotariumWrapper):
            return self.env.physical_poses
        if self._physical is None:
            raise RuntimeError("physical_poses: call get_poses() first")
        return self._physical.copy()

    def __getattr__(self, name: str) -> Any:
        # Only the ARobotarium constants (and the figure handles scripts draw on) are forwarded
        # implicitly; everything else is an explicit method or property above.
        if name in ROBOTARIUM_CONSTANTS or name in ("_fig", "_axes_handle", "figure", "axes", "show_figure"):
            return getattr(self.__dict__["env"], name)
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    # -- the Robotarium API ------------------------------------------------
    def get_poses(self) -> np.ndarray:
        """``3 x N`` poses as this layer delivers them."""
        poses = self.env.get_poses()
        if not isinstance(self.env, RobotariumWrapper):
            self._physical = np.array(poses, dtype=float, copy=True)
        return poses

    def set_velocities(self, ids: Any, velocities: np.ndarray) -> Any:
        """Forward unicycle commands ``2 x len(ids)``."""
        return self.env.set_velocities(ids, velocities)

    def step(self) -> Any:
        """Advance one TIME_STEP."""
        return self.env.step()

    def debug(self) -> Any:
        """The Robotarium's end-of-script report."""
        return self.env.debug()

    def get_distances(self) -> np.ndarray:
        return self.env.get_distances()

    def get_distance_endpoints(self) -> np.ndarray:
        return self.env.get_distance_endpoints()

    def get_accelerations(self) -> np.ndarray:
        return self.env.get_accelerations()

    def get_orientations(self) -> np.ndarray:
        return self.env.get_orientations()

    def get_magnetic_fields(self) -> np.ndarray:
        return self.env.get_magnetic_fields()

    def get_gyros(self) -> np.ndarray:
        return self.env.get_gyros()

    def get_encoders(self) -> np.ndarray:
        return self.env.get_encoders()

    def robot_colormap(self) -> Any:
        return self.env.robot_colormap()


class SensorLayer(RobotariumWrapper):
    """Adds the measurement noise ``v ~ N(0, R)`` to the position rows of ``get_poses``.

    Parameters
    ----------
    env : Robotarium-like
    model : LTIModel
        Its ``R`` (and ``C``) define the sensor; the wrapper measures positions, so
        ``model.n == model.m == 2``.
    rng : numpy.random.Generator or Streams
        Seeds the ``"measurement"`` stream (a single-run Streams is drawn from as it is).
    """

    def __init__(self, env: Any, model: LTIModel, rng: np.random.Generator | Streams):
        super().__init__(env)
        if not isinstance(model, LTIModel):
            raise TypeError(f"model: expected an LTIModel, got {type(model).__name__}")
        if model.n != 2 or model.m != 2:
            raise ValueError(f"model: expected a planar position model (n = m = 2), got n = {model.n}, m = {model.m}")
        self.model = model
        self.streams = _streams("rng", rng)
        self._sensor = sensor_matrices(model)

    def get_poses(self) -> np.ndarray:
        poses = np.array(super().get_poses(), dtype=float, copy=True)
        if poses.ndim != 2 or poses.shape[0] < 2:
            raise ValueError(f"get_poses: expected 3 x N poses from the Robotarium, got shape {poses.shape}")
        poses[:2] = measure_kernel(poses[:2].T, *self._sensor, self.streams).T
        return poses


class AttackLayer(RobotariumWrapper):
    """Deception and DoS on what the script reads (``get_poses``) and commands (``set_velocities``).

    Parameters
    ----------
    env : Robotarium-like
        Usually a :class:`SensorLayer`.
    schedule : AttackSchedule or AttackPlan
        Compiled with ``env.TIME_STEP`` if a schedule.
    rng : numpy.random.Generator or Streams
        Seeds the ``"attack"`` and ``"dos"`` streams (and ``"delay"``, and the user-defined attacks' own,
        when the schedule has them); a single-run Streams is drawn from as it is.
    safety : callable or None
        ``safety(dxu 2 x N, poses 3 x N) -> 2 x N``, the barrier certificate
        (applied with the physical poses). Pass ``None`` explicitly to
        disable it (only with ``commands="certified"``).
    link_loss : float
        Nominal loss rate of the link, when ``schedule`` is a schedule.
    commands : {"certified", "nominal"}
        What the script passes to :meth:`set_velocities`. ``"certified"``:
        commands the script already certified; ``safety`` is re-applied to the
        whole command only in steps the attack changed (a tampered reading or
        a replaced command). ``"nominal"``: uncertified commands; every step
        the layer applies the actuator attack and then ``safety`` exactly once.

    Attributes
    ----------
    stale : ndarray, shape (N,), bool
        Which robots' samples of the last ``get_poses`` were stale.
    k : int
        Steps delivered so far (the current step index after a ``get_poses``).
    will_certify : bool
        Whether the next :meth:`set_velocities` applies ``safety``.

    Notes
    -----
    With ``commands="nominal"`` the command a stale robot repeats is its last
    delivered *nominal* command, certified again at the current poses with
    the others' commands of this step.
    """

    def __init__(
        self,
        env: Any,
        schedule: AttackSchedule | AttackPlan,
        rng: np.random.Generator | Streams,
        safety: Safety | None,
        *,
        link_loss: float = 0.0,
        commands: str = "certified",
    ):
        super().__init__(env)
        if commands not in _COMMAND_KINDS:
            raise ValueError(f"commands: expected one of {', '.join(map(repr, _COMMAND_KINDS))}, got {commands!r}")
        n = self.number_of_robots
        if isinstance(schedule, AttackSchedule):
            plan = schedule.compile(n, float(getattr(env, "TIME_STEP", TIME_STEP)), link_loss=link_loss)
        elif isinstance(schedule, AttackPlan):
            plan = schedule
        else:
            raise TypeError(f"schedule: expected an AttackSchedule or AttackPlan, got {type(schedule).__name__}")
        if plan.batch_shape != () or plan.n_robots != n:
            raise ValueError(
                f"schedule: expected a single-run plan for {n} robots, "
                f"got batch {plan.batch_shape}, N = {plan.n_robots}"
            )
        if safety is not None and not callable(safety):
            raise TypeError(f"safety: expected a callable safety(dxu, poses) or None, got {type(safety).__name__}")
        if safety is None and commands == "nominal":
            raise ValueError('safety: commands="nominal" needs the certificate the layer applies, got None')
        self.commands = commands
        self.plan = plan
        self.safety = safety
        self.streams = _streams("rng", rng)
        self._state = init_attack_state(plan, n_outputs=3, n_inputs=2)
        self._k = -1
        self._stale = np.zeros(n, bool)
        self._tampered = False
        self._dxu = np.zeros((2, n))
        self._executed = np.zeros((2, n))

    @property
    def k(self) -> int:
        return self._k

    @property
    def stale(self) -> np.ndarray:
        return self._stale.copy()

    @property
    def executed_command(self) -> np.ndarray:
        """``2 x N`` unicycle command ``[v; omega]`` the last :meth:`set_velocities` sent to the robots.

        After the attack (stale commands) and the certificate: what the wheels
        were told. A robot knows it, so its filter predicts with it (the
        applied velocity, not the nominal one the protocol asked for).
        """
        return self._executed.copy()

    @property
    def will_certify(self) -> bool:
        """True when the coming :meth:`set_velocities` applies ``safety`` (see ``commands``).

        With ``"certified"`` commands this is known once ``get_poses`` ran:
        a tampered reading or a stale sample (whose command will be replaced).
        """
        if self.safety is None:
            return False
        return self.commands == "nominal" or self._tampered

    def get_poses(self) -> np.ndarray:
        clean = np.array(super().get_poses(), dtype=float, copy=True)
        self._k += 1
        # plan, state and streams are this layer's own and clean is a float (N, 3): no re-checks.
        y_a, stale, self._state = attack_measurements_kernel(self.plan, self._k, clean.T, self._state, self.streams)
        self._stale = stale
        out = y_a.T
        # Same shapes: an elementwise compare is array_equal without its argument handling.
        self._tampered = bool(stale.any() or (out != clean).any())
        if not self._tampered:
            return clean
        return out.copy()  # theta is untouched (deception) or an earlier delivered one (stale)

    def set_velocities(self, ids: Any, velocities: np.ndarray) -> Any:
        n = self.number_of_robots
        vel = as_float_array("velocities", velocities, ndim=2)
        idx = np.arange(n)[np.asarray(ids, dtype=np.intp).ravel()] if np.size(ids) else np.zeros(0, np.intp)
        if vel.shape != (2, idx.size):
            raise ValueError(f"velocities: expected shape (2, {idx.size}) for {idx.size} ids, got {vel.shape}")
        cmd = self._dxu.copy()
        cmd[:, idx] = vel
        u_a, self._state = attack_commands_kernel(cmd.T, self._state, self._stale)
        dxu = u_a.T
        if self.commands == "nominal":
            # The layer owns the certificate: once, last, on what the robots execute.
            self._dxu = cmd  # robots not named keep their last nominal command
            safety = self.safety
            if safety is None:  # __init__ refuses commands="nominal" without one; this keeps the types honest
                raise RuntimeError("safety: commands='nominal' needs a safety certificate")
            self._executed = np.asarray(safety(dxu.copy(), self.physical_poses), dtype=float)
            return self.env.set_velocities(np.arange(n), self._executed.copy())
        changed = bool((dxu != cmd).any())
        if (changed or self._tampered) and self.safety is not None:
            # The certificate sees the true poses and the command the robots will actually execute.
            dxu = np.asarray(self.safety(dxu.copy(), self.physical_poses), dtype=float)
        if not (changed or self._tampered):
            self._dxu = cmd
            self._executed = cmd.copy()
            return self.env.set_velocities(ids, velocities)
        self._dxu = dxu
        self._executed = dxu.copy()
        return self.env.set_velocities(np.arange(n), dxu)
