"""Abstract base of the Robotarium: the testbed's constants, state, commands, sensors' storage, drawing.

:class:`ARobotarium` holds what the simulator and the testbed share; the
simulation itself (start-up drive, ``get_poses``/``step``, the sensor models,
``debug``) is :class:`rps.robotarium.Robotarium`. The arithmetic of the wheel
conversions, the thresholding and the validation follows the official
simulator V2 operation for operation, so that long loops agree with it to
rounding.

Units: m, s, rad (orientations in degrees where the API says so). Arrays use
the Robotarium layout, poses ``3 x N``, velocities ``2 x N`` ``[v; omega]``.
"""

from __future__ import annotations

import math
import warnings
import weakref
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from rps import _environment
from rps._checks import check_obstacles, describe
from rps._drawing import GTERNALRobotPatch, RobotFigure, drop_idle_redraws, gternal_patch, robot_colormap
from rps.errors import ArgumentError, NonFiniteVelocityError, SensorsDisabledError

# The official module's star import also gives its robot patch helpers.
__all__ = ["ARobotarium", "gternal_patch", "GTERNALRobotPatch"]


def _frozen(values) -> np.ndarray:
    arr = np.array(values, dtype=np.float64)
    arr.setflags(write=False)  # class-level constants: a script cannot change them for everyone
    return arr


class ARobotarium(ABC):
    """Common part of the simulated Robotarium and the testbed (V2 API).

    See :class:`rps.robotarium.Robotarium` for the parameters. The constants
    below are class attributes, readable as ``r.NAME``.
    """

    TIME_STEP = 0.033
    MAX_LINEAR_VELOCITY = 0.2
    ROBOT_DIAMETER = 0.11
    WHEEL_RADIUS = 0.016
    BASE_LENGTH = 0.11
    COLLISION_DIAMETER = 0.135
    COLLISION_OFFSET = 0.025
    BOUNDARIES = _frozen([-1.6, 1.6, -1.0, 1.0])
    CENTER_OFFSET = 0.01

    DISTANCE_SENSOR_ERROR = 0.03
    DISTANCE_SENSOR_DROPOUT_PROB = 0.035
    DISTANCE_SENSOR_OUTLIER_PROB = 0.014
    DISTANCE_SENSOR_RANGE = 1.2
    DISTANCE_SENSORS_ORIENTATION = _frozen(
        [
            [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
            [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
            [math.pi, math.pi / 2, math.pi / 4, 0.0, -math.pi / 4, -math.pi / 2, -math.pi],
        ]
    )

    ENCODER_COUNTS_PER_REVOLUTION = 28
    MOTOR_GEAR_RATIO = 100.37
    IMU_ORIENTATION = _frozen([0.0594 - 0.00319, 0.0344628 - 0.0475, 0.0])

    ENCODER_NOISE_STD = 0.25
    ACCELEROMETER_NOISE_STDS = _frozen([0.012929, 0.012127, 0.052979])
    GYRO_NOISE_STDS = _frozen([0.001663, 0.001216, 0.002372])
    MAGNETOMETER_NOISE_STDS = _frozen([3.275843, 2.365798, 5.232685])
    MAGNETOMETER_Z_AVG = -39.8594
    MAGNETOMETER_XY_AVG = 6.0712
    ORIENTATION_NOISE_STD = 0.310830

    MAX_WHEEL_VELOCITY = MAX_LINEAR_VELOCITY / WHEEL_RADIUS
    MAX_ANGULAR_VELOCITY = 2.0 * (WHEEL_RADIUS / ROBOT_DIAMETER) * (MAX_LINEAR_VELOCITY / WHEEL_RADIUS)

    _poses: np.ndarray
    _velocities: np.ndarray
    _velocities_old: np.ndarray

    #: The accelerometer's gravity reading on its z axis at rest (m/s^2), as the official model has it.
    GRAVITY_Z = -9.81

    def __init__(
        self,
        *,
        number_of_robots: int,
        poses: np.ndarray,
        show_figure: bool,
        use_distance_sensors: bool,
        obstacles: Any,
        draw_options: dict[str, bool],
        settings: _environment.DryRunSettings,
    ) -> None:
        n = number_of_robots
        self._settings = settings
        self.number_of_robots: int = n
        self.show_figure: bool = show_figure
        for name, value in draw_options.items():
            setattr(self, name, value)
        self._draw_options = dict(draw_options)

        self._velocities = np.zeros((2, n))
        self._velocities_old = np.zeros((2, n))
        self._poses = np.array(poses, dtype=np.float64, copy=True).reshape(3, n)
        self._distances = np.full((7, n), np.nan)  # NaN until the first sensor simulation
        self._accelerations = np.zeros((3, n))
        self._orientations = np.zeros(n)
        self._magnetic_fields = np.zeros((3, n))
        self._gyros = np.zeros((3, n))
        self._initial_encoders = np.zeros((2, n))
        self._encoders = np.zeros((2, n))
        self._leds = np.zeros((3, n))
        self._distance_sensors_enabled: bool = use_distance_sensors
        self._distance_endpoints = np.full((2, 7, n), np.nan)
        self._warned_sensors = False

        # The official keeps what it was given (None stays None); the drawing wants an array.
        self._obstacle_array = check_obstacles("obstacles", obstacles)
        self.obstacles = None if obstacles is None else self._obstacle_array

        self._figure: RobotFigure | None = None
        if settings.headless:
            drop_idle_redraws()  # again at the first experiment step, for figures made after this
        # A headless figure nobody looks at costs a matplotlib import and a figure (about 0.3 s):
        # build it when the script reaches for r._fig / r._axes_handle. A video needs it from the start.
        if self.show_figure and not (settings.draw_headless and settings.video is None):
            self._figure = self._make_figure(headless=settings.draw_headless)
        self.initializing = True

    @property
    def use_distance_sensors(self) -> bool:
        """Whether the 7 range sensors are simulated each step."""
        return self._distance_sensors_enabled

    # ---------------------------------------------------------------- figure
    def _make_figure(self, headless: bool) -> RobotFigure:
        video = self._settings.video
        fig = RobotFigure(
            self._poses,
            self.BOUNDARIES,
            self.ROBOT_DIAMETER,
            headless=headless,
            obstacles=self._obstacle_array,
            use_distance_sensors=self._distance_sensors_enabled,
            video=video,
            time_step=self.TIME_STEP,
            **self._draw_options,
        )
        if video is not None:
            weakref.finalize(self, fig.close_video)
        return fig

    def _ensure_figure(self) -> RobotFigure:
        if self._figure is None:
            # Scripts written for the testbed (which always draws) may reach for the
            # axes with show_figure=False: give them a headless figure, as the testbed would.
            self._figure = self._make_figure(headless=True)
        return self._figure

    @property
    def _fig(self):
        """The matplotlib Figure of the arena (created headless on first use if show_figure is off)."""
        return self._ensure_figure().fig

    @property
    def _axes_handle(self):
        """The matplotlib Axes of the arena (equal aspect, BOUNDARIES padded by 0.05 m, axis off)."""
        return self._ensure_figure().ax

    @property
    def figure(self):
        """V1 name of ``_fig`` (warns once)."""
        from rps.compat import warn_legacy

        warn_legacy("Robotarium.figure")
        return self._fig

    @property
    def axes(self):
        """V1 name of ``_axes_handle`` (warns once)."""
        from rps.compat import warn_legacy

        warn_legacy("Robotarium.axes")
        return self._axes_handle

    def robot_colormap(self):
        """The matplotlib colormap of the robots' patches (``tab20``)."""
        return robot_colormap()

    # ---------------------------------------------------------------- commands
    def set_velocities(self, ids, velocities) -> None:
        """Command unicycle velocities to some robots (applied at the next ``step()``).

        Every call the official accepts does here what it does there: the
        commands are written as ``velocities_array[:, ids] = velocities``
        (numpy indexing: negative ids, repeated ids, masks and broadcasting
        included).

        Parameters
        ----------
        ids : int or sequence of int or numpy.ndarray
            Robot indices, e.g. ``np.arange(N)``.
        velocities : numpy.ndarray
            ``2 x K`` ``[v; omega]`` (m/s, rad/s) with ``K <= N``, ``K`` matching
            ``ids`` or 1; also ``(2,)`` for one id (ours only).

        Raises
        ------
        rps.errors.ArgumentError
            Velocities that are not an array or have more columns than robots,
            ids or shapes numpy cannot assign.
        rps.errors.NonFiniteVelocityError
            A NaN or infinite command (the robot and step are named).
        """
        if not isinstance(velocities, np.ndarray):
            raise ArgumentError(f"velocities: expected an ndarray of shape (2, K), got {describe(velocities)}")
        if velocities.ndim == 1 and velocities.shape == (2,):
            velocities = velocities.reshape(2, 1)  # ours: one robot's command as a flat pair
        if velocities.ndim < 2:
            raise ArgumentError(f"velocities: expected an ndarray of shape (2, K), got {describe(velocities)}")
        if velocities.dtype.kind not in "biuf":
            raise ArgumentError(f"velocities: expected real numbers, got {describe(velocities)}")
        if velocities.shape[1] > self.number_of_robots:
            raise ArgumentError(
                f"velocities: column count ({velocities.shape[1]}) must be <= "
                f"number_of_robots ({self.number_of_robots})"
            )
        new = self._velocities.copy()
        try:
            try:
                new[:, ids] = velocities
            except ValueError:
                if np.ndim(ids) != 0 or velocities.shape != (2, 1):
                    raise
                new[:, ids] = velocities[:, 0]  # ours: one id with a 2 x 1 command (numpy refuses the broadcast)
        except IndexError as exc:
            n = self.number_of_robots
            raise ArgumentError(f"ids: cannot index the {n} robots with {describe(ids)}: {exc}") from None
        except (ValueError, TypeError) as exc:
            what = f"{describe(velocities)} to ids {describe(ids)}"
            raise ArgumentError(f"velocities: cannot assign {what}: {exc}") from None
        bad = ~np.isfinite(new)
        if bad.any():
            col = int(np.flatnonzero(bad.any(axis=0))[0])
            raise NonFiniteVelocityError(
                f"velocities: non-finite command [v, omega] = [{new[0, col]}, {new[1, col]}] for robot {col} "
                f"at step {self._command_step()}"
            )
        self._velocities[...] = new

    def _command_step(self) -> int:
        """The step a command given now will be applied at (0 = the first step of the experiment)."""
        return 0

    def _uni_to_diff(self, dxu: np.ndarray) -> np.ndarray:
        """``[left; right]`` wheel speeds (rad/s) of unicycle commands ``dxu`` (``2 x N``)."""
        r, base = self.WHEEL_RADIUS, self.BASE_LENGTH
        two_v, l_omega = 2 * dxu[0, :], base * dxu[1, :]
        out = np.empty((2, two_v.shape[0]))
        np.multiply(1 / (2 * r), two_v - l_omega, out=out[0])
        np.multiply(1 / (2 * r), two_v + l_omega, out=out[1])
        return out

    def _diff_to_uni(self, dxdd: np.ndarray) -> np.ndarray:
        """Unicycle commands ``[v; omega]`` of ``[left; right]`` wheel speeds (``2 x N``)."""
        r, base = self.WHEEL_RADIUS, self.BASE_LENGTH
        out = np.empty((2, dxdd.shape[1]))
        np.multiply(r / 2, dxdd[0, :] + dxdd[1, :], out=out[0])
        np.multiply(r / base, dxdd[1, :] - dxdd[0, :], out=out[1])
        return out

    def _threshold(self, dxu: np.ndarray, wheels: np.ndarray | None = None) -> np.ndarray:
        """Clip each wheel to +-MAX_WHEEL_VELOCITY and convert back (the round trip rounds, as the official's).

        ``wheels``: ``_uni_to_diff(dxu)`` when the caller has it (it is clipped in place).
        """
        dxdd = self._uni_to_diff(dxu) if wheels is None else wheels
        over = np.abs(dxdd) > self.MAX_WHEEL_VELOCITY
        dxdd[over] = self.MAX_WHEEL_VELOCITY * np.sign(dxdd[over])
        return self._diff_to_uni(dxdd)

    def _validate(self, errors: dict, wheels: np.ndarray | None = None) -> dict:
        """Add this step's counts to ``errors`` (nothing while initializing) and return it.

        ``wheels``: ``_uni_to_diff`` of the current command when the caller has it (read only).

        Boundaries: once per step if any robot is outside. Collisions: once
        per pair whose collision centres (COLLISION_OFFSET ahead) are at most
        COLLISION_DIAMETER apart. Actuators: once per step if any wheel speed
        exceeds MAX_WHEEL_VELOCITY. A key appears on its first count.
        """
        if self.initializing:
            return errors
        p = self._poses
        b = self.BOUNDARIES
        x, y = p[0, :], p[1, :]
        if np.any((x < b[0]) | (x > b[1]) | (y < b[2]) | (y > b[3])):
            errors["robots_outside_boundaries"] = errors.get("robots_outside_boundaries", 0) + 1
        n = self.number_of_robots
        if n > 1:
            cx = p[0, :] + self.COLLISION_OFFSET * np.cos(p[2, :])
            cy = p[1, :] + self.COLLISION_OFFSET * np.sin(p[2, :])
            i, j = self._pair_indices()
            dx, dy = cx[i] - cx[j], cy[i] - cy[j]
            close = int(np.count_nonzero(np.sqrt(dx * dx + dy * dy) <= self.COLLISION_DIAMETER))
            if close:
                errors["robots_too_close"] = errors.get("robots_too_close", 0) + close
        if wheels is None:
            wheels = self._uni_to_diff(self._velocities)
        if np.any(np.abs(wheels) > self.MAX_WHEEL_VELOCITY):
            errors["exceeded_actuator_limits"] = errors.get("exceeded_actuator_limits", 0) + 1
        return errors

    def _pair_indices(self) -> tuple[np.ndarray, np.ndarray]:
        pairs = self.__dict__.get("_pairs")
        if pairs is None:  # N is fixed: the pair indices are built once
            pairs = self.__dict__["_pairs"] = np.triu_indices(self.number_of_robots, k=1)
        return pairs

    def _calculate_endpoints(self, distances: np.ndarray) -> np.ndarray:
        """World end points ``2 x 7 x N`` (m) of readings ``7 x N``; NaN where a reading is negative (none)."""
        p = self._poses
        o = self.DISTANCE_SENSORS_ORIENTATION
        c, s = np.cos(p[2, :]), np.sin(p[2, :])
        sx = c[None, :] * o[0, :, None] + (-s[None, :]) * o[1, :, None] + p[0, None, :]
        sy = s[None, :] * o[0, :, None] + c[None, :] * o[1, :, None] + p[1, None, :]
        ray = p[2, None, :] + o[2, :, None]
        out = np.full((2, 7, self.number_of_robots), np.nan)
        hit = distances >= 0
        out[0][hit] = (sx + distances * np.cos(ray))[hit]
        out[1][hit] = (sy + distances * np.sin(ray))[hit]
        return out

    def _ray_origins(self) -> np.ndarray:
        """World positions ``2 x 7 x N`` (m) of the range sensors (where the drawn rays start)."""
        p = self._poses
        o = self.DISTANCE_SENSORS_ORIENTATION
        c, s = np.cos(p[2, :]), np.sin(p[2, :])
        sx = c[None, :] * o[0, :, None] - s[None, :] * o[1, :, None] + p[0, None, :]
        sy = s[None, :] * o[0, :, None] + c[None, :] * o[1, :, None] + p[1, None, :]
        return np.stack((sx, sy))

    # ---------------------------------------------------------------- sensor getters
    def _warn_no_sensors(self) -> None:
        if not self._distance_sensors_enabled and not self._warned_sensors:
            self._warned_sensors = True
            warnings.warn(
                "get_distances: the Robotarium was built with use_distance_sensors=False; the readings are NaN",
                UserWarning,
                stacklevel=3,
            )

    def get_distances(self) -> np.ndarray:
        """Range-sensor readings, ``7 x N`` (m): NaN before the first step, ``-1`` for nothing in range or a dropout."""
        self._warn_no_sensors()
        return self._distances.copy()

    def get_distance_endpoints(self) -> np.ndarray:
        """World coordinates of each reading's end point, ``2 x 7 x N`` (m; NaN where there is no reading).

        Raises
        ------
        rps.errors.SensorsDisabledError
            Built with ``use_distance_sensors=False`` (an AttributeError, as the official's).
        """
        if not self._distance_sensors_enabled:
            raise SensorsDisabledError(
                "get_distance_endpoints: the Robotarium was built with use_distance_sensors=False; "
                "pass use_distance_sensors=True to get distance readings"
            )
        return self._distance_endpoints.copy()

    def get_accelerations(self) -> np.ndarray:
        """Accelerometer of the last step, ``3 x N`` (m/s^2)."""
        return self._accelerations.copy()

    def get_orientations(self) -> np.ndarray:
        """Heading of each robot at the last step, ``(N,)`` degrees in ``[0, 360]``."""
        return self._orientations.copy()

    def get_magnetic_fields(self) -> np.ndarray:
        """Magnetometer of the last step, ``3 x N`` (uT)."""
        return self._magnetic_fields.copy()

    def get_gyros(self) -> np.ndarray:
        """Gyroscope of the last step, ``3 x N`` (rad/s)."""
        return self._gyros.copy()

    def get_encoders(self) -> np.ndarray:
        """Wheel encoder counts ``[left; right]`` since construction (start-up included), ``2 x N`` int32."""
        return np.int32(self._encoders) - np.int32(self._initial_encoders)

    # ---------------------------------------------------------------- abstract
    @abstractmethod
    def get_poses(self) -> np.ndarray:
        """Return the poses, ``3 x N``."""

    @abstractmethod
    def initialize(self, initial_conditions: np.ndarray) -> None:
        """Drive the robots to ``initial_conditions``."""

    @abstractmethod
    def step(self) -> None:
        """Advance one TIME_STEP."""

    @abstractmethod
    def debug(self) -> None:
        """Print the verdict on the run."""
