"""Abstract base of the Robotarium: the testbed's constants, argument checks, state, sensors, drawing.

:class:`ARobotarium` holds what the simulator and the testbed share; the
simulation itself (start-up drive, ``get_poses``/``step``, validation,
``debug``) is :class:`rps.robotarium.Robotarium`.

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
from rps._checks import check_array, check_bool, check_ids, check_int, check_obstacles, describe
from rps._drawing import RobotFigure, robot_colormap
from rps.errors import ArgumentError, NonFiniteVelocityError

__all__ = ["ARobotarium"]


def _frozen(values) -> np.ndarray:
    arr = np.array(values, dtype=np.float64)
    arr.setflags(write=False)  # class-level constants: a script cannot change them for everyone
    return arr


def _rotation_xyz(angles: np.ndarray) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` for ``angles = [roll, pitch, yaw]`` (rad)."""
    r, p, y = angles
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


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
    MAX_WHEEL_VELOCITY = MAX_LINEAR_VELOCITY / WHEEL_RADIUS
    MAX_ANGULAR_VELOCITY = 2 * (WHEEL_RADIUS / ROBOT_DIAMETER) * (MAX_LINEAR_VELOCITY / WHEEL_RADIUS)

    DISTANCE_SENSOR_RANGE = 1.2
    DISTANCE_SENSOR_ERROR = 0.03
    DISTANCE_SENSOR_DROPOUT_PROB = 0.035
    DISTANCE_SENSOR_OUTLIER_PROB = 0.014
    DISTANCE_SENSORS_ORIENTATION = _frozen(
        [
            [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
            [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
            [np.pi, np.pi / 2, np.pi / 4, 0.0, -np.pi / 4, -np.pi / 2, -np.pi],
        ]
    )

    ENCODER_COUNTS_PER_REVOLUTION = 28
    MOTOR_GEAR_RATIO = 100.37
    ENCODER_NOISE_STD = 0.25

    ACCELEROMETER_NOISE_STDS = _frozen([0.012929, 0.012127, 0.052979])
    GYRO_NOISE_STDS = _frozen([0.001663, 0.001216, 0.002372])
    MAGNETOMETER_NOISE_STDS = _frozen([3.275843, 2.365798, 5.232685])
    MAGNETOMETER_Z_AVG = -39.8594
    MAGNETOMETER_XY_AVG = 6.0712
    ORIENTATION_NOISE_STD = 0.310830
    IMU_ORIENTATION = _frozen([0.0594 - 0.00319, 0.0344628 - 0.0475, 0.0])

    #: Standard gravity (m/s^2) felt by the accelerometer's z axis at rest.
    GRAVITY = 9.80665
    #: Tolerance (rad/s) on the wheel-speed limit: a command exactly at the
    #: limit that rounds a hair above it is not an actuator warning.
    WHEEL_VELOCITY_TOLERANCE = 1e-9

    def __init__(
        self,
        number_of_robots=-1,
        show_figure=False,
        initial_conditions=np.array([]),
        use_distance_sensors=False,
        obstacles=None,
        sim_in_real_time=True,
        skip_initialization=False,
        show_arena_boundaries=True,
        show_robot_patches=True,
        show_distance_endpoints=True,
        show_distance_rays=False,
        show_obstacles=True,
    ):
        self._settings = _environment.read_settings()
        flags = {
            name: check_bool(name, value)
            for name, value in (
                ("show_figure", show_figure),
                ("use_distance_sensors", use_distance_sensors),
                ("sim_in_real_time", sim_in_real_time),
                ("skip_initialization", skip_initialization),
                ("show_arena_boundaries", show_arena_boundaries),
                ("show_robot_patches", show_robot_patches),
                ("show_distance_endpoints", show_distance_endpoints),
                ("show_distance_rays", show_distance_rays),
                ("show_obstacles", show_obstacles),
            )
        }
        ic = self._check_initial_conditions(initial_conditions)
        if isinstance(number_of_robots, (int, np.integer)) and not isinstance(number_of_robots, (bool, np.bool_)):
            if int(number_of_robots) == -1 and ic.size:
                number_of_robots = ic.shape[1]  # -1 (the default): take N from initial_conditions
        n = check_int("number_of_robots", number_of_robots, 0, 50)
        if ic.size and ic.shape[1] != n:
            raise ArgumentError(
                f"initial_conditions: expected shape (3, {n}) for number_of_robots={n}, got {describe(ic)}"
            )
        self.number_of_robots: int = n
        self.initial_conditions: np.ndarray = ic
        self.use_distance_sensors: bool = flags["use_distance_sensors"]
        self.obstacles: np.ndarray = check_obstacles("obstacles", obstacles)
        self.skip_initialization: bool = flags["skip_initialization"]
        self._requested = {"show_figure": flags["show_figure"], "sim_in_real_time": flags["sim_in_real_time"]}
        self.show_figure: bool = self._settings.resolve_show_figure(flags["show_figure"])
        self.sim_in_real_time: bool = self._settings.resolve_realtime(flags["sim_in_real_time"])
        self._draw_options = {k: flags[k] for k in flags if k.startswith("show_") and k != "show_figure"}

        self._poses = np.zeros((3, n))
        self._velocities = np.zeros((2, n))
        self._applied = np.zeros((2, n))  # thresholded velocities of the last step
        self._applied_prev = np.zeros((2, n))
        self._wheel_angles = np.zeros((2, n))  # rad turned by [left; right] wheels since start
        self._distances = np.full((self.DISTANCE_SENSORS_ORIENTATION.shape[1], n), np.nan)
        self._endpoints = np.full((2, self.DISTANCE_SENSORS_ORIENTATION.shape[1], n), np.nan)
        self._imu_cache: dict[str, np.ndarray] = {}
        self._iterations = 0
        self._figure: RobotFigure | None = None
        self._warned_sensors = False
        self._mount = _rotation_xyz(self.IMU_ORIENTATION)

    # ---------------------------------------------------------------- checks
    def _check_initial_conditions(self, initial_conditions: Any) -> np.ndarray:
        if not isinstance(initial_conditions, np.ndarray):
            raise ArgumentError(
                f"initial_conditions: expected an ndarray (empty, or of shape (3, N)), got {describe(initial_conditions)}"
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
        ic[2] = np.arctan2(np.sin(ic[2]), np.cos(ic[2]))
        return ic

    # ---------------------------------------------------------------- figure
    def _make_figure(self, headless: bool) -> RobotFigure:
        video = self._settings.video
        fig = RobotFigure(
            self._poses,
            self.BOUNDARIES,
            self.ROBOT_DIAMETER,
            headless=headless,
            obstacles=self.obstacles,
            use_distance_sensors=self.use_distance_sensors,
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

        Parameters
        ----------
        ids : int or sequence of int or numpy.ndarray
            Robot indices (0-based, distinct), e.g. ``np.arange(N)``.
        velocities : numpy.ndarray
            ``2 x len(ids)`` ``[v; omega]`` (m/s, rad/s); ``(2,)`` for one id.

        Raises
        ------
        rps.errors.ArgumentError
            Bad shapes or indices.
        rps.errors.NonFiniteVelocityError
            A NaN or infinite command (the robot and step are named).
        """
        idx = check_ids("ids", ids, self.number_of_robots)
        if isinstance(velocities, np.ndarray) and velocities.shape == (2,) and idx.size == 1:
            velocities = velocities.reshape(2, 1)
        v = check_array("velocities", velocities, (2, idx.size), finite=False)
        bad = ~np.isfinite(v)
        if bad.any():
            col = int(np.flatnonzero(bad.any(axis=0))[0])
            raise NonFiniteVelocityError(
                f"velocities: non-finite command [v, omega] = [{v[0, col]}, {v[1, col]}] for robot {int(idx[col])} "
                f"at step {self._iterations}"
            )
        self._velocities[:, idx] = v

    def _wheel_speeds(self, dxu: np.ndarray) -> np.ndarray:
        """``[left; right]`` wheel speeds (rad/s) of unicycle commands ``dxu`` (``2 x N``)."""
        two_v = 2.0 * dxu[0]
        l_omega = self.BASE_LENGTH * dxu[1]
        out = np.empty((2, two_v.shape[0]))
        np.subtract(two_v, l_omega, out=out[0])
        np.add(two_v, l_omega, out=out[1])
        out /= 2.0 * self.WHEEL_RADIUS
        return out

    def _threshold(self, dxu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clip each wheel to +-MAX_WHEEL_VELOCITY; return (thresholded dxu, wheel speeds after clipping)."""
        wheels = np.clip(self._wheel_speeds(dxu), -self.MAX_WHEEL_VELOCITY, self.MAX_WHEEL_VELOCITY)
        R, L = self.WHEEL_RADIUS, self.BASE_LENGTH
        out = np.vstack((R * (wheels[0] + wheels[1]) / 2.0, R * (wheels[1] - wheels[0]) / L))
        return out, wheels

    def _exceeds_wheel_limit(self, dxu: np.ndarray) -> bool:
        return bool(np.any(np.abs(self._wheel_speeds(dxu)) > self.MAX_WHEEL_VELOCITY + self.WHEEL_VELOCITY_TOLERANCE))

    def _integrate(self, dxu: np.ndarray) -> np.ndarray:
        """Threshold ``dxu`` at the wheels and advance the poses one TIME_STEP (forward Euler, heading wrapped)."""
        applied, wheels = self._threshold(dxu)
        dt = self.TIME_STEP
        p = self._poses
        p[0] += dt * applied[0] * np.cos(p[2])
        p[1] += dt * applied[0] * np.sin(p[2])
        p[2] = np.arctan2(np.sin(p[2] + dt * applied[1]), np.cos(p[2] + dt * applied[1]))
        self._wheel_angles += dt * wheels
        self._applied_prev, self._applied = self._applied, applied
        return applied

    # ---------------------------------------------------------------- sensors
    def _update_sensors(self) -> None:
        """Refresh the sensors after a step (distance rays drawn now; IMU noise when first read)."""
        self._imu_cache = {}
        if self.use_distance_sensors:
            from rps.utilities.sensors import _measure

            self._distances, self._endpoints = _measure(
                self._poses,
                self.obstacles,
                self.DISTANCE_SENSORS_ORIENTATION,
                self.ROBOT_DIAMETER,
                self.CENTER_OFFSET,
                self.DISTANCE_SENSOR_RANGE,
                self.DISTANCE_SENSOR_ERROR,
                self.DISTANCE_SENSOR_DROPOUT_PROB,
                self.DISTANCE_SENSOR_OUTLIER_PROB,
            )

    def _warn_no_sensors(self) -> None:
        if not self.use_distance_sensors and not self._warned_sensors:
            self._warned_sensors = True
            warnings.warn(
                "get_distances: the Robotarium was built with use_distance_sensors=False; the readings are NaN",
                UserWarning,
                stacklevel=3,
            )

    def get_distances(self) -> np.ndarray:
        """Range-sensor readings, ``7 x N`` (m): NaN before the first step, ``-1`` where nothing is within range or the reading dropped out."""
        self._warn_no_sensors()
        return self._distances.copy()

    def get_distance_endpoints(self) -> np.ndarray:
        """World coordinates of each reading's end point, ``2 x 7 x N`` (m; NaN where there is no reading)."""
        self._warn_no_sensors()
        return self._endpoints.copy()

    def _noisy(self, key: str, clean: np.ndarray, stds: np.ndarray) -> np.ndarray:
        # One draw per sensor per step: reading twice within a step gives the same values.
        if key not in self._imu_cache:
            self._imu_cache[key] = clean + np.asarray(stds).reshape(-1, 1) * np.random.standard_normal(clean.shape)
        return self._imu_cache[key].copy()

    def get_accelerations(self) -> np.ndarray:
        """Accelerometer, ``3 x N`` (m/s^2) in the IMU frame: ``[dv/dt, v omega, g]`` of the body, rotated by IMU_ORIENTATION, plus noise."""
        v, w = self._applied
        body = np.vstack(((v - self._applied_prev[0]) / self.TIME_STEP, v * w, np.full_like(v, self.GRAVITY)))
        return self._noisy("acc", self._mount.T @ body, self.ACCELEROMETER_NOISE_STDS)

    def get_gyros(self) -> np.ndarray:
        """Gyroscope, ``3 x N`` (rad/s) in the IMU frame: body rate ``[0, 0, omega]`` rotated by IMU_ORIENTATION, plus noise."""
        w = self._applied[1]
        body = np.vstack((np.zeros_like(w), np.zeros_like(w), w))
        return self._noisy("gyro", self._mount.T @ body, self.GYRO_NOISE_STDS)

    def get_magnetic_fields(self) -> np.ndarray:
        """Magnetometer, ``3 x N`` (uT) in the IMU frame; the horizontal field (MAGNETOMETER_XY_AVG) points along world +x."""
        th = self._poses[2]
        body = np.vstack(
            (self.MAGNETOMETER_XY_AVG * np.cos(th), -self.MAGNETOMETER_XY_AVG * np.sin(th), np.full_like(th, self.MAGNETOMETER_Z_AVG))
        )
        return self._noisy("mag", self._mount.T @ body, self.MAGNETOMETER_NOISE_STDS)

    def get_orientations(self) -> np.ndarray:
        """Heading of each robot, ``(N,)`` degrees in ``[0, 360)`` (noise ORIENTATION_NOISE_STD)."""
        deg = np.degrees(self._poses[2])[None, :]
        out = np.mod(self._noisy("orient", deg, np.array([self.ORIENTATION_NOISE_STD]))[0], 360.0)
        return np.where(out >= 360.0, 0.0, out)  # mod can round up to exactly 360

    def get_encoders(self) -> np.ndarray:
        """Wheel encoder counts ``[left; right]`` since start, ``2 x N`` int32 (noise ENCODER_NOISE_STD counts)."""
        counts = self._wheel_angles / (2 * np.pi) * self.ENCODER_COUNTS_PER_REVOLUTION * self.MOTOR_GEAR_RATIO
        noisy = self._noisy("enc", counts, np.array([self.ENCODER_NOISE_STD, self.ENCODER_NOISE_STD]))
        return np.rint(noisy).astype(np.int32)

    # ---------------------------------------------------------------- abstract
    @abstractmethod
    def get_poses(self) -> np.ndarray:
        """Return the poses, ``3 x N``."""

    @abstractmethod
    def step(self) -> None:
        """Advance one TIME_STEP."""
