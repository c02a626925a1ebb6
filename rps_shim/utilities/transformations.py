"""Maps between single-integrator (SI) and unicycle velocities and states (Robotarium V2 API).

Arrays use the Robotarium layout: poses ``3 x N`` ``[x; y; theta]`` (m, rad),
SI positions/velocities ``2 x N`` (m, m/s), unicycle velocities ``2 x N``
``[v; omega]`` (m/s, rad/s). Every factory returns a vectorised function
(no loop over robots) giving what the official V2 functions give (to
rounding); returned arrays are new and inputs are never modified.

V1 name kept for old scripts (warns once): ``create_uni_to_si_dynamics``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from rps._checks import check_factory_number, check_matrix, wrap_angle
from rps.errors import ArgumentError
from rps.utilities._projection import Frame

__all__ = [
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_to_si_mapping",
    # V1 (legacy) name, re-exported from rps.compat
    "create_uni_to_si_dynamics",
]

ArrayFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _pair(dx_name: str, dx: Any, st_name: str, states: Any, st_rows: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Check a ``2 x N`` velocity and ``st_rows x N`` states with equal N (the official's three asserts)."""
    dx = check_matrix(dx_name, dx, 2)
    states = check_matrix(st_name, states, st_rows)
    if states.shape[1] != dx.shape[1]:
        raise ArgumentError(
            f"{st_name}: expected {dx.shape[1]} columns (one per column of {dx_name}), got shape {states.shape}"
        )
    return dx, states

class _Projected(Frame):
    """The complex-heading kernel (:class:`rps.utilities._projection.Frame`) with the 2 x N forms.

    The certificates work on the complex forms; the public factories below check
    their arguments and use these 2 x N forms of the same products and sums.
    """

    __slots__ = ()

    def offset(self) -> np.ndarray:
        """``d [cos theta; sin theta]``, 2 x N: from each pose to its SI point."""
        return _planar_rows(self.d * self.z)

    def si_points(self) -> np.ndarray:
        """``[x; y] + d [cos theta; sin theta]``, 2 x N."""
        return _planar_rows(super().si_points())

    def to_uni(self, dxi: np.ndarray) -> np.ndarray:
        """SI velocities of the points (2 x N) to ``[v; omega]``."""
        u = np.empty(self.z.shape[0], dtype=np.complex128)
        u.real = dxi[0]
        u.imag = dxi[1]
        return super().to_uni(u)

    def to_si(self, dxu: np.ndarray) -> np.ndarray:
        """``[v; omega]`` (2 x N) to the SI velocities of the points."""
        return _planar_rows(super().to_si(dxu))


def _rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stack two length-N rows into a new 2 x N array (``vstack`` without its Python overhead)."""
    out = np.empty((2, a.shape[0]))
    out[0] = a
    out[1] = b
    return out


def _planar_rows(v: np.ndarray) -> np.ndarray:
    """Complex planar vectors (length N) as a new 2 x N array ``[re; im]``."""
    return _rows(v.real, v.imag)





def _along_across(dxi: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Components of ``dxi`` (2 x N) along ``[cos h, sin h]`` and along ``[-sin h, cos h]``.

    Each is the official's ``np.dot`` of two 2-vectors, through the same BLAS
    ``ddot`` (``np.vecdot`` on contiguous rows): whether that kernel fuses
    the multiply-adds depends on the CPU, and a component that is zero with
    one rounding is a tiny number of either sign with the other, where
    ``atan2`` jumps by 2 pi. An elementwise formula would match the official
    on some machines only.
    """
    c, s = np.cos(heading), np.sin(heading)
    v = np.ascontiguousarray(dxi.T)
    fwd = np.empty_like(v)
    fwd[:, 0], fwd[:, 1] = c, s
    perp = np.empty_like(v)
    perp[:, 0], perp[:, 1] = -s, c
    return np.vecdot(fwd, v), np.vecdot(perp, v)


def create_si_to_uni_dynamics(linear_velocity_gain=1, angular_velocity_limit=np.pi) -> ArrayFn:
    """Map SI velocities to unicycle velocities by steering towards the desired direction.

    With ``h = [cos theta, sin theta]`` and ``h_perp = [-sin theta, cos theta]``::

        v     = linear_velocity_gain * (h . dxi)
        omega = angular_velocity_limit * atan2(h_perp . dxi, h . dxi) / (pi/2)

    ``omega`` is not clipped: a desired direction behind the robot gives up to
    twice ``angular_velocity_limit`` (as the official).

    Parameters
    ----------
    linear_velocity_gain : int or float
        Gain on the heading component of ``dxi`` (dimensionless), > 0.
    angular_velocity_limit : int or float
        Turn rate for a desired direction 90 degrees off the heading (rad/s), >= 0.

    Returns
    -------
    callable
        ``f(dxi, states) -> dxu``: ``dxi`` ``2 x N`` (m/s), ``states`` ``3 x N``
        poses, ``dxu`` a new ``2 x N`` float64 ``[v; omega]``.
    """
    gain = check_factory_number("linear_velocity_gain", linear_velocity_gain, strict=True)
    limit = check_factory_number("angular_velocity_limit", angular_velocity_limit, strict=False)

    def si_to_uni_dyn(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        dxi, states = _pair("dxi", dxi, "states", states)
        along, across = _along_across(dxi, states[2])
        return _rows(gain * along, limit * np.arctan2(across, along) / (np.pi / 2))

    return si_to_uni_dyn


def create_si_to_uni_dynamics_with_backwards_motion(linear_velocity_gain=1, angular_velocity_limit=np.pi) -> ArrayFn:
    """Like :func:`create_si_to_uni_dynamics`, but drive backwards when ``dxi`` points behind the robot.

    A robot drives forwards when the direction of ``dxi`` is strictly within 90
    degrees of its heading; otherwise (90 degrees exactly included) it uses the
    reversed heading ``h' = theta + pi`` (wrapped)::

        v'    = linear_velocity_gain * ([cos h', sin h'] . dxi)
        omega = angular_velocity_limit * atan2([-sin h', cos h'] . dxi, v') / (pi/2)
        v     = +v' forwards, -v' backwards

    (``v'``, gain included, is the second argument of ``atan2``, as the official.)

    Parameters
    ----------
    linear_velocity_gain : int or float
        Gain on the heading component of ``dxi``, > 0.
    angular_velocity_limit : int or float
        Turn rate for a 90 degree heading error (rad/s), >= 0.

    Returns
    -------
    callable
        ``f(dxi 2xN, states 3xN) -> dxu 2xN``.
    """
    gain = check_factory_number("linear_velocity_gain", linear_velocity_gain, strict=True)
    limit = check_factory_number("angular_velocity_limit", angular_velocity_limit, strict=False)

    def si_to_uni_dyn(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        dxi, states = _pair("dxi", dxi, "states", states)
        theta = states[2]
        off = wrap_angle(np.arctan2(dxi[1], dxi[0]) - theta)
        forwards = (off > -np.pi / 2) & (off < np.pi / 2)
        heading = np.where(forwards, theta, wrap_angle(theta + np.pi))
        along, across = _along_across(dxi, heading)
        v = gain * along
        omega = limit * np.arctan2(across, v) / (np.pi / 2)
        return _rows(np.where(forwards, v, -v), omega)

    return si_to_uni_dyn


def _projection(projection_distance: Any) -> float:
    return check_factory_number("projection_distance", projection_distance, strict=True)


def create_si_to_uni_mapping(projection_distance=0.05) -> tuple[ArrayFn, Callable[[np.ndarray], np.ndarray]]:
    """Exact map from the velocity of the point ``projection_distance`` ahead of each robot to ``[v; omega]``.

    ``[v; omega] = [[1, 0], [0, 1/d]] R(-theta) dxi``.

    Parameters
    ----------
    projection_distance : int or float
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
        dxi, states = _pair("dxi", dxi, "states", states)
        return _Projected(states, d).to_uni(dxi)

    def uni_to_si_states(states: np.ndarray) -> np.ndarray:
        return _Projected(check_matrix("states", states, 3), d).si_points()

    return si_to_uni_dyn, uni_to_si_states


def create_uni_to_si_mapping(projection_distance=0.05) -> tuple[ArrayFn, ArrayFn]:
    """The inverse pair of :func:`create_si_to_uni_mapping`.

    Parameters
    ----------
    projection_distance : int or float
        Distance ``d`` of the SI point ahead of the pose (m), > 0.

    Returns
    -------
    uni_to_si_dyn : callable
        ``f(dxu 2xN, states 3xN) -> dxi 2xN``: ``dxi = R(theta) [[1, 0], [0, d]] dxu``.
    si_to_uni_states : callable
        ``g(uni_states 3xN, si_states 2xN) -> 2xN``: the positions
        ``si_states - d [cos theta; sin theta]`` of the robots whose SI points
        are ``si_states`` at the headings of ``uni_states`` (a new array; the
        arguments are not modified).
    """
    d = _projection(projection_distance)

    def uni_to_si_dyn(dxu: np.ndarray, states: np.ndarray) -> np.ndarray:
        dxu, states = _pair("dxu", dxu, "states", states)
        return _Projected(states, d).to_si(dxu)

    def si_to_uni_states(uni_states: np.ndarray, si_states: np.ndarray) -> np.ndarray:
        uni_states = check_matrix("uni_states", uni_states, 3)
        si_states = check_matrix("si_states", si_states, 2)
        if si_states.shape[1] != uni_states.shape[1]:
            raise ArgumentError(
                f"si_states: expected {uni_states.shape[1]} columns (one per column of uni_states), "
                f"got shape {si_states.shape}"
            )
        return si_states - _Projected(uni_states, d).offset()

    return uni_to_si_dyn, si_to_uni_states

from rps.compat import create_uni_to_si_dynamics  # noqa: E402  (V1 name, importable from here as in V1)
