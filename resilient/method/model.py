"""The robot model: a discrete-time LTI system with Gaussian noise.

Each robot is the single-integrator point ahead of its unicycle
(``create_si_to_uni_mapping``)::

    x_{k+1} = A x_k + B u_k + w_k,    w_k ~ N(0, Q)
    y_k     = C x_k + v_k,            v_k ~ N(0, R)

with ``A = I2``, ``B = dt I2``, ``C = I2`` and the paper's covariances
``Q = 1e-4 I``, ``R = 1e-2 I``, ``P0 = 1e-2 I`` (per step) as the default
(:meth:`LTIModel.robotarium`). The matrices stay general so the method can be
reused for other linear robots.

This module runs on the testbed: standard library, numpy and scipy only.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, NamedTuple

import numpy as np

from .constants import TIME_STEP
from .validation import as_float_array, check_real

__all__ = ["LTIModel", "SteadyState", "is_detectable"]



class SteadyState(NamedTuple):
    """Steady-state Kalman filter of an :class:`LTIModel`.

    Attributes
    ----------
    P : ndarray, shape (n, n)
        A priori error covariance, the stabilising solution of the DARE
        ``P = A P A' - A P C' (C P C' + R)^-1 C P A' + Q``.
    K : ndarray, shape (n, m)
        Kalman gain ``P C' S^-1`` (measurement update ``x+ = x- + K r``).
    S : ndarray, shape (m, m)
        Innovation covariance ``C P C' + R``.
    S_inv : ndarray, shape (m, m)
        Its inverse (symmetrised).
    P_post : ndarray, shape (n, n)
        A posteriori covariance ``(I - K C) P``; the covariance of the
        broadcast estimates.
    """

    P: np.ndarray
    K: np.ndarray
    S: np.ndarray
    S_inv: np.ndarray
    P_post: np.ndarray


def is_detectable(A: np.ndarray, C: np.ndarray, *, tol: float = 1e-9) -> bool:
    """Return whether ``(A, C)`` is detectable (PBH test on the eigenvalues with ``|lambda| >= 1``).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    C : ndarray, shape (m, n)
    tol : float
        Relative rank tolerance.
    """
    A = as_float_array("A", A, ndim=2)
    C = as_float_array("C", C, ndim=2)
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - 1e-12:
            continue  # stable modes need not be observed
        M = np.vstack([lam * np.eye(n) - A, C.astype(complex)])
        s = np.linalg.svd(M, compute_uv=False)
        if s[-1] <= tol * max(1.0, s[0]):
            return False
    return True


def _check_spd(name: str, M: np.ndarray) -> None:
    if not np.allclose(M, M.T, rtol=1e-10, atol=1e-14):
        raise ValueError(f"{name}: expected a symmetric matrix, got asymmetry {np.max(np.abs(M - M.T)):.3g}")
    w = np.linalg.eigvalsh(M)
    if w[0] <= 0.0:
        raise ValueError(f"{name}: expected a positive definite matrix, got smallest eigenvalue {w[0]:.3g}")


@dataclasses.dataclass(frozen=True, eq=False)
class LTIModel:
    """Discrete-time LTI robot model ``x+ = A x + B u + w``, ``y = C x + v`` (per control step).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State transition (dimensionless).
    B : array_like, shape (n, p)
        Input matrix (s, for velocity inputs in m/s and states in m).
    C : array_like, shape (m, n)
        Output matrix.
    Q : array_like, shape (n, n)
        Process-noise covariance per step (m^2), symmetric positive definite.
    R : array_like, shape (m, m)
        Measurement-noise covariance (m^2), symmetric positive definite.
    P0 : array_like, shape (n, n)
        Initial estimate covariance (m^2), symmetric positive definite.

    Raises
    ------
    TypeError, ValueError
        Naming the matrix: not numeric, wrong shape, not finite, covariance
        not symmetric positive definite, or ``(A, C)`` not detectable.

    Notes
    -----
    Arrays are stored as read-only float64 copies. Lists are accepted, so a
    model round-trips through :mod:`resilient.method.config_io` JSON.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    P0: np.ndarray

    def __post_init__(self) -> None:
        A = as_float_array("A", self.A, ndim=2)
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"A: expected a square matrix, got shape {A.shape}")
        B = as_float_array("B", self.B, shape=(n, None))
        C = as_float_array("C", self.C, shape=(None, n))
        m = C.shape[0]
        if m < 1 or B.shape[1] < 1:
            raise ValueError(f"B, C: expected at least one input and one output, got B {B.shape}, C {C.shape}")
        Q = as_float_array("Q", self.Q, shape=(n, n))
        R = as_float_array("R", self.R, shape=(m, m))
        P0 = as_float_array("P0", self.P0, shape=(n, n))
        for name, M in (("Q", Q), ("R", R), ("P0", P0)):
            _check_spd(name, M)
        if not is_detectable(A, C):
            raise ValueError(
                "A, C: expected a detectable pair (every mode with |eigenvalue| >= 1 observed), got an undetectable one"
            )
        for name, M in (("A", A), ("B", B), ("C", C), ("Q", Q), ("R", R), ("P0", P0)):
            M = np.array(M, dtype=np.float64, copy=True)
            M.setflags(write=False)
            object.__setattr__(self, name, M)

    # -- construction ---------------------------------------------------
    @classmethod
    def robotarium(
        cls,
        dt: float = TIME_STEP,
        *,
        q: float = 1e-4,
        r: float = 1e-2,
        p0: float = 1e-2,
    ) -> LTIModel:
        """The paper's single-integrator model of one Robotarium robot.

        Parameters
        ----------
        dt : float
            Control step (s); ``TIME_STEP = 0.033`` on the Robotarium.
        q, r, p0 : float
            Diagonal of Q, R and P0 (m^2 per step); the paper's values by default.

        Returns
        -------
        LTIModel
            ``A = I2, B = dt I2, C = I2, Q = q I2, R = r I2, P0 = p0 I2``.
        """
        dt = check_real("dt", dt, low=0.0, low_open=True)
        q = check_real("q", q, low=0.0, low_open=True)
        r = check_real("r", r, low=0.0, low_open=True)
        p0 = check_real("p0", p0, low=0.0, low_open=True)
        eye = np.eye(2)
        return cls(A=eye, B=dt * eye, C=eye, Q=q * eye, R=r * eye, P0=p0 * eye)

    # -- sizes ------------------------------------------------------------
    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.A.shape[0])

    @property
    def p(self) -> int:
        """Input dimension."""
        return int(self.B.shape[1])

    @property
    def m(self) -> int:
        """Output dimension."""
        return int(self.C.shape[0])

    # -- filter -------------------------------------------------------------
    def steady_state(self) -> SteadyState:
        """Return the steady-state Kalman filter (DARE solution, gain, innovation covariance).

        Computed once per model and cached (the arrays are read-only).
        """
        return _steady_state(self)

    # -- value semantics ------------------------------------------------------
    def __eq__(self, other: Any) -> bool:
        if not isinstance(other, LTIModel):
            return NotImplemented
        return all(np.array_equal(getattr(self, f), getattr(other, f)) for f in ("A", "B", "C", "Q", "R", "P0"))

    def __hash__(self) -> int:
        return hash(tuple(getattr(self, f).tobytes() for f in ("A", "B", "C", "Q", "R", "P0")))

    def __repr__(self) -> str:
        return (
            f"LTIModel(n={self.n}, p={self.p}, m={self.m}, A={self.A.tolist()}, B={self.B.tolist()}, "
            f"C={self.C.tolist()}, Q={self.Q.tolist()}, R={self.R.tolist()}, P0={self.P0.tolist()})"
        )


@functools.lru_cache(maxsize=64)
def _steady_state(model: LTIModel) -> SteadyState:
    from . import host_kernels

    A, C, Q, R = model.A, model.C, model.Q, model.R
    solve = host_kernels.dare_solver()
    if solve is None:
        # Imported here, not at module import: scipy.linalg costs 0.2-0.3 s (a host may lend a memo of it).
        from scipy.linalg import solve_discrete_are

        solve = solve_discrete_are
    # The filter DARE is the control DARE of the dual pair (A', C').
    P = np.asarray(solve(A.T, C.T, Q, R), dtype=np.float64)
    P = 0.5 * (P + P.T)
    S = C @ P @ C.T + R
    S = 0.5 * (S + S.T)
    S_inv = np.linalg.inv(S)
    S_inv = 0.5 * (S_inv + S_inv.T)
    K = P @ C.T @ S_inv
    P_post = (np.eye(model.n) - K @ C) @ P
    P_post = 0.5 * (P_post + P_post.T)
    out = SteadyState(P=P, K=K, S=S, S_inv=S_inv, P_post=P_post)
    for a in out:
        a.setflags(write=False)
    return out
