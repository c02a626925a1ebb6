"""The kernels behind :mod:`rps.utilities.controllers`' factories (and their V1 forms in :mod:`rps.compat`).

Private module: the official API is the ``create_*`` factories; these are
the shared argument reading and the CLF and hybrid pose controllers both
the V2 factories and the V1 names are built from.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rps._checks import check_matrix, check_real_number, describe, wrap_angle
from rps.errors import ArgumentError
from rps.utilities.transformations import (
    create_si_to_uni_dynamics,
)

__all__ = ["states_and_goals", "clamp_columns", "make_clf_pose", "park", "approach_array", "make_hybrid",
           "SINC_ALPHA_MIN", "ROTATION_GAIN"]


def states_and_goals(states, state_rows: tuple, goals, goal_rows: tuple, goal_name: str = "poses"):
    """Check ``states`` (rows in ``state_rows``) and ``goals`` (rows in ``goal_rows``) with equal N.

    Both become float64 2-D arrays (bool, int and float dtypes are taken, as
    the official's arithmetic takes them).
    """
    checked = []
    for name, value, rows in (("states", states, state_rows), (goal_name, goals, goal_rows)):
        if not isinstance(value, np.ndarray) or value.ndim != 2 or value.shape[0] not in rows:
            text = " or ".join(str(r) for r in rows)
            raise ArgumentError(f"{name}: expected an ndarray of shape ({text}, N), got {describe(value)}")
        checked.append(check_matrix(name, value, value.shape[0]))
    states, goals = checked
    if goals.shape[1] != states.shape[1]:
        raise ArgumentError(
            f"{goal_name}: expected {states.shape[1]} columns (one per robot of states), got shape {goals.shape}"
        )
    return states, goals


def clamp_columns(v: np.ndarray, limit: float) -> np.ndarray:
    """Scale (in place) the columns of ``v`` whose norm exceeds ``limit`` to norm ``limit``."""
    norms = np.linalg.norm(v, axis=0)
    over = norms > limit
    if over.any():
        v[:, over] = limit * v[:, over] / norms[over]
    return v


SINC_ALPHA_MIN = 1e-6


def make_clf_pose(
    approach_angle_gain,
    desired_angle_gain,
    rotation_error_gain,
    wheel_velocity_limit: Any,
    wheel_radius,
    base_length,
    parking: bool = False,
    position_error: float = 0.0,
    rotation_error: float = 0.0,
):
    """Build the CLF pose controller (shared by the V2 and V1 names and the parking variant).

    ``wheel_velocity_limit`` None (V1) applies no wheel limit.
    """
    gamma = check_real_number("approach_angle_gain", approach_angle_gain)
    k = check_real_number("desired_angle_gain", desired_angle_gain)
    h = check_real_number("rotation_error_gain", rotation_error_gain)
    limit = None if wheel_velocity_limit is None else check_real_number("wheel_velocity_limit", wheel_velocity_limit)
    r = check_real_number("wheel_radius", wheel_radius)
    L = check_real_number("base_length", base_length)
    if r == 0 or L == 0 or not np.isfinite(r) or not np.isfinite(L):
        name, value = ("wheel_radius", r) if r == 0 or not np.isfinite(r) else ("base_length", L)
        raise ArgumentError(f"{name}: expected a finite non-zero length (m), got {value}")
    # Wheel speeds of [v; omega] (the inverse of the differential-drive map).
    wheels_of = np.linalg.inv(np.array([[r / 2, r / 2], [-r / L, r / L]]))

    def pose_clf_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        states, poses = states_and_goals(states, (3,), poses, (3,))
        dx, dy = poses[0] - states[0], poses[1] - states[1]
        # Position error in the goal's frame: R(-goal heading) (goal - robot).
        c, s = np.cos(-poses[2]), np.sin(-poses[2])
        # Summed from +0.0 as the official's matrix product is (signed zeros decide atan2 at the goal).
        ex, ey = (0.0 + c * dx) - s * dy, (0.0 + s * dx) + c * dy
        e = np.hypot(ex, ey)
        theta = np.arctan2(ey, ex)
        alpha = wrap_angle(theta - (states[2] - poses[2]))
        ca, sa = np.cos(alpha), np.sin(alpha)
        small = np.abs(alpha) < SINC_ALPHA_MIN
        sinc = np.divide(sa, alpha, out=np.ones_like(alpha), where=~small)
        dxu = np.empty((2, states.shape[1]))
        dxu[0] = gamma * e * ca
        dxu[1] = k * alpha + gamma * (ca * sinc) * (alpha + h * theta)
        if limit is not None:
            # Each robot's v and omega shrink together until its faster wheel is at the limit.
            fastest = np.abs(wheels_of @ dxu).max(axis=0, initial=0.0)
            over = fastest > limit
            dxu[:, over] = dxu[:, over] * (limit / fastest[over])
        if parking:
            park(dxu, states, poses, position_error, rotation_error)
        return dxu

    return pose_clf_controller


def park(dxu: np.ndarray, states: np.ndarray, poses: np.ndarray, position_error: float, rotation_error: float) -> None:
    """Zero (in place) the commands of robots strictly within both tolerances of their poses."""
    near = np.linalg.norm(states[:2] - poses[:2], axis=0) < position_error
    aligned = np.abs(wrap_angle(states[2] - poses[2])) < rotation_error
    dxu[:, near & aligned] = 0.0


ROTATION_GAIN = 2.0


def approach_array(value: Any, n: int) -> Any:
    """Check a caller's approach state: an ndarray or list of at least ``n`` flags (it is updated in place)."""
    if isinstance(value, np.ndarray) and value.ndim == 1 and value.shape[0] >= n and value.dtype.kind in "biuf":
        return value
    if isinstance(value, list) and len(value) >= n:
        return value
    raise ArgumentError(
        f"in_approach_state: expected a 1-D ndarray or list of at least {n} flags (one per robot), "
        f"got {describe(value)}"
    )


def make_hybrid(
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

    ``rotation_gain`` is the in-place turn gain (1/s); None means the
    official V2's 2 (the V1 name passes its ``angular_velocity_gain``).
    """
    si_to_uni = create_si_to_uni_dynamics(
        linear_velocity_gain=linear_velocity_gain, angular_velocity_limit=angular_velocity_limit
    )
    v_lim = check_real_number("velocity_magnitude_limit", velocity_magnitude_limit)
    pe = check_real_number("position_error", position_error)
    eps = check_real_number("position_epsilon", position_epsilon)
    re = check_real_number("rotation_error", rotation_error)
    k_rot = ROTATION_GAIN if rotation_gain is None else check_real_number("angular_velocity_gain", rotation_gain)
    # The approach flags kept between calls (float 1/0 as the official); fresh ones when N changes.
    memory = {"approach": np.ones(0)}

    def pose_hybrid_controller(
        states: np.ndarray, poses: np.ndarray, in_approach_state: Any = None
    ) -> np.ndarray | tuple[np.ndarray, Any]:
        states = check_matrix("states", states, 3)
        n = states.shape[1]
        # The official reads the first N columns and three rows of poses and ignores the rest.
        poses = check_matrix("poses", poses, min_rows=3)
        if poses.shape[1] < n:
            raise ArgumentError(
                f"poses: expected at least {n} columns (one per robot of states), got shape {poses.shape}"
            )
        poses = poses[:3, :n]
        given = in_approach_state is not None
        if given:
            approach = approach_array(in_approach_state, n)
        else:
            if memory["approach"].shape[0] != n:
                memory["approach"] = np.ones(n)
            approach = memory["approach"]
        flags = np.array([bool(a) for a in approach[:n]], dtype=bool) if isinstance(approach, list) else (
            approach[:n].astype(bool)
        )
        err = poses[:2] - states[:2]
        dist = np.linalg.norm(err, axis=0)
        heading = wrap_angle(poses[2] - states[2])
        driving = flags & (dist > pe - eps)
        turning = ~driving & (np.abs(heading) > re)
        dxu = np.zeros((2, n))
        if driving.any():
            step = err[:, driving]
            far = dist[driving] > v_lim
            step[:, far] = v_lim * step[:, far] / dist[driving][far]
            dxu[:, driving] = si_to_uni(step, states[:, driving])
        if turning.any():
            dxu[1, turning] = k_rot * heading[turning]
            # A robot that starts turning approaches again (next call) only if it is beyond position_error.
            again = dist > pe
            if isinstance(approach, list):
                for i in np.flatnonzero(turning):
                    approach[i] = 1 if again[i] else 0
            else:
                approach[np.flatnonzero(turning)] = again[turning]
        if parking:
            park(dxu, states, poses, pe, re)
        if given:
            return dxu, approach
        return dxu

    return pose_hybrid_controller
