"""The complex-heading kernel of the projection maps: the exact certificates and the public transformations.

A planar vector is a complex number here and the heading is
``z = e^{i theta}``, so ``R(theta) a`` is ``a z`` and ``R(-theta) a`` is
``a conj(z)``. A contiguous complex array of length N viewed as float64 is
the robot-major ``(N, 2)`` layout the QP works in, so the certificate maps
poses and velocities once per call with no transposed copies.

The testbed mode does not use these: it reproduces the official maps' exact
floating-point operations (:mod:`rps.utilities._qp.testbed`). The public
projection maps of :mod:`rps.utilities.transformations` build their 2 x N
forms on this same kernel.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Frame", "robot_major"]


def robot_major(v: np.ndarray) -> np.ndarray:
    """Complex planar vectors (length N, contiguous) as an ``(N, 2)`` float64 view ``[re, im]`` (no copy)."""
    return v.view(np.float64).reshape(v.shape[0], 2)


class Frame:
    """The headings of N poses ``(3, N)`` and the projection distance ``d`` (m), computed once.

    Parameters
    ----------
    states : ndarray, shape (3, N)
        Poses ``[x; y; theta]`` (m, rad), checked by the caller.
    d : float
        Projection distance, m.
    """

    __slots__ = ("states", "d", "z")

    def __init__(self, states: np.ndarray, d: float) -> None:
        self.states, self.d = states, d
        self.z = np.exp(1j * states[2])  # cos theta + i sin theta

    def si_points(self) -> np.ndarray:
        """The SI points ``(x + i y) + d e^{i theta}``, complex (N,)."""
        xy = 1j * self.states[1]
        xy += self.states[0]
        xy += self.d * self.z
        return xy

    def to_si(self, dxu: np.ndarray) -> np.ndarray:
        """``[v; omega]`` (2, N) to the SI points' velocities ``(v + i d omega) e^{i theta}``, complex (N,)."""
        u = 1j * (self.d * dxu[1])
        u += dxu[0]
        u *= self.z
        return u

    def to_uni(self, u: np.ndarray) -> np.ndarray:
        """SI velocities (complex, N) to a new ``[v; omega]`` (2, N): ``u e^{-i theta} = v + i d omega``."""
        q = u * self.z.conjugate()
        out = np.empty((2, q.shape[0]))
        out[0] = q.real
        np.divide(q.imag, self.d, out=out[1])
        return out
