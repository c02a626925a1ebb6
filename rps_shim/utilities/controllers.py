"""Position and pose controllers of the Robotarium V2 API, vectorised over robots.

Layout: poses ``3 x N`` ``[x; y; theta]`` (m, rad), positions ``2 x N`` (m),
SI velocities ``2 x N`` (m/s), unicycle velocities ``2 x N`` ``[v; omega]``
(m/s, rad/s). Each ``create_*`` returns a function; none loops over robots.

V1 names kept for old scripts (warn once): ``create_clf_unicycle_position_controller``,
``create_clf_unicycle_pose_controller``, ``create_hybrid_unicycle_pose_controller``.
"""

from __future__ import annotations

import numpy as np
from rps._checks import check_array, check_real, describe
from rps.errors import ArgumentError
from rps.utilities.transformations import create_si_to_uni_dynamics, create_si_to_uni_mapping

__all__ = [
    "create_si_position_controller",
    "create_uni_position_controller",
    "create_pose_controller_clf",
    "create_pose_controller_hybrid",
    "create_pose_parking_controller_clf",
    "create_pose_parking_controller_hybrid",
    # V1 (legacy) names, re-exported from rps.compat
    "create_clf_unicycle_position_controller",
    "create_clf_unicycle_pose_controller",
    "create_hybrid_unicycle_pose_controller",
]


def _states_and_goals(states, state_rows: tuple, goals, goal_rows: tuple, goal_name: str = "poses"):
    """Check ``states`` (rows in ``state_rows``) and ``goals`` (rows in ``goal_rows``) with equal N."""
    for name, value, rows in (("states", states, state_rows), (goal_name, goals, goal_rows)):
        if not isinstance(value, np.ndarray) or value.ndim != 2 or value.shape[0] not in rows:
            text = " or ".join(str(r) for r in rows)
            raise ArgumentError(f"{name}: expected an ndarray of shape ({text}, N), got {describe(value)}")
    states = check_array("states", states, (states.shape[0], None))
    goals = check_array(goal_name, goals, (goals.shape[0], None))
    if goals.shape[1] != states.shape[1]:
        raise ArgumentError(
            f"{goal_name}: expected {states.shape[1]} columns (one per robot of states), got shape {goals.shape}"
        )
    return states, goals


def _clamp_norm(v: np.ndarray, limit: float) -> np.ndarray:
    """Scale the columns of ``v`` whose norm exceeds ``limit`` down to ``limit``."""
    norms = np.hypot(v[0], v[1])
    scale = np.where(norms > limit, limit / np.where(norms > 0, norms, 1.0), 1.0)
    return v * scale


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(angle), np.cos(angle))


def create_si_position_controller(x_velocity_gain=0.8, y_velocity_gain=0.8, velocity_magnitude_limit=0.15):
    """Proportional position controller for single integrators, norm-clamped.

    ``dxi = diag(kx, ky) (poses - states)``, scaled so that ``||dxi_i|| <= velocity_magnitude_limit``.

    Parameters
    ----------
    x_velocity_gain, y_velocity_gain : float
        Proportional gains (1/s), >= 0.
    velocity_magnitude_limit : float
        Largest speed (m/s), > 0.

    Returns
    -------
    callable
        ``f(states 2xN, poses 2xN) -> dxi 2xN`` (m/s). ``states`` may also be
        ``3 x N`` poses (their first two rows are used).
    """
    kx = check_real("x_velocity_gain", x_velocity_gain, 0.0)
    ky = check_real("y_velocity_gain", y_velocity_gain, 0.0)
    limit = check_real("velocity_magnitude_limit", velocity_magnitude_limit, 0.0, strict_low=True)
    gains = np.array([[kx], [ky]])

    def si_position_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        states, poses = _states_and_goals(states, (2, 3), poses, (2, 3))
        return _clamp_norm(gains * (poses[:2] - states[:2]), limit)

    return si_position_controller


def create_uni_position_controller(
    x_velocity_gain=0.8, y_velocity_gain=0.8, velocity_magnitude_limit=0.15, projection_distance=0.03
):
    """Unicycle position controller: the SI controller applied to the point ``projection_distance`` ahead.

    Parameters
    ----------
    x_velocity_gain, y_velocity_gain : float
        Proportional gains (1/s), >= 0.
    velocity_magnitude_limit : float
        Largest speed of the projected point (m/s), > 0.
    projection_distance : float
        Distance of the controlled point ahead of the pose (m), > 0.

    Returns
    -------
    callable
        ``f(states 3xN, poses 2xN) -> dxu 2xN``: drives the projected point to ``poses``.
    """
    si_ctrl = create_si_position_controller(x_velocity_gain, y_velocity_gain, velocity_magnitude_limit)
    si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping(projection_distance=projection_distance)

    def uni_position_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        states, poses = _states_and_goals(states, (3,), poses, (2, 3))
        return si_to_uni_dyn(si_ctrl(uni_to_si_states(states), poses[:2]), states)

    return uni_position_controller


def _make_clf_pose(
    approach_angle_gain,
    desired_angle_gain,
    rotation_error_gain,
    wheel_velocity_limit: float | None,
    wheel_radius,
    base_length,
    parking: bool = False,
    position_error: float = 0.0,
    rotation_error: float = 0.0,
):
    """Build the CLF pose controller (shared by the V2 and V1 names and the parking variant)."""
    k1 = check_real("approach_angle_gain", approach_angle_gain, 0.0)
    k2 = check_real("desired_angle_gain", desired_angle_gain, 0.0)
    k3 = check_real("rotation_error_gain", rotation_error_gain, 0.0)
    limit = None if wheel_velocity_limit is None else check_real(
        "wheel_velocity_limit", wheel_velocity_limit, 0.0, strict_low=True
    )
    r = check_real("wheel_radius", wheel_radius, 0.0, strict_low=True)
    L = check_real("base_length", base_length, 0.0, strict_low=True)

    def pose_clf_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        states, poses = _states_and_goals(states, (3,), poses, (3,))
        dx = poses[0] - states[0]
        dy = poses[1] - states[1]
        # Goal-frame polar coordinates: e distance, theta bearing of the robot-to-goal line.
        c, s = np.cos(poses[2]), np.sin(poses[2])
        tx, ty = c * dx + s * dy, -s * dx + c * dy
        e = np.hypot(tx, ty)
        theta = np.arctan2(ty, tx)
        alpha = _wrap(theta - (states[2] - poses[2]))
        ca = np.cos(alpha)
        # sin(a) cos(a) / a without the 0/0 at a = 0 (np.sinc(x) = sin(pi x) / (pi x)).
        sa_over_a = np.sinc(alpha / np.pi)
        v = k1 * e * ca
        w = k2 * alpha + k3 * sa_over_a * ca * (alpha + k1 * theta)
        dxu = np.vstack((v, w))
        if limit is not None:
            # Scale v and omega together (keeps the path's curvature) so no wheel exceeds the limit.
            wheels = np.abs(np.vstack((2 * v - L * w, 2 * v + L * w)) / (2 * r)).max(axis=0)
            dxu = dxu * np.where(wheels > limit, limit / np.where(wheels > 0, wheels, 1.0), 1.0)
        if parking:
            heading = np.abs(_wrap(poses[2] - states[2]))
            done = (np.hypot(dx, dy) <= position_error) & (heading <= rotation_error)
            dxu[:, done] = 0.0
        return dxu

    return pose_clf_controller


def create_pose_controller_clf(
    approach_angle_gain=1,
    desired_angle_gain=2.7,
    rotation_error_gain=1,
    wheel_velocity_limit=10.0,
    wheel_radius=0.016,
    base_length=0.105,
):
    """Control-Lyapunov-function pose controller (smooth approach to position and heading).

    With the goal-frame distance ``e``, line-of-sight angle ``theta`` and
    ``alpha = theta - (heading - goal heading)``::

        v     = k1 e cos(alpha)
        omega = k2 alpha + k3 (sin(alpha) cos(alpha) / alpha) (alpha + k1 theta)

    then ``v`` and ``omega`` are scaled together so that no wheel turns faster
    than ``wheel_velocity_limit``.

    Parameters
    ----------
    approach_angle_gain, desired_angle_gain, rotation_error_gain : float
        ``k1``, ``k2``, ``k3`` (>= 0).
    wheel_velocity_limit : float
        Largest wheel speed (rad/s), > 0.
    wheel_radius : float
        Wheel radius (m), > 0.
    base_length : float
        Distance between the wheels (m), > 0.

    Returns
    -------
    callable
        ``f(states 3xN, poses 3xN) -> dxu 2xN``.
    """
    return _make_clf_pose(
        approach_angle_gain, desired_angle_gain, rotation_error_gain, wheel_velocity_limit, wheel_radius, base_length
    )


def create_pose_parking_controller_clf(
    approach_angle_gain=1,
    desired_angle_gain=2.7,
    rotation_error_gain=1,
    wheel_velocity_limit=10.0,
    wheel_radius=0.016,
    base_length=0.105,
    position_error=0.05,
    rotation_error=0.2,
):
    """:func:`create_pose_controller_clf` that commands zero to robots already at their pose.

    A robot is at its pose when within ``position_error`` (m) and
    ``rotation_error`` (rad) of it. Returns ``f(states 3xN, poses 3xN) -> dxu 2xN``.
    """
    pe = check_real("position_error", position_error, 0.0)
    re = check_real("rotation_error", rotation_error, 0.0)
    return _make_clf_pose(
        approach_angle_gain,
        desired_angle_gain,
        rotation_error_gain,
        wheel_velocity_limit,
        wheel_radius,
        base_length,
        parking=True,
        position_error=pe,
        rotation_error=re,
    )


def _make_hybrid(
    linear_velocity_gain,
    angular_velocity_limit,
    velocity_magnitude_limit,
    position_error,
    position_epsilon,
    rotation_error,
    *,
    parking: bool,
    rotation_gain: float | None = None,
):
    """Build the hybrid (approach, then rotate) pose controller.

    ``rotation_gain`` is the in-place turn gain (1/s); None means
    ``angular_velocity_limit / (pi/2)``, the gain of the SI -> unicycle map.
    """
    gain = check_real("linear_velocity_gain", linear_velocity_gain, 0.0, strict_low=True)
    w_lim = check_real("angular_velocity_limit", angular_velocity_limit, 0.0, strict_low=True)
    v_lim = check_real("velocity_magnitude_limit", velocity_magnitude_limit, 0.0, strict_low=True)
    pe = check_real("position_error", position_error, 0.0, strict_low=True)
    eps = check_real("position_epsilon", position_epsilon, 0.0)
    if eps >= pe:
        raise ArgumentError(f"position_epsilon: expected a value below position_error={pe}, got {eps}")
    re = check_real("rotation_error", rotation_error, 0.0)
    k_rot = w_lim / (np.pi / 2) if rotation_gain is None else check_real("angular_velocity_gain", rotation_gain, 0.0)
    si_to_uni = create_si_to_uni_dynamics(linear_velocity_gain=gain, angular_velocity_limit=w_lim)
    memory: dict[str, np.ndarray] = {}

    def pose_hybrid_controller(
        states: np.ndarray, poses: np.ndarray, in_approach_state: np.ndarray | None = None
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        states, poses = _states_and_goals(states, (3,), poses, (3,))
        n = states.shape[1]
        given = in_approach_state is not None
        if given:
            approach = np.asarray(in_approach_state)
            if approach.dtype.kind not in "biu" or approach.size != n:
                raise ArgumentError(
                    f"in_approach_state: expected {n} booleans (one per robot), got {describe(in_approach_state)}"
                )
            approach = approach.reshape(n).astype(bool)
        else:
            stored = memory.get("approach")
            approach = stored if stored is not None and stored.size == n else np.ones(n, dtype=bool)
        err = poses[:2] - states[:2]
        dist = np.hypot(err[0], err[1])
        heading = _wrap(poses[2] - states[2])
        # Hysteresis: approach until within position_error - epsilon, approach again beyond position_error.
        driving = approach & (dist > pe - eps)
        dxu = np.zeros((2, n))
        if driving.any():
            dxi = _clamp_norm(err[:, driving], v_lim)
            dxu[:, driving] = si_to_uni(dxi, states[:, driving])
        rest = ~driving
        new_approach = driving | (rest & (dist > pe))
        turning = rest & (np.abs(heading) > re)
        dxu[1, turning] = np.clip(k_rot * heading[turning], -w_lim, w_lim)
        if parking:
            # At the pose (even if still inside the hysteresis band): hold still.
            parked = (dist <= pe) & (np.abs(heading) <= re)
            dxu[:, parked] = 0.0
            new_approach &= ~parked
        memory["approach"] = new_approach
        if given:
            return dxu, new_approach.copy()
        return dxu

    return pose_hybrid_controller


def create_pose_controller_hybrid(
    linear_velocity_gain=0.8,
    angular_velocity_limit=np.pi,
    velocity_magnitude_limit=0.15,
    position_error=0.03,
    position_epsilon=0.01,
    rotation_error=0.05,
):
    """Hybrid pose controller: drive to the position, then turn in place to the heading.

    A robot drives (norm-clamped proportional SI law through
    :func:`~rps.utilities.transformations.create_si_to_uni_dynamics`) until it
    is within ``position_error - position_epsilon`` of its goal, then turns in
    place at ``omega = clip(angular_velocity_limit * e / (pi/2))`` until its
    heading error ``e`` is within ``rotation_error``; it drives again if it
    drifts beyond ``position_error`` (hysteresis). The approach state is kept
    between calls.

    Parameters
    ----------
    linear_velocity_gain : float
        Gain of the SI -> unicycle map, > 0.
    angular_velocity_limit : float
        Largest turn rate (rad/s), > 0.
    velocity_magnitude_limit : float
        Largest SI speed while approaching (m/s), > 0.
    position_error : float
        Distance at which a robot counts as arrived (m), > 0.
    position_epsilon : float
        Hysteresis band (m), ``0 <= position_epsilon < position_error``.
    rotation_error : float
        Heading tolerance (rad), >= 0.

    Returns
    -------
    callable
        ``f(states 3xN, poses 3xN, in_approach_state=None)``: returns ``dxu``
        ``2 x N``, or ``(dxu, approach_state)`` (bool ``(N,)``) when
        ``in_approach_state`` is given (it then replaces the stored state).
    """
    return _make_hybrid(
        linear_velocity_gain,
        angular_velocity_limit,
        velocity_magnitude_limit,
        position_error,
        position_epsilon,
        rotation_error,
        parking=False,
    )


def create_pose_parking_controller_hybrid(
    linear_velocity_gain=0.8,
    angular_velocity_limit=np.pi,
    velocity_magnitude_limit=0.15,
    position_error=0.05,
    position_epsilon=0.01,
    rotation_error=0.2,
):
    """:func:`create_pose_controller_hybrid` that commands zero to robots already at their pose.

    Same parameters and return as :func:`create_pose_controller_hybrid`.
    """
    return _make_hybrid(
        linear_velocity_gain,
        angular_velocity_limit,
        velocity_magnitude_limit,
        position_error,
        position_epsilon,
        rotation_error,
        parking=True,
    )


from rps.compat import (  # noqa: E402  (V1 names, importable from here as in V1)
    create_clf_unicycle_pose_controller,
    create_clf_unicycle_position_controller,
    create_hybrid_unicycle_pose_controller,
)
