"""An extended Kalman filter for a differential-drive (unicycle) robot.

The state is the pose ``[x, y, theta]`` (m, m, rad). :meth:`UnicycleEKF.predict`
moves it with the linear and angular velocities measured by the wheel
encoders, the ``update_*`` methods correct it with one measurement each:
a position fix (``update_gps``), the gyro's yaw rate (``update_gyro``), a
heading (``update_orientation``), or the range or bearing to a beacon at a
known place (``update_range``, ``update_bearing``). Every update uses the
Joseph form of the covariance update, which keeps ``P`` symmetric and
positive semi-definite.

Same constructor, methods and meanings as the companion module of the
official simulator's EKF example (``rps.examples.state_estimation.
extended_kalman_filter.uni_ekf``), so its scripts run on this one, with
these differences: ``update_gyro`` integrates the yaw rate over the ``dt``
it is given (the official measures wall-clock time between calls, which
makes a faster-than-real-time run wrong), accepts its noise as a float or
a 1 x 1 array, ``update_orientation`` prints nothing, ``covariance`` is the
current ``P`` (the official keeps the initial one there), and the bearing
update is ``update_bearing`` with the bearing's Jacobian.
"""

from __future__ import annotations

import numpy as np

__all__ = ["wrap_angle", "UnicycleEKF"]


def wrap_angle(angle):
    """``angle`` (rad, scalar or array) wrapped to [-pi, pi]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def _variance(name: str, value) -> np.ndarray:
    """A scalar measurement variance as a 1 x 1 array (accepts a float or any one-element array)."""
    arr = np.asarray(value, dtype=float)
    if arr.size != 1:
        raise ValueError(f"{name}: expected one variance (a float or a 1 x 1 array), got shape {arr.shape}")
    return arr.reshape(1, 1)


class UnicycleEKF:
    """Extended Kalman filter of a unicycle robot's pose, predicted from wheel encoders.

    Parameters
    ----------
    initial_state : numpy.ndarray, shape (3,) or (3, 1)
        Initial pose ``[x, y, theta]`` (m, m, rad). Copied.
    initial_covariance : numpy.ndarray, shape (3, 3)
        Initial covariance of the pose.
    b : float
        Wheel base: distance between the wheels (m), the full length.
    r : float
        Wheel radius (m).
    M : numpy.ndarray, shape (2, 2)
        Covariance of the wheels' measured angular velocities ``[right, left]`` ((rad/s)^2).
    Q : numpy.ndarray, shape (3, 3)
        Process noise covariance per second of the unicycle model (added as ``Q * dt``).

    Attributes
    ----------
    state : numpy.ndarray, shape (3,)
        Current pose estimate (m, m, rad), heading in [-pi, pi].
    P : numpy.ndarray, shape (3, 3)
        Current covariance of the estimate (also ``covariance``).
    base_length, wheel_radius : float
        ``b`` and ``r``.
    M, Q : numpy.ndarray
        The noise covariances given.
    previous_theta : float
        Heading at the last gyro update (rad): ``update_gyro`` compares the gyro's turn with the
        estimate's turn since then.
    """

    def __init__(self, initial_state: np.ndarray, initial_covariance: np.ndarray, b: float, r: float,
                 M: np.ndarray, Q: np.ndarray) -> None:
        state = np.array(initial_state, dtype=float).reshape(-1)
        if state.shape != (3,):
            raise ValueError(f"initial_state: expected 3 values [x, y, theta], got shape {np.shape(initial_state)}")
        P = np.array(initial_covariance, dtype=float)
        if P.shape != (3, 3):
            raise ValueError(f"initial_covariance: expected shape (3, 3), got {P.shape}")
        self.M = np.array(M, dtype=float)
        if self.M.shape != (2, 2):
            raise ValueError(f"M: expected shape (2, 2), got {self.M.shape}")
        self.Q = np.array(Q, dtype=float)
        if self.Q.shape != (3, 3):
            raise ValueError(f"Q: expected shape (3, 3), got {self.Q.shape}")
        if not b > 0 or not r > 0:
            raise ValueError(f"b, r: expected positive lengths (m), got b={b!r}, r={r!r}")
        self.state = state
        self.P = P
        self.base_length = float(b)
        self.wheel_radius = float(r)
        self.previous_theta = float(state[2])

    @property
    def covariance(self) -> np.ndarray:
        """The current covariance ``P``, shape (3, 3)."""
        return self.P

    # ------------------------------------------------------------------ model
    def form_fx(self, v: float, w: float, dt: float) -> np.ndarray:
        """Pose increment of the motion model over ``dt`` (s) at speeds ``v`` (m/s), ``w`` (rad/s): shape (3, 1)."""
        theta = self.state[2]
        return np.array([[v * dt * np.cos(theta)], [v * dt * np.sin(theta)], [w * dt]])

    def form_F(self, v: float, dt: float) -> np.ndarray:
        """Jacobian of the motion model with respect to the pose, shape (3, 3)."""
        theta = self.state[2]
        return np.array([[1.0, 0.0, -v * dt * np.sin(theta)], [0.0, 1.0, v * dt * np.cos(theta)], [0.0, 0.0, 1.0]])

    def form_G(self, dt: float) -> np.ndarray:
        """Map from ``[v, w]`` to the pose increment over ``dt`` (s), shape (3, 2)."""
        theta = self.state[2]
        return np.array([[dt * np.cos(theta), 0.0], [dt * np.sin(theta), 0.0], [0.0, dt]])

    def form_Q(self, dt: float) -> np.ndarray:
        """Process noise over ``dt`` (s): ``Q * dt``, shape (3, 3)."""
        return self.Q * dt

    def form_wheel_encoder_process_noise_matrix(self, dt: float) -> np.ndarray:
        """Pose noise over ``dt`` (s) from the wheels' speed noise ``M``, shape (3, 3).

        The pose increment is linear in the wheel speeds ``[right, left]`` with the
        Jacobian ``J`` (3 x 2), so its covariance is ``J M J^T``.
        """
        theta = self.state[2]
        along = 0.5 * self.wheel_radius * dt
        turn = self.wheel_radius / self.base_length * dt
        J = np.array([[along * np.cos(theta), along * np.cos(theta)],
                      [along * np.sin(theta), along * np.sin(theta)],
                      [turn, -turn]])
        return J @ self.M @ J.T

    # ------------------------------------------------------------------ filter
    def predict(self, v: float, w: float, dt: float) -> None:
        """Move the estimate by measured speeds over one interval.

        Parameters
        ----------
        v : float
            Linear velocity from the encoders (m/s).
        w : float
            Angular velocity from the encoders (rad/s).
        dt : float
            Interval (s).
        """
        F = self.form_F(v, dt)
        noise = self.form_wheel_encoder_process_noise_matrix(dt) + self.form_Q(dt)
        self.P = F @ self.P @ F.T + noise
        self.state = self.state + self.form_G(dt) @ np.array([v, w], dtype=float)
        self.state[2] = wrap_angle(self.state[2])

    def _correct(self, H: np.ndarray, innovation: np.ndarray, R: np.ndarray) -> None:
        """Kalman gain, state and Joseph-form covariance update for a linearised measurement."""
        S = H @ self.P @ H.T + R
        K = self.P @ H.T @ np.linalg.inv(S)
        self.state = self.state + K @ innovation
        self.state[2] = wrap_angle(self.state[2])
        A = np.eye(3) - K @ H
        self.P = A @ self.P @ A.T + K @ R @ K.T

    def update_gps(self, gps_measurement: np.ndarray, R_gps: np.ndarray) -> None:
        """Correct with a measured position ``[x, y]`` (m) of covariance ``R_gps`` (2 x 2, m^2)."""
        z = np.asarray(gps_measurement, dtype=float).reshape(2)
        H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        self._correct(H, z - H @ self.state, np.asarray(R_gps, dtype=float).reshape(2, 2))

    def update_orientation(self, orientation: float, R_orientation: float) -> None:
        """Correct with a measured heading (rad) of variance ``R_orientation`` (rad^2)."""
        H = np.array([[0.0, 0.0, 1.0]])
        innovation = np.atleast_1d(wrap_angle(float(orientation) - self.state[2]))
        self._correct(H, innovation, _variance("R_orientation", R_orientation))

    def update_gyro(self, yaw_rate: float, dt: float, R_gyro) -> None:
        """Correct with the gyro's yaw rate (rad/s) held over ``dt`` (s) since the last gyro update.

        The gyro's turn ``yaw_rate * dt`` is compared with the estimate's turn
        since the previous call (``state[2] - previous_theta``), and the
        difference corrects the heading; ``R_gyro`` is the variance of that turn
        (rad^2; a float or a 1 x 1 array).
        """
        H = np.array([[0.0, 0.0, 1.0]])
        predicted_turn = wrap_angle(self.state[2] - self.previous_theta)
        innovation = np.atleast_1d(wrap_angle(float(yaw_rate) * float(dt) - predicted_turn))
        self._correct(H, innovation, _variance("R_gyro", R_gyro))
        self.previous_theta = float(self.state[2])

    def update_range(self, beacon_position: np.ndarray, range_measurement: float, R_range: float) -> None:
        """Correct with the measured distance (m) to a beacon at ``beacon_position`` ``(bx, by)`` (m).

        ``R_range`` is the variance (m^2), a float or any one-element array.
        """
        bx, by = np.asarray(beacon_position, dtype=float).reshape(-1)[:2]
        dx, dy = bx - self.state[0], by - self.state[1]
        rho = max(float(np.hypot(dx, dy)), 1e-6)
        H = np.array([[-dx / rho, -dy / rho, 0.0]])
        self._correct(H, np.array([float(range_measurement) - rho]), _variance("R_range", R_range))

    def update_bearing(self, beacon_position: np.ndarray, bearing_measurement: float, R_bearing: float) -> None:
        """Correct with the measured bearing (rad, in the robot's frame) of a beacon at ``(bx, by)`` (m).

        The bearing is ``atan2(by - y, bx - x) - theta``; ``R_bearing`` its variance (rad^2).
        """
        bx, by = np.asarray(beacon_position, dtype=float).reshape(-1)[:2]
        dx, dy = bx - self.state[0], by - self.state[1]
        q = max(dx * dx + dy * dy, 1e-12)
        predicted = np.arctan2(dy, dx) - self.state[2]
        H = np.array([[dy / q, -dx / q, -1.0]])
        innovation = np.atleast_1d(wrap_angle(float(bearing_measurement) - predicted))
        self._correct(H, innovation, _variance("R_bearing", R_bearing))
