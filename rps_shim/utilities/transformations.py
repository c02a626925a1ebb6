"""Maps between single-integrator (SI) and unicycle velocities and states (Robotarium V2 API).

Arrays use the Robotarium layout: poses ``3 x N`` ``[x; y; theta]`` (m, rad),
SI positions/velocities ``2 x N`` (m, m/s), unicycle velocities ``2 x N``
``[v; omega]`` (m/s, rad/s). Every factory returns a vectorised function
(no loop over robots); returned arrays are new (inputs are never modified,
unlike the official ``si_to_uni_states``, which wrote into its argument).

V1 name kept for old scripts (warns once): ``create_uni_to_si_dynamics``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from rps._checks import check_array, check_real, describe
from rps.errors import ArgumentError

__all__ = [
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_to_si_mapping",
    # V1 (legacy) name, re-exported from rps.compat
    "create_uni_to_si_dynamics",
]

ArrayFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _pair(dx_name: str, dx: np.ndarray, st_name: str, states: np.ndarray, st_rows: tuple) -> tuple:
    dx = check_array(dx_name, dx, (2, None))
    if not isinstance(states, np.ndarray) or states.ndim != 2 or states.shape[0] not in st_rows:
        rows = " or ".join(str(r) for r in st_rows)
        raise ArgumentError(f"{st_name}: expected an ndarray of shape ({rows}, N), got {describe(states)}")
    states = check_array(st_name, states, (states.shape[0], None))
    if states.shape[1] != dx.shape[1]:
        raise ArgumentError(
            f"{st_name}: expected {dx.shape[1]} columns (one per column of {dx_name}), got shape {states.shape}"
        )
    return dx, states


class _Projected:
    """Unchecked kernels of the projection maps at one set of headings (computed once).

    Planar vectors are complex numbers here: the heading is ``z = cos theta +
    i sin theta``, so ``R(theta) a`` is ``a z`` and ``R(-theta) a`` is
    ``a conj(z)`` (the same products and sums as the 2 x 2 rotations, in the
    same order, so the same bits). A complex array of length N viewed as
    float64 is the robot-major ``(N, 2)`` layout the barrier QP works in: the
    unicycle certificates check once, then map both ways with no transposed
    copies. The public factories below check their arguments and use the 2 x N
    forms.
    """

    __slots__ = ("states", "d", "z")

    def __init__(self, states: np.ndarray, d: float) -> None:
        self.states, self.d = states, d
        self.z = np.exp(1j * states[2])  # exp(0 + i theta) = cos theta + i sin theta

    # ------------------------------------------- complex (robot-major) forms
    def offset_c(self) -> np.ndarray:
        """``d e^{i theta}``: from each pose to its SI point."""
        return self.d * self.z

    def si_points_c(self) -> np.ndarray:
        """The SI points ``(x + i y) + d e^{i theta}``."""
        xy = 1j * self.states[1]
        xy += self.states[0]
        xy += self.offset_c()
        return xy

    def to_si_c(self, dxu: np.ndarray) -> np.ndarray:
        """``[v; omega]`` (2 x N) to the SI velocities of the points, ``(v + i d omega) e^{i theta}``."""
        u = 1j * (self.d * dxu[1])
        u += dxu[0]
        u *= self.z
        return u

    def to_uni_c(self, u: np.ndarray) -> np.ndarray:
        """SI velocities (complex, length N) to ``[v; omega]`` (2 x N): ``u e^{-i theta} = v + i d omega``."""
        q = u * self.z.conjugate()
        return _rows(q.real, q.imag / self.d)

    # ------------------------------------------------------------ 2 x N forms
    def offset(self) -> np.ndarray:
        """``d [cos theta; sin theta]``, 2 x N: from each pose to its SI point."""
        return _planar_rows(self.offset_c())

    def si_points(self) -> np.ndarray:
        """``[x; y] + d [cos theta; sin theta]``, 2 x N."""
        return _planar_rows(self.si_points_c())

    def to_uni(self, dxi: np.ndarray) -> np.ndarray:
        """SI velocities of the points (2 x N) to ``[v; omega]``."""
        u = np.empty(self.z.shape[0], dtype=np.complex128)
        u.real = dxi[0]
        u.imag = dxi[1]
        return self.to_uni_c(u)

    def to_si(self, dxu: np.ndarray) -> np.ndarray:
        """``[v; omega]`` (2 x N) to the SI velocities of the points."""
        return _planar_rows(self.to_si_c(dxu))


def _rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stack two length-N rows into a new 2 x N array (``vstack`` without its Python overhead)."""
    out = np.empty((2, a.shape[0]))
    out[0] = a
    out[1] = b
    return out


def _planar_rows(v: np.ndarray) -> np.ndarray:
    """Complex planar vectors (length N) as a new 2 x N array ``[re; im]``."""
    return _rows(v.real, v.imag)


def as_robot_major(v: np.ndarray) -> np.ndarray:
    """Complex planar vectors (length N, contiguous) as an ``(N, 2)`` float64 view ``[re, im]`` (no copy)."""
    return v.view(np.float64).reshape(v.shape[0], 2)


def _heading_frame(dxi: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Check ``dxi`` (2 x N) and ``states`` (3 x N); return ``dxi``'s components along and across each heading."""
    dxi, states = _pair("dxi", dxi, "states", states, (3,))
    along, across = _Projected(states, 1.0).to_uni(dxi)  # dxi e^{-i theta}
    return along, across


def create_si_to_uni_dynamics(linear_velocity_gain=1, angular_velocity_limit=np.pi) -> ArrayFn:
    """Map SI velocities to unicycle velocities by steering towards the desired direction.

    ``v = gain * (h . dxi)`` and ``omega = limit * atan2(h_perp . dxi, h . dxi) / (pi/2)``
    with ``h = [cos theta, sin theta]`` and ``h_perp = [-sin theta, cos theta]``.

    Parameters
    ----------
    linear_velocity_gain : float
        Gain on the heading component of ``dxi`` (dimensionless), > 0.
    angular_velocity_limit : float
        Turn rate for a desired direction 90 degrees off the heading (rad/s), > 0.

    Returns
    -------
    callable
        ``f(dxi, states) -> dxu``: ``dxi`` ``2 x N`` (m/s), ``states`` ``3 x N``
        poses, ``dxu`` ``2 x N`` ``[v; omega]``.
    """
    gain = check_real("linear_velocity_gain", linear_velocity_gain, 0.0, strict_low=True)
    limit = check_real("angular_velocity_limit", angular_velocity_limit, 0.0, strict_low=True)

    def si_to_uni_dyn(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        along, across = _heading_frame(dxi, states)
        return np.vstack((gain * along, limit * np.arctan2(across, along) / (np.pi / 2)))

    return si_to_uni_dyn


def create_si_to_uni_dynamics_with_backwards_motion(linear_velocity_gain=1, angular_velocity_limit=np.pi) -> ArrayFn:
    """Like :func:`create_si_to_uni_dynamics`, but drive backwards when ``dxi`` points behind the robot.

    When the desired direction is more than 90 degrees off the heading, ``v``
    is negative and the robot turns its back (heading ``theta + pi``) towards
    ``dxi``, so it never turns more than 90 degrees.

    Parameters
    ----------
    linear_velocity_gain : float
        Gain on the heading component of ``dxi``, > 0.
    angular_velocity_limit : float
        Turn rate for a 90 degree heading error (rad/s), > 0.

    Returns
    -------
    callable
        ``f(dxi 2xN, states 3xN) -> dxu 2xN``.
    """
    gain = check_real("linear_velocity_gain", linear_velocity_gain, 0.0, strict_low=True)
    limit = check_real("angular_velocity_limit", angular_velocity_limit, 0.0, strict_low=True)

    def si_to_uni_dyn(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        along, across = _heading_frame(dxi, states)
        back = along < 0
        # Backwards: the reversed heading -h has perpendicular -h_perp.
        sign = np.where(back, -1.0, 1.0)
        omega = limit * np.arctan2(sign * across, sign * along) / (np.pi / 2)
        return np.vstack((gain * along, omega))

    return si_to_uni_dyn


def _projection(projection_distance) -> float:
    return check_real("projection_distance", projection_distance, 0.0, strict_low=True)


def create_si_to_uni_mapping(projection_distance=0.05) -> tuple[ArrayFn, Callable[[np.ndarray], np.ndarray]]:
    """Exact map from the velocity of the point ``projection_distance`` ahead of each robot to ``[v; omega]``.

    ``[v; omega] = [[1, 0], [0, 1/d]] R(-theta) dxi``.

    Parameters
    ----------
    projection_distance : float
        Distance ``d`` of the SI point ahead of the pose (m), > 0.

    Returns
    -------
    si_to_uni_dyn : callable
        ``f(dxi 2xN, states 3xN) -> dxu 2xN``.
    uni_to_si_states : callable
        ``g(states 3xN) -> 2xN``: the SI points ``[x; y] + d [cos theta; sin theta]``.
    """
    d = _projection(projection_distance)

    def si_to_uni_dyn(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        dxi, states = _pair("dxi", dxi, "states", states, (3,))
        return _Projected(states, d).to_uni(dxi)

    def uni_to_si_states(states: np.ndarray) -> np.ndarray:
        return _Projected(check_array("states", states, (3, None)), d).si_points()

    return si_to_uni_dyn, uni_to_si_states


def create_uni_to_si_mapping(projection_distance=0.05) -> tuple[ArrayFn, ArrayFn]:
    """The inverse pair of :func:`create_si_to_uni_mapping`.

    Parameters
    ----------
    projection_distance : float
        Distance ``d`` of the SI point ahead of the pose (m), > 0.

    Returns
    -------
    uni_to_si_dyn : callable
        ``f(dxu 2xN, states 3xN) -> dxi 2xN``: ``dxi = R(theta) [[1, 0], [0, d]] dxu``.
    si_to_uni_states : callable
        ``g(uni_states 3xN, si_states 2xN) -> 3xN``: poses whose SI points are
        ``si_states`` with the headings of ``uni_states`` (a new array).
    """
    d = _projection(projection_distance)

    def uni_to_si_dyn(dxu: np.ndarray, states: np.ndarray) -> np.ndarray:
        dxu, states = _pair("dxu", dxu, "states", states, (3,))
        return _Projected(states, d).to_si(dxu)

    def si_to_uni_states(uni_states: np.ndarray, si_states: np.ndarray) -> np.ndarray:
        si_states, uni_states = _pair("si_states", si_states, "uni_states", uni_states, (3,))
        out = uni_states.copy()
        out[:2] = si_states - _Projected(uni_states, d).offset()
        return out

    return uni_to_si_dyn, si_to_uni_states


from rps.compat import create_uni_to_si_dynamics  # noqa: E402  (V1 name, importable from here as in V1)
