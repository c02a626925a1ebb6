"""Offline synthesis of the P2 follower gains (LMIs with cvxpy).

Not for the testbed: it imports cvxpy. Run it once per model; the result for
the default model is stored as plain numbers in :mod:`resilient.method.gains`.

How the paper's continuous-time design is mapped to our discrete model
-----------------------------------------------------------------------
The robots are the discrete model ``x_{k+1} = A x_k + B u_k`` with the
protocols run once per step ``dt``. The paper states the follower protocol
and its LMI in continuous time. We read the discrete model as the forward-Euler
discretisation of ``x' = A_c x + B_c u`` with

    A_c = (A - I) / dt,   B_c = B / dt,

which for the default model gives ``A_c = 0, B_c = I`` (the single integrator
the discrete model came from), and discretise the protocol with the same
Euler step, so both sides use one consistent map. Then

1. ``F`` makes ``A + B F = I + dt (A_c + B_c F)`` Schur stable with decay
   rate ``sigma`` (spectral radius <= exp(-sigma dt)); a discrete-time
   Lyapunov LMI, so the stability that matters on the robot (per step) is
   certified directly rather than inferred from the continuous map.
2. ``Q`` solves the paper's LMI ``A_c' Q + Q A_c - 2 C' C < 0`` with ``Q > 0``
   (normalised by ``Q >= I`` and minimal trace, so the scale is fixed), and
   ``L = -Q^-1 C'``.
3. The coupling ``c``: the follower error dynamics are block-triangular with
   blocks ``A + B F`` and ``A + dt c lambda L C`` for every eigenvalue
   ``lambda`` of the follower Laplacian block ``L_1``; for an undirected disk
   graph ``lambda`` lies in ``(0, 2 d_max]``. We find by bisection the largest
   ``c`` for which every ``A + dt c lambda L C`` with ``lambda`` on a grid of
   ``[lambda_min, 2 d_max]`` is Schur, and take half of it (for the single
   integrator that is exactly the value at which ``1 - dt c lambda`` stops
   changing sign, i.e. no oscillation).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from resilient.method.gains import FollowerGains
from resilient.method.validation import as_float_array, check_int, check_real

__all__ = [
    "continuous_from_discrete",
    "synthesise_gains",
    "follower_error_matrix",
    "spectral_radius",
]


def _matrices(model: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        A, B, C = model.A, model.B, model.C
    except AttributeError as exc:
        raise TypeError(f"model: expected an LTIModel (with A, B, C), got {type(model).__name__}") from exc
    A = as_float_array("model.A", A, ndim=2)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"model.A: expected a square matrix, got shape {A.shape}")
    B = as_float_array("model.B", B, ndim=2)
    if B.shape[0] != n:
        raise ValueError(f"model.B: expected {n} rows, got shape {B.shape}")
    C = as_float_array("model.C", C, ndim=2)
    if C.shape[1] != n:
        raise ValueError(f"model.C: expected {n} columns, got shape {C.shape}")
    return A, B, C


def continuous_from_discrete(model: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The Euler map of the discrete model to continuous time.

    Parameters
    ----------
    model : LTIModel
        Discrete model (``A``, ``B`` per step).
    dt : float
        Step (s).

    Returns
    -------
    A_c : numpy.ndarray, shape (n, n)
        ``(A - I) / dt`` (1/s).
    B_c : numpy.ndarray, shape (n, p)
        ``B / dt``.
    """
    A, B, _ = _matrices(model)
    dt = check_real("dt", dt, low=0.0, low_open=True)
    return (A - np.eye(A.shape[0])) / dt, B / dt


def spectral_radius(M: np.ndarray) -> float:
    """Largest eigenvalue modulus of a square matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(M, dtype=float)))))


def _solve(problem: Any, solver: str | None) -> None:
    import cvxpy as cp

    try:
        if solver is None:
            problem.solve()
        else:
            problem.solve(solver=solver)
    except cp.error.SolverError as exc:
        raise ValueError(f"solver: the LMI solver failed ({exc})") from exc


def _design_F(A: np.ndarray, B: np.ndarray, rho: float, solver: str | None) -> np.ndarray:
    import cvxpy as cp

    n, p = B.shape
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((p, n))
    mu = cp.Variable()
    AXBY = A @ X + B @ Y
    # Schur complement of (A+BF)' X^-1 (A+BF) <= rho^2 X^-1 with X = P^-1, Y = F X.
    lyap = cp.bmat([[rho**2 * X, AXBY.T], [AXBY, X]])
    size = cp.bmat([[mu * np.eye(p), Y], [Y.T, np.eye(n)]])
    cons = [
        0.5 * (lyap + lyap.T) >> 1e-7 * np.eye(2 * n),
        X >> np.eye(n),
        0.5 * (size + size.T) >> 0,
    ]
    prob = cp.Problem(cp.Minimize(mu + 1e-3 * cp.trace(X)), cons)
    _solve(prob, solver)
    if prob.status not in ("optimal", "optimal_inaccurate") or Y.value is None:
        raise ValueError(
            "model: no state feedback F makes A + B F Schur stable with the requested decay "
            f"(LMI status {prob.status!r}); (A, B) is not stabilisable at this rate"
        )
    F = np.asarray(Y.value) @ np.linalg.inv(np.asarray(X.value))
    if spectral_radius(A + B @ F) >= 1.0:
        raise ValueError(
            f"model: the synthesised F leaves A + B F unstable (spectral radius "
            f"{spectral_radius(A + B @ F):.6f}); (A, B) is not stabilisable"
        )
    return F


def _design_Q(Ac: np.ndarray, C: np.ndarray, solver: str | None) -> np.ndarray:
    import cvxpy as cp

    n = Ac.shape[0]
    Q = cp.Variable((n, n), symmetric=True)
    M = Ac.T @ Q + Q @ Ac - 2.0 * C.T @ C
    # A margin well above solver tolerance so the strict inequality survives rounding.
    cons = [Q >> np.eye(n), 0.5 * (M + M.T) << -0.05 * np.eye(n)]
    prob = cp.Problem(cp.Minimize(cp.trace(Q)), cons)
    _solve(prob, solver)
    if prob.status not in ("optimal", "optimal_inaccurate") or Q.value is None:
        raise ValueError(
            "model: the observer LMI A_c' Q + Q A_c - 2 C' C < 0 has no solution Q > 0 "
            f"(LMI status {prob.status!r}); (A_c, C) is not detectable"
        )
    Qv = 0.5 * (np.asarray(Q.value) + np.asarray(Q.value).T)
    Mv = Ac.T @ Qv + Qv @ Ac - 2.0 * C.T @ C
    if np.linalg.eigvalsh(0.5 * (Mv + Mv.T)).max() >= 0.0 or np.linalg.eigvalsh(Qv).min() <= 0.0:
        raise ValueError("model: the observer LMI solution does not satisfy the strict inequality")
    return Qv


def _stable_for_all(A: np.ndarray, LC: np.ndarray, dt: float, c: float, lambdas: np.ndarray) -> bool:
    return all(spectral_radius(A + dt * c * lam * LC) < 1.0 - 1e-12 for lam in lambdas)


def _largest_stable_coupling(A: np.ndarray, LC: np.ndarray, dt: float, lambdas: np.ndarray) -> float | None:
    """Largest c (to 1e-9 relative) with every A + dt c lambda L C Schur; None if none; capped at 1e9."""
    stable = lambda c: _stable_for_all(A, LC, dt, c, lambdas)  # noqa: E731
    c = 1.0
    if stable(c):
        while stable(2.0 * c):
            c *= 2.0
            if c > 1e9:
                return c
        lo, hi = c, 2.0 * c
    else:
        while not stable(c):
            c *= 0.5
            if c < 1e-9:
                return None
        lo, hi = c, 2.0 * c
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return lo


def synthesise_gains(
    model: Any,
    dt: float,
    *,
    max_degree: int = 23,
    decay_rate: float = 2.0,
    lambda_min: float = 0.05,
    solver: str | None = None,
) -> FollowerGains:
    """Synthesise ``F``, ``L`` and ``c`` of the follower protocol for a discrete model.

    Parameters
    ----------
    model : LTIModel
        The discrete robot model (``A``, ``B``, ``C``).
    dt : float
        Its time step (s).
    max_degree : int
        Largest number of neighbours a follower may have (N - 1 for N robots).
    decay_rate : float
        Requested decay rate of ``A + B F`` (1/s).
    lambda_min : float
        Smallest follower-Laplacian eigenvalue the coupling must stabilise
        (a follower chain far from its leader has small eigenvalues).
    solver : str, optional
        cvxpy solver name (default: cvxpy's choice for SDPs).

    Returns
    -------
    FollowerGains

    Raises
    ------
    ValueError
        Naming ``model`` when an LMI is infeasible ((A, B) not stabilisable or
        (A_c, C) not detectable) or no coupling gain stabilises the error
        dynamics over the eigenvalue range.
    """
    A, B, C = _matrices(model)
    dt = check_real("dt", dt, low=0.0, low_open=True)
    max_degree = check_int("max_degree", max_degree, low=1)
    decay_rate = check_real("decay_rate", decay_rate, low=0.0, low_open=True)
    lambda_min = check_real("lambda_min", lambda_min, low=0.0, low_open=True)
    if lambda_min >= 2.0 * max_degree:
        raise ValueError(f"lambda_min: expected a value below 2 * max_degree = {2 * max_degree}, got {lambda_min}")
    rho = float(np.exp(-decay_rate * dt))
    Ac, _ = continuous_from_discrete(model, dt)
    with warnings.catch_warnings():
        # cvxpy warns about solver accuracy on tiny problems; statuses are checked explicitly.
        warnings.simplefilter("ignore", UserWarning)
        F = _design_F(A, B, rho, solver)
        Q = _design_Q(Ac, C, solver)
    L = -np.linalg.solve(Q, C.T)
    LC = L @ C
    lambdas = np.geomspace(lambda_min, 2.0 * max_degree, 200)
    c = _largest_stable_coupling(A, LC, dt, lambdas)
    if c is None:
        raise ValueError(
            "model: no coupling gain c makes A + dt c lambda L C Schur stable for every "
            f"lambda in [{lambda_min}, {2 * max_degree}]"
        )
    c = 0.5 * c
    return FollowerGains(F=F, L=L, c=float(c), Q=Q, dt=dt, max_degree=max_degree, decay_rate=decay_rate)


def follower_error_matrix(model: Any, gains: FollowerGains, laplacian_1: np.ndarray) -> np.ndarray:
    """The discretised closed loop of the followers, for checking stability.

    With per-follower state ``z_i = (x_i, v_i)`` (robot state and protocol
    state) and static leaders, one step of the discretised protocol is
    ``z_{k+1} = (I_M kron W1 + dt c L_1 kron W2) z_k`` + leader terms, with
    ``W1 = [[A, B F], [0, A + B F]]`` and ``W2 = [[0, 0], [-L C, L C]]``: the
    paper's error dynamics, Euler-discretised.

    Parameters
    ----------
    model : LTIModel
    gains : FollowerGains
    laplacian_1 : array_like, shape (M, M)
        Follower block of the Laplacian (degrees to every neighbour on the
        diagonal, minus the follower-follower adjacency).

    Returns
    -------
    numpy.ndarray, shape (2 n M, 2 n M)
        Stable (spectral radius < 1) when the followers converge.
    """
    A, B, C = _matrices(model)
    if not isinstance(gains, FollowerGains):
        raise TypeError(f"gains: expected FollowerGains, got {type(gains).__name__}")
    L1 = as_float_array("laplacian_1", laplacian_1, ndim=2)
    if L1.shape[0] != L1.shape[1]:
        raise ValueError(f"laplacian_1: expected a square matrix, got shape {L1.shape}")
    n = A.shape[0]
    BF = B @ gains.F
    LC = gains.L @ C
    W1 = np.block([[A, BF], [np.zeros((n, n)), A + BF]])
    W2 = np.block([[np.zeros((n, n)), np.zeros((n, n))], [-LC, LC]])
    M = L1.shape[0]
    return np.kron(np.eye(M), W1) + gains.dt * gains.c * np.kron(L1, W2)
