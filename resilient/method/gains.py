"""Gains of the P2 follower protocol, and the stored gains of the default model.

The follower protocol (paper, Sec. III-B, discretised; see :mod:`resilient.method.protocols`)
needs a state feedback ``F`` with ``A + B F`` Schur stable, an observer gain
``L = -Q^-1 C'`` from the LMI ``A_c' Q + Q A_c - 2 C' C < 0`` and a coupling
gain ``c``. They are synthesised offline by :func:`resilient.design.synthesise_gains`
(cvxpy). This module holds only the result, as plain numbers, so nothing on
the testbed imports cvxpy or solves an LMI; a test re-derives the stored
numbers with the design module and checks that they match.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .constants import TIME_STEP
from .validation import as_float_array, check_int, check_real

__all__ = ["FollowerGains", "DEFAULT_FOLLOWER_GAINS", "default_follower_gains"]


@dataclass(frozen=True, eq=False)
class FollowerGains:
    """Gains of the observer-based follower protocol.

    Parameters
    ----------
    F : array_like, shape (p, n)
        State feedback (1/s for the single integrator): ``A + B F`` is Schur
        stable (and ``A_c + B_c F`` Hurwitz).
    L : array_like, shape (n, m)
        Observer gain ``-Q^-1 C'``.
    c : float
        Coupling gain (> 0), chosen so the discretised follower error
        dynamics are Schur stable for every Laplacian eigenvalue up to
        ``2 * max_degree``.
    Q : array_like, shape (n, n)
        The LMI solution (symmetric positive definite), kept for the record.
    dt : float
        Time step (s) the gains were designed for.
    max_degree : int
        Largest neighbour count the coupling gain was designed for.
    decay_rate : float
        Requested decay rate (1/s) of ``A + B F``: spectral radius at most
        ``exp(-decay_rate * dt)``.
    """

    F: np.ndarray
    L: np.ndarray
    c: float
    Q: np.ndarray
    dt: float
    max_degree: int
    decay_rate: float = field(default=2.0)

    def __post_init__(self) -> None:
        F = as_float_array("F", self.F, ndim=2)
        L = as_float_array("L", self.L, ndim=2)
        Q = as_float_array("Q", self.Q, ndim=2)
        n = F.shape[1]
        if L.shape[0] != n:
            raise ValueError(f"L: expected {n} rows (the state size of F), got shape {L.shape}")
        if Q.shape != (n, n):
            raise ValueError(f"Q: expected shape ({n}, {n}), got {Q.shape}")
        if not np.allclose(Q, Q.T, atol=1e-9 * max(1.0, float(np.abs(Q).max()))):
            raise ValueError("Q: expected a symmetric matrix")
        if np.linalg.eigvalsh(0.5 * (Q + Q.T)).min() <= 0.0:
            raise ValueError("Q: expected a positive definite matrix")
        for name, arr in (("F", F), ("L", L), ("Q", Q)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "c", check_real("c", self.c, low=0.0, low_open=True))
        object.__setattr__(self, "dt", check_real("dt", self.dt, low=0.0, low_open=True))
        object.__setattr__(self, "max_degree", check_int("max_degree", self.max_degree, low=1))
        object.__setattr__(self, "decay_rate", check_real("decay_rate", self.decay_rate, low=0.0, low_open=True))

    @property
    def n(self) -> int:
        """State size."""
        return int(self.F.shape[1])

    @property
    def p(self) -> int:
        """Input size."""
        return int(self.F.shape[0])

    @property
    def m(self) -> int:
        """Output size."""
        return int(self.L.shape[1])


# Measured with ``resilient.design.synthesise_gains(LTIModel.robotarium(0.033), 0.033)``
# (cvxpy 1.9, Clarabel); tests/method/test_design.py re-derives and compares.
# For the single integrator the solution is diagonal: F = -f I with
# f = (1 - exp(-2 dt)) / dt = 1.9354 1/s, Q = I and L = -I up to solver
# tolerance, c = 1 / (dt * 2 * 23) = 0.6588 (half the largest stable
# coupling for degree 23: 1 - dt c lambda stays >= 0, no sign oscillation).
_DEFAULT_F = ((-1.93543139, 0.0), (0.0, -1.93543139))
_DEFAULT_L = ((-0.99999233, 0.0), (0.0, -0.99999233))
_DEFAULT_Q = ((1.00000767, 0.0), (0.0, 1.00000767))
_DEFAULT_C = 0.65876658
_DEFAULT_MAX_DEGREE = 23


def default_follower_gains() -> FollowerGains:
    """The stored gains for :meth:`resilient.method.model.LTIModel.robotarium` at dt = 0.033 s."""
    return FollowerGains(
        F=np.array(_DEFAULT_F),
        L=np.array(_DEFAULT_L),
        c=_DEFAULT_C,
        Q=np.array(_DEFAULT_Q),
        dt=TIME_STEP,
        max_degree=_DEFAULT_MAX_DEGREE,
        decay_rate=2.0,
    )


#: The default-model gains (see :func:`default_follower_gains`).
DEFAULT_FOLLOWER_GAINS = default_follower_gains()
