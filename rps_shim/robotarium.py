"""The simulated Robotarium (V2 API): start-up drive, get_poses/step, sensor models, validation, debug and its report.

A script written for the testbed runs here unchanged::

    import rps.robotarium as robotarium
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, initial_conditions=ic, sim_in_real_time=True)
    for _ in range(steps):
        x = r.get_poses()
        r.set_velocities(np.arange(N), dxu)
        r.step()
    r.debug()

The official simulator V2 is the reference, output for output: the same calls
after the same ``np.random`` and ``random`` states give the same poses, step
counts, sensor readings, prints and random draws. The construction draws the
charger poses (stdlib ``random``), the random goals when none are given and
the start-up's waypoints (``np.random``), then drives every robot from its
charger to its goal with real :meth:`Robotarium.step` calls (counted, sensors
drawn, not validated). Each later ``step()`` is validated as on the testbed,
``debug()`` prints the official text, and :meth:`Robotarium.validation_report`
gives the same tallies as a dict (``RPS_REPORT=path.json`` also writes it).
What goes beyond the official (teams over 22, start-ups that never converge,
the report, the ``RPS_*`` switches) only applies where the official fails or
as new surface; ``docs/rps.md`` lists each case.
"""

from __future__ import annotations

import difflib
import inspect
import json
import time
from typing import Any

import numpy as np
from rps import _environment, _startup_cache
from rps._checks import check_bool, check_int, describe
from rps._drawing import drop_idle_redraws
from rps._quantiles import linear_quantile
from rps.errors import ArgumentError, CallOrderError, RobotCountError
from rps.robotarium_abc import ARobotarium
from rps.utilities._range_sensors import as_obstacles
from rps.utilities._range_sensors import measure as measure_range_sensors

__all__ = [
    "Robotarium",
    "STARTUP_MAX_STEPS",
    "STARTUP_MAX_STEPS_EXTENDED",
    "OFFICIAL_MAX_ROBOTS",
    "OFFICIAL_MAX_RANDOM_ROBOTS",
    # What the official module's star import gives a script (it imports these at its top; here on first use):
    "ARobotarium",
    "generate_random_poses",  # noqa: F822
    "generate_initial_poses",  # noqa: F822
    "create_at_pose",  # noqa: F822
    "determine_font_size",  # noqa: F822
    "create_uni_barrier_certificate",  # noqa: F822
    "create_pose_controller_hybrid",  # noqa: F822
    "simulate_distance_sensors",  # noqa: F822
]

_REEXPORTS = {
    "generate_random_poses": "misc",
    "generate_initial_poses": "misc",
    "create_at_pose": "misc",
    "determine_font_size": "misc",
    "create_uni_barrier_certificate": "barrier_certificates",
    "create_pose_controller_hybrid": "controllers",
    "simulate_distance_sensors": "sensors",
}


def __getattr__(name: str) -> Any:
    # The utilities the official imports eagerly, here on first use: `import rps.robotarium` stays light.
    if name in _REEXPORTS:
        import importlib

        return getattr(importlib.import_module(f"rps.utilities.{_REEXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

#: Start-up loop iterations after which the robots not yet in place are put there directly (RuntimeWarning).
#: The official loops for ever; where it finishes, it takes a few thousand steps at most.
STARTUP_MAX_STEPS = 30000
#: The same cap for the teams the official cannot start at all (over 22 robots, or 20+ without goals).
STARTUP_MAX_STEPS_EXTENDED = 3000
#: Largest team the official can seat on its 22 chargers (random.sample of 22 poses).
OFFICIAL_MAX_ROBOTS = 22
#: Largest team the official can give random goals (0.5 m apart in 2.75 m x 1.75 m).
OFFICIAL_MAX_RANDOM_ROBOTS = 19

_PARAMETERS = (
    ("number_of_robots", -1),
    ("show_figure", False),
    ("initial_conditions", np.array([])),
    ("use_distance_sensors", False),
    ("obstacles", None),
    ("sim_in_real_time", True),
    ("skip_initialization", False),
    ("show_arena_boundaries", True),
    ("show_robot_patches", True),
    ("show_distance_endpoints", True),
    ("show_distance_rays", False),
    ("show_obstacles", True),
)
_NAMES = [name for name, _ in _PARAMETERS]
_ERROR_KEYS = ("robots_too_close", "robots_outside_boundaries", "exceeded_actuator_limits")
_DRAW_OPTIONS = (
    "show_arena_boundaries", "show_robot_patches", "show_distance_endpoints", "show_distance_rays", "show_obstacles"
)


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


class Robotarium(ARobotarium):
    """The Robotarium simulator (V2 API).

    Parameters
    ----------
    number_of_robots : int
        Robots, 1..50. The default -1 takes N from ``initial_conditions``
        (an error without them).
    show_figure : bool
        Draw the arena (overridden by ``RPS_SHOW_FIGURE`` / ``RPS_VIDEO``;
        ``RPS_HEADLESS=1`` draws without a window).
    initial_conditions : numpy.ndarray
        Empty (random goals), or ``3 x N`` poses (m, rad) the start-up drives to.
    use_distance_sensors : bool
        Simulate the 7 range sensors each step.
    obstacles : numpy.ndarray, optional
        ``M x 2 x 2`` line segments (m) seen by the range sensors and drawn.
    sim_in_real_time : bool
        Pace ``step()`` to TIME_STEP of wall time (overridden by ``RPS_REALTIME``).
    skip_initialization : bool
        Put the robots at ``initial_conditions`` directly instead of driving them there.
    show_arena_boundaries, show_robot_patches, show_distance_endpoints, show_distance_rays, show_obstacles : bool
        What the figure shows.

    Notes
    -----
    The V1 positional call ``Robotarium(N, show_figure, sim_in_real_time,
    initial_conditions)`` is recognised by its third argument being a bool
    (V2's third parameter is the ``initial_conditions`` array) and mapped to
    the V2 keywords with a :class:`rps.errors.LegacyNameWarning`. Unknown
    keyword arguments raise :class:`rps.errors.ArgumentError` naming them.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # signature: see __signature__ below
        values = self._bind(args, kwargs)
        settings = _environment.read_settings()
        flags = {name: check_bool(name, values[name]) for name, default in _PARAMETERS if isinstance(default, bool)}
        ic = self._check_initial_conditions(values["initial_conditions"])
        number_of_robots = values["number_of_robots"]
        if isinstance(number_of_robots, (int, np.integer)) and not _is_bool(number_of_robots):
            if int(number_of_robots) == -1 and ic.size:
                number_of_robots = ic.shape[1]  # ours: -1 (the default) takes N from initial_conditions
        n = check_int("number_of_robots", number_of_robots)
        if not 1 <= n <= 50:
            # The official fails here too (random.sample refuses N < 0; no random goals for N = 0).
            hint = " (the default -1 takes N from initial_conditions, which are empty)" if n == -1 else ""
            raise RobotCountError(f"number_of_robots: expected an int in [1, 50], got {n}{hint}")
        if ic.size and ic.shape[1] != n:
            raise ArgumentError(
                f"initial_conditions: expected shape (3, {n}) for number_of_robots={n}, got {describe(ic)}"
            )
        from rps._checks import check_obstacles

        check_obstacles("obstacles", values["obstacles"])  # before any draw

        # The official's order of draws: chargers (stdlib random), then random goals (np.random).
        from rps import _startup

        chargers = _startup.charger_poses(n)
        goals = ic if ic.size else _startup.spaced_poses(n, _startup.GOAL_SPACING)
        super().__init__(
            number_of_robots=n,
            poses=chargers,
            show_figure=settings.resolve_show_figure(flags["show_figure"]),
            use_distance_sensors=flags["use_distance_sensors"],
            obstacles=values["obstacles"],
            draw_options={k: flags[k] for k in _DRAW_OPTIONS},
            settings=settings,
        )
        self._requested = {"show_figure": flags["show_figure"], "sim_in_real_time": flags["sim_in_real_time"]}
        self._sim_in_real_time: bool = settings.resolve_realtime(flags["sim_in_real_time"])
        self._previous_render_time = time.perf_counter()
        self._called_step_already = True
        self._checked_poses_already = False
        self._errors: dict[str, int] = {}
        self._iteration = 0
        self.skip_initialization: bool = flags["skip_initialization"]
        self.initial_conditions: np.ndarray = goals
        # Ours: bookkeeping for the report.
        self._first_error: dict[str, int | None] = dict.fromkeys(_ERROR_KEYS, None)
        self._compute_s: list[float] = []
        self._first_step_t: float | None = None
        self._last_step_end: float | None = None
        self._startup_steps = 0
        self._startup_wall_s = self._startup_drive_s = 0.0
        self._startup_source = "skipped"
        self._startup_placed: list[int] = []

        self._official_startup = n <= OFFICIAL_MAX_ROBOTS and (ic.size > 0 or n <= OFFICIAL_MAX_RANDOM_ROBOTS)
        if self.skip_initialization:
            self._poses = goals.copy()
        else:  # the drive, or its outcome restored from the start-up cache (docs/rps.md)
            _startup_cache.run(self, goals, cacheable=type(self) is Robotarium)
        self._startup_steps = self._iteration
        self.initializing = False
        if self._figure is not None:
            self._figure.update(self._poses)
            if not self._figure.headless:
                self._figure.refresh(record=False)

    # ---------------------------------------------------------------- arguments
    @classmethod
    def _bind(cls, args: tuple, kwargs: dict) -> dict:
        unknown = [k for k in kwargs if k not in _NAMES]
        if unknown:
            key = unknown[0]
            close = difflib.get_close_matches(key, _NAMES, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ArgumentError(
                f"{key}: unknown keyword argument of Robotarium{hint}; the keywords are {', '.join(_NAMES)}"
            )
        if len(args) > len(_NAMES):
            raise ArgumentError(f"Robotarium: expected at most {len(_NAMES)} positional arguments, got {len(args)}")
        values = dict(_PARAMETERS)
        values["initial_conditions"] = np.array([])
        for name, value in zip(_NAMES, args, strict=False):
            if name in kwargs:
                raise ArgumentError(f"{name}: given both by position and by keyword")
            values[name] = value
        values.update(kwargs)
        # V1 order was (number_of_robots, show_figure, sim_in_real_time, initial_conditions):
        # a bool in the third place can only be V1's sim_in_real_time.
        if len(args) >= 3 and _is_bool(args[2]) and "sim_in_real_time" not in kwargs:
            from rps.compat import warn_legacy

            warn_legacy("Robotarium(positional V1 arguments)", stacklevel=4)
            values["sim_in_real_time"] = args[2]
            values["initial_conditions"] = args[3] if len(args) >= 4 else kwargs.get("initial_conditions", np.array([]))
            if len(args) >= 4 and "use_distance_sensors" not in kwargs:
                values["use_distance_sensors"] = False
            if len(args) > 4:
                raise ArgumentError(f"Robotarium: the V1 positional form takes at most 4 arguments, got {len(args)}")
        return values

    def _check_initial_conditions(self, initial_conditions: Any) -> np.ndarray:
        from rps._checks import check_array

        if not isinstance(initial_conditions, np.ndarray):
            raise ArgumentError(
                "initial_conditions: expected an ndarray (empty, or of shape (3, N)), got "
                f"{describe(initial_conditions)}"
            )
        if initial_conditions.size == 0:
            return np.zeros((3, 0))
        ic = check_array("initial_conditions", initial_conditions, (3, None)).astype(np.float64, copy=True)
        b = self.BOUNDARIES
        outside = (ic[0] < b[0]) | (ic[0] > b[1]) | (ic[1] < b[2]) | (ic[1] > b[3])
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise ArgumentError(
                f"initial_conditions: expected positions inside BOUNDARIES {b.tolist()}, got robot {i} at "
                f"({ic[0, i]:.3f}, {ic[1, i]:.3f})"
            )
        return ic

    @property
    def sim_in_real_time(self) -> bool:
        """Whether ``step()`` is paced to TIME_STEP of wall time (after ``RPS_REALTIME``)."""
        return self._sim_in_real_time

    # ---------------------------------------------------------------- start-up
    def initialize(self, initial_conditions: np.ndarray) -> None:
        """Drive the robots to ``initial_conditions`` as the testbed does (prints two lines).

        The hybrid pose controller (angular limit pi/3, position error 0.05 m,
        epsilon 0.03 m, rotation error 0.1 rad) behind the default unicycle
        barrier certificate, solved exactly as the testbed solves it, until
        every robot is within 0.05 m and 0.2 rad of its goal. A robot that has
        not moved 0.1 m in 150 steps drives to a random waypoint 0.25 m around
        it until it has. Each iteration is a real :meth:`step`. Waypoints are
        drawn up front (``generate_random_poses``, spacing 0.4 m) and for each
        deadlock (``np.random.uniform``), as the official draws them.

        Parameters
        ----------
        initial_conditions : numpy.ndarray
            ``3 x N`` goal poses (m, rad).

        Warns
        -----
        RuntimeWarning
            After STARTUP_MAX_STEPS iterations (where the official would loop
            for ever) the robots still away are placed at their goals.
        """
        from rps import _startup

        official, cap = self._startup_limits()
        _startup.drive(self, initial_conditions, official=official, cap=cap)

    def _startup_limits(self) -> tuple[bool, int]:
        """Whether the start-up solves the testbed's QP (the official can run it), and its iteration cap."""
        official = getattr(self, "_official_startup", True)
        # The caps are read here, at each start-up, so that a test can lower them on this module.
        return official, STARTUP_MAX_STEPS if official else STARTUP_MAX_STEPS_EXTENDED

    # ---------------------------------------------------------------- the loop
    def _pace(self) -> None:
        """Sleep (never busy-wait) until TIME_STEP of wall time has passed since the previous step."""
        wait = self._previous_render_time + self.TIME_STEP - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        self._previous_render_time = time.perf_counter()

    def get_poses(self) -> np.ndarray:
        """The poses of the robots, ``3 x N`` ``[x; y; theta]`` (m, rad), a copy.

        Raises
        ------
        rps.errors.CallOrderError
            Called twice without a ``step()`` in between (an AssertionError, as the official's).
        """
        if self._checked_poses_already:
            raise CallOrderError(
                "get_poses: called twice without step() in between; call step() after each get_poses()"
            )
        self._called_step_already = False
        self._checked_poses_already = True
        return self._poses.copy()

    def _command_step(self) -> int:
        return self._iteration - self._startup_steps if not self.initializing else 0

    def step(self) -> None:
        """Validate the commands and poses, then advance the robots one TIME_STEP.

        In order: validation tallies (not during the start-up), iteration
        count, wheel-speed thresholding (the thresholded command stays for the
        next steps), forward-Euler integration with heading wrap, range
        sensors (when enabled), encoders, accelerometer, gyroscope,
        magnetometer, orientation, drawing, real-time pacing.

        Raises
        ------
        rps.errors.CallOrderError
            Called without a ``get_poses()`` since the previous step.
        """
        now = time.perf_counter()
        if self._called_step_already:
            raise CallOrderError("step: called without get_poses() since the previous step; call get_poses() first")
        self._called_step_already = True
        self._checked_poses_already = False
        # The wheel speeds of the command, read by the validation and then clipped by the threshold.
        wheels = self._uni_to_diff(self._velocities)  # type: ignore[has-type]
        if not self.initializing:
            if self._first_step_t is None:
                self._first_step_t = now
                if self._settings.headless:
                    drop_idle_redraws()
            elif self._last_step_end is not None:
                self._compute_s.append(now - self._last_step_end)
            before = {k: self._errors.get(k, 0) for k in _ERROR_KEYS}
            self._errors = self._validate(self._errors, wheels)
            for key in _ERROR_KEYS:
                if self._first_error[key] is None and self._errors.get(key, 0) != before[key]:
                    self._first_error[key] = self._iteration - self._startup_steps
        self._iteration += 1

        v: np.ndarray = self._threshold(self._velocities, wheels)  # type: ignore[has-type]
        self._velocities = v
        self._velocities_old = v.copy()
        p, dt = self._poses, self.TIME_STEP
        forward = dt * v[0, :]
        p[0, :] += forward * np.cos(p[2, :])
        p[1, :] += forward * np.sin(p[2, :])
        p[2, :] += dt * v[1, :]
        p[2, :] = np.arctan2(np.sin(p[2, :]), np.cos(p[2, :]))

        if self._distance_sensors_enabled:
            # simulate_distance_sensors without re-checking our own constants, and the end points
            # (the official's _calculate_endpoints) from the same rays.
            self._distances, self._distance_endpoints = measure_range_sensors(
                self._poses,
                as_obstacles(self.obstacles),
                np.asarray(self.DISTANCE_SENSORS_ORIENTATION, dtype=float),
                self.ROBOT_DIAMETER,
                self.CENTER_OFFSET,
                self.DISTANCE_SENSOR_RANGE,
                self.DISTANCE_SENSOR_ERROR,
                self.DISTANCE_SENSOR_DROPOUT_PROB,
                self.DISTANCE_SENSOR_OUTLIER_PROB,
            )
        self.simulate_encoder_readings()
        self.simulate_accelerations()
        self.simulate_gyros()
        self.simulate_magnetometers()
        self.simulate_orientations()

        fig = self._figure
        if fig is not None and (not self.initializing or not fig.headless):
            endpoints = origins = None
            if self._distance_sensors_enabled and not self.initializing:
                endpoints = self._distance_endpoints
                if fig.rays is not None:
                    origins = self._ray_origins()
            fig.update(self._poses, endpoints, origins)
            fig.refresh(record=not self.initializing)
        if self._sim_in_real_time:
            self._pace()
        if not self.initializing:
            self._last_step_end = time.perf_counter()

    # ---------------------------------------------------------------- sensor models
    def simulate_encoder_readings(self) -> None:
        """Add this step's wheel counts to the encoders (noise 0.25 sqrt(counts), at least 1 count; ``randn(2, N)``)."""
        dxdd = self._uni_to_diff(self._velocities)
        delta = dxdd * self.TIME_STEP * self.ENCODER_COUNTS_PER_REVOLUTION * self.MOTOR_GEAR_RATIO / (2 * np.pi)
        std = self.ENCODER_NOISE_STD * np.sqrt(np.maximum(np.abs(delta), 1.0))
        delta += std * np.random.randn(*delta.shape)
        self._encoders += np.round(delta)

    def simulate_accelerations(self) -> None:
        """Accelerometer ``3 x N`` (m/s^2): translational, tangential, centripetal, gravity -9.81 on z, noise.

        The terms are taken at the IMU (IMU_ORIENTATION); the noise is one ``randn(3, N)``.

        The translational and tangential terms use the change of command over
        the step, which the official takes after storing the command as the
        previous one: they are zero, as there.
        """
        n = self.number_of_robots
        imu = self.IMU_ORIENTATION
        linear_acc = (self._velocities[0, :] - self._velocities_old[0, :]) / self.TIME_STEP
        angular_acc = (self._velocities[1, :] - self._velocities_old[1, :]) / self.TIME_STEP
        omega2 = np.square(self._velocities[1, :])
        # Row by row, the official's sum translational + tangential + centripetal + gravity, in that order.
        acc = np.empty((3, n))
        acc[0] = linear_acc + -angular_acc * imu[1] + -omega2 * imu[0] + 0.0
        acc[1] = 0.0 + angular_acc * imu[0] + -omega2 * imu[1] + 0.0
        acc[2] = 0.0 + 0.0 + 0.0 + self.GRAVITY_Z
        self._accelerations = acc + self.ACCELEROMETER_NOISE_STDS.reshape(3, 1) * np.random.randn(3, n)

    def simulate_gyros(self) -> None:
        """Gyroscope ``3 x N`` (rad/s): ``[0, 0, omega]`` plus noise (one ``randn(3, N)``)."""
        n = self.number_of_robots
        noise = self.GYRO_NOISE_STDS.reshape(3, 1) * np.random.randn(3, n)
        rate = np.zeros((3, n))
        rate[2] = self._velocities[1, :]
        self._gyros = rate + noise

    def simulate_magnetometers(self) -> None:
        """Magnetometer ``3 x N`` (uT): ``[XY cos(theta), -XY sin(theta), Z]`` plus noise (one ``randn(3, N)``)."""
        n = self.number_of_robots
        theta = self._poses[2, :]
        noise = self.MAGNETOMETER_NOISE_STDS.reshape(3, 1) * np.random.randn(3, n)
        field = np.empty((3, n))
        field[0] = self.MAGNETOMETER_XY_AVG * np.cos(theta)
        field[1] = -self.MAGNETOMETER_XY_AVG * np.sin(theta)
        field[2] = self.MAGNETOMETER_Z_AVG
        self._magnetic_fields = field + noise

    def simulate_orientations(self) -> None:
        """Orientation ``(N,)`` degrees: heading plus noise, modulo 360 (one ``randn(N)``)."""
        n = self.number_of_robots
        degrees = self._poses[2, :] * (180.0 / np.pi)
        self._orientations = np.mod(degrees + self.ORIENTATION_NOISE_STD * np.random.randn(n), 360.0)

    # ---------------------------------------------------------------- verdict
    def validation_report(self) -> dict:
        """The validation tallies of the run so far, as plain JSON types.

        Returns
        -------
        dict
            ``n_robots``; ``iterations`` (validated steps, the start-up
            excluded) and ``duration_s`` (iterations * TIME_STEP);
            ``total_iterations`` (``r._iteration``: start-up included, what
            ``debug()`` counts) and ``debug_duration_s``; ``verdict``
            (``"ok"``, ``"warnings"`` or ``"errors"``, as ``debug()``);
            ``errors`` (``robots_too_close`` per pair and step,
            ``robots_outside_boundaries`` and ``exceeded_actuator_limits`` per
            step; 0 when absent); ``actuator_limit_fraction`` (per validated
            step); ``first_error_step`` (validated step of the first count, or
            None); ``wall_time_s`` (first validated step to the end of the
            last); ``step_compute_s`` (``median``, ``p99``, ``max`` of the
            script's time between steps, pacing excluded; None before two
            steps); ``startup`` (``steps``, ``wall_time_s`` of this
            start-up, ``robots_placed_directly``, ``source``: ``"computed"``,
            ``"restored"`` from the start-up cache or ``"skipped"``, and
            ``drive_wall_time_s``, the drive's own time when it was
            computed); ``sim_in_real_time``,
            ``show_figure``, ``rps`` (``"local-shim"``) and ``rps_version``.
        """
        total = self._iteration
        it = total - self._startup_steps
        errors = {k: int(self._errors.get(k, 0)) for k in _ERROR_KEYS}
        if errors["robots_too_close"] or errors["robots_outside_boundaries"]:
            verdict = "errors"
        elif errors["exceeded_actuator_limits"]:
            verdict = "warnings"
        else:
            verdict = "ok"
        compute: dict[str, float | None]
        if self._compute_s:
            c = np.sort(np.asarray(self._compute_s))
            compute = {"median": linear_quantile(c, 0.5), "p99": linear_quantile(c, 0.99), "max": float(c[-1])}
        else:
            compute = {"median": None, "p99": None, "max": None}
        wall = 0.0
        if self._first_step_t is not None and self._last_step_end is not None:
            wall = self._last_step_end - self._first_step_t
        return {
            "n_robots": self.number_of_robots,
            "iterations": it,
            "duration_s": it * self.TIME_STEP,
            "total_iterations": total,
            "debug_duration_s": total * self.TIME_STEP,
            "verdict": verdict,
            "errors": errors,
            "actuator_limit_fraction": errors["exceeded_actuator_limits"] / it if it else 0.0,
            "first_error_step": dict(self._first_error),
            "wall_time_s": wall,
            "step_compute_s": compute,
            "startup": {
                "steps": self._startup_steps,
                "wall_time_s": self._startup_wall_s,
                "robots_placed_directly": list(self._startup_placed),
                "source": self._startup_source,
                "drive_wall_time_s": self._startup_drive_s,
            },
            "sim_in_real_time": self._sim_in_real_time,
            "show_figure": self.show_figure,
            "rps": "local-shim",
            "rps_version": _startup_cache.package_version(),
        }

    def validation_report_json(self) -> str:
        """:meth:`validation_report` as indented JSON text."""
        return json.dumps(self.validation_report(), indent=2) + "\n"

    def debug(self) -> None:
        """Print the official verdict on the run (duration over every step, start-up included; then the verdict).

        Also finishes a video being recorded (``RPS_VIDEO``) and writes the
        report to ``RPS_REPORT`` when set. The tallies are unchanged.
        """
        elapsed = self._iteration * self.TIME_STEP
        print(f"Your simulation took approximately {elapsed:.2f} real seconds to execute.\n")
        too_close = self._errors.get("robots_too_close", 0)
        outside = self._errors.get("robots_outside_boundaries", 0)
        actuator = self._errors.get("exceeded_actuator_limits", 0)
        if too_close + outside == 0 and actuator == 0:
            print("No errors or warnings in your simulation!  Your script will run on the Robotarium!\n")
        elif too_close + outside == 0:
            print("No hard errors detected, your script will run on the Robotarium!\n")
            print(
                f"WARNING: {actuator} out of {self._iteration} "
                f"(~{100 * actuator / max(self._iteration, 1):.0f}%) timesteps had velocity "
                f"command(s) exceed actuator limits.\n"
                f"         A large percentage of exceeded actuator commands will cause noticeable\n"
                f"         differences between this simulation and the physical Robotarium."
            )
        else:
            print("Errors detected, your script will NOT run on the Robotarium!\n")
            print("Errors:")
            if too_close:
                print(f"\t Simulation had {too_close} time steps where robots were too close (potential collision).")
            if outside:
                print(f"\t Simulation had {outside} time steps where robots were outside boundaries.")
            print("\nPlease fix the noted errors in your simulation; otherwise, your experiment will be rejected.")
        if self._figure is not None:
            self._figure.close_video()
        path = self._settings.report
        if path is not None:
            _environment.write_report_file(path, self.validation_report_json())

    def call_at_scripts_end(self) -> None:
        """V1 name of :meth:`debug` (warns once)."""
        from rps.compat import warn_legacy

        warn_legacy("call_at_scripts_end")
        self.debug()


Robotarium.__init__.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
    [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    + [inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=d) for name, d in _PARAMETERS]
)

