"""Position and pose controllers of the Robotarium V2 API, vectorised over robots.

Layout: poses ``3 x N`` ``[x; y; theta]`` (m, rad), positions ``2 x N`` (m),
SI velocities ``2 x N`` (m/s), unicycle velocities ``2 x N`` ``[v; omega]``
(m/s, rad/s). Each ``create_*`` returns a function that gives, for the same
arguments, what the official V2 function gives (to rounding, branch by
branch); none loops over robots.

V1 names kept for old scripts (warn once): ``create_clf_unicycle_position_controller``,
``create_clf_unicycle_pose_controller``, ``create_hybrid_unicycle_pose_controller``.
"""

from __future__ import annotations

import numpy as np
from rps._checks import check_factory_number, check_real_number
from rps.utilities._controller_kernels import (
    clamp_columns,
    make_clf_pose,
    make_hybrid,
    park,
    states_and_goals,
)
from rps.utilities.transformations import (
    create_si_to_uni_dynamics,
    create_si_to_uni_dynamics_with_backwards_motion,
    create_si_to_uni_mapping,
    create_uni_to_si_mapping,
)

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
    # The official module star-imports the transformations, so ``from ...controllers import *`` gives them too.
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_to_si_mapping",
]


def create_si_position_controller(x_velocity_gain=0.8, y_velocity_gain=0.8, velocity_magnitude_limit=0.15):
    """Proportional position controller for single integrators, norm-clamped.

    ``dxi = diag(kx, ky) (poses - states)``; a column whose norm exceeds
    ``velocity_magnitude_limit`` is scaled to that norm.

    Parameters
    ----------
    x_velocity_gain, y_velocity_gain : int or float
        Proportional gains (1/s), > 0.
    velocity_magnitude_limit : int or float
        Largest speed (m/s), >= 0.

    Returns
    -------
    callable
        ``f(states 2xN, poses 2xN) -> dxi 2xN`` (m/s).
    """
    kx = check_factory_number("x_velocity_gain", x_velocity_gain, strict=True)
    ky = check_factory_number("y_velocity_gain", y_velocity_gain, strict=True)
    limit = check_factory_number("velocity_magnitude_limit", velocity_magnitude_limit, strict=False)
    gains = np.diag([kx, ky])

    def si_position_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        states, poses = states_and_goals(states, (2,), poses, (2,))
        return clamp_columns(gains @ (poses - states), limit)

    return si_position_controller


def create_uni_position_controller(
    x_velocity_gain=0.8, y_velocity_gain=0.8, velocity_magnitude_limit=0.15, projection_distance=0.03
):
    """Unicycle position controller: the SI controller applied to the point ``projection_distance`` ahead.

    Parameters
    ----------
    x_velocity_gain, y_velocity_gain : int or float
        Proportional gains (1/s), > 0.
    velocity_magnitude_limit : int or float
        Largest speed of the projected point (m/s), >= 0.
    projection_distance : int or float
        Distance of the controlled point ahead of the pose (m), > 0.

    Returns
    -------
    callable
        ``f(states 3xN, poses 2xN) -> dxu 2xN``: drives the projected point to ``poses``.
    """
    si_ctrl = create_si_position_controller(x_velocity_gain, y_velocity_gain, velocity_magnitude_limit)
    si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping(projection_distance=projection_distance)

    def uni_position_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        states, poses = states_and_goals(states, (3,), poses, (2,))
        return si_to_uni_dyn(si_ctrl(uni_to_si_states(states), poses), states)

    return uni_position_controller


#: Below this |alpha| (rad) the CLF takes sin(alpha)/alpha as 1 (the official's threshold).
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
    ``alpha = wrap(theta - (heading - goal heading))``::

        v     = gamma e cos(alpha)
        omega = k alpha + gamma cos(alpha) (sin(alpha) / alpha) (alpha + h theta)

    (``sin(alpha)/alpha`` taken as 1 when ``|alpha| < 1e-6``); then each robot's
    ``v`` and ``omega`` are scaled together so that neither wheel turns faster
    than ``wheel_velocity_limit``.

    Parameters
    ----------
    approach_angle_gain, desired_angle_gain, rotation_error_gain : float
        ``gamma``, ``k``, ``h``.
    wheel_velocity_limit : float
        Largest wheel speed (rad/s).
    wheel_radius : float
        Wheel radius (m), non-zero.
    base_length : float
        Distance between the wheels (m), non-zero.

    Returns
    -------
    callable
        ``f(states 3xN, poses 3xN) -> dxu 2xN``.
    """
    check_real_number("wheel_velocity_limit", wheel_velocity_limit)
    return make_clf_pose(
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

    A robot is at its pose when strictly within ``position_error`` (m) and
    ``rotation_error`` (rad) of it. Returns ``f(states 3xN, poses 3xN) -> dxu 2xN``.
    """
    check_real_number("wheel_velocity_limit", wheel_velocity_limit)
    pe = check_real_number("position_error", position_error)
    re = check_real_number("rotation_error", rotation_error)
    return make_clf_pose(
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


#: Turn rate per rad of heading error in the hybrid controller's rotate phase (1/s; the official's 2).
def create_pose_controller_hybrid(
    linear_velocity_gain=0.8,
    angular_velocity_limit=np.pi,
    velocity_magnitude_limit=0.15,
    position_error=0.03,
    position_epsilon=0.01,
    rotation_error=0.05,
):
    """Hybrid pose controller: drive to the position, then turn in place to the heading.

    Per robot, with distance ``d`` to the goal and wrapped heading error ``e``:

    - approach (its flag set and ``d > position_error - position_epsilon``):
      the goal offset, clamped to norm ``velocity_magnitude_limit``, through
      :func:`~rps.utilities.transformations.create_si_to_uni_dynamics`;
    - else rotate (``|e| > rotation_error``): ``[0; 2 e]`` (not clipped), and
      the flag becomes ``d > position_error``;
    - else zero.

    The flags start all set and persist between calls; they start afresh
    whenever N differs from the previous call's. A caller's
    ``in_approach_state`` is used (and updated in place) instead.

    Parameters
    ----------
    linear_velocity_gain : int or float
        Gain of the SI -> unicycle map, > 0.
    angular_velocity_limit : int or float
        Angular gain of the SI -> unicycle map (rad/s), >= 0.
    velocity_magnitude_limit : float
        Largest SI speed while approaching (m/s).
    position_error : float
        Distance at which a robot counts as arrived (m).
    position_epsilon : float
        Hysteresis band (m).
    rotation_error : float
        Heading tolerance (rad).

    Returns
    -------
    callable
        ``f(states 3xN, poses 3xN, in_approach_state=None)``: returns ``dxu``
        ``2 x N``, or ``(dxu, in_approach_state)`` (the same object, updated)
        when ``in_approach_state`` is given.
    """
    return make_hybrid(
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

    Same parameters (other defaults); a robot strictly within ``position_error``
    and ``rotation_error`` of its pose gets ``[0; 0]``. Returns
    ``f(states 3xN, poses 3xN) -> dxu 2xN``.
    """
    ctrl = make_hybrid(
        linear_velocity_gain,
        angular_velocity_limit,
        velocity_magnitude_limit,
        position_error,
        position_epsilon,
        rotation_error,
        parking=False,
    )
    pe = check_real_number("position_error", position_error)
    re = check_real_number("rotation_error", rotation_error)

    def pose_hybrid_parking_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxu = ctrl(states, poses)
        states, poses = states_and_goals(states, (3,), poses, (3,))
        park(dxu, states, poses, pe, re)
        return dxu

    return pose_hybrid_parking_controller


from rps.compat import (  # noqa: E402  (V1 names, importable from here as in V1)
    create_clf_unicycle_pose_controller,
    create_clf_unicycle_position_controller,
    create_hybrid_unicycle_pose_controller,
)
