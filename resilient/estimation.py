"""Steady-state Kalman filter per robot: filterpy for scripts, its batched twin for sweeps.

Per robot and step (paper, Sec. II-C; a priori form)::

    x-_k = A x+_{k-1} + B u_{k-1}          prediction
    r_k  = y^a_k - C x-_k                  residual (innovation), covariance S = C P C' + R
    x+_k = x-_k + K r_k                    update with the constant gain K = P C' S^-1

with ``P`` the DARE solution (:meth:`resilient.model.LTIModel.steady_state`).
The filter starts at the steady state, so its gain is constant from the first
step (the paper's "steady-state Kalman filter").

Stale samples (DoS or link loss, known from sequence numbers) are not new
information: with ``stale`` given, those robots skip the update
(``x+ = x-``) and their residual is reported but carries no innovation.
The gain stays the steady one (the covariance is not grown on a skipped
step), so both implementations keep computing the same numbers.

* :class:`KalmanBank` - one :class:`filterpy.kalman.KalmanFilter` per robot
  (the per-script form; filterpy travels in a testbed bundle).
* :func:`kalman_step` - the same arithmetic over arrays ``(..., N, n)``.

A test shows the two agree to 1e-12.

This module runs on the testbed: numpy, and filterpy inside :class:`KalmanBank`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ._validate import as_float_array
from .model import LTIModel, SteadyState

__all__ = ["Innovation", "KalmanBank", "kalman_step"]


class Innovation(NamedTuple):
    """One filter step for every robot.

    Attributes
    ----------
    x_prior : ndarray, shape (..., N, n)
        Prediction ``x-_k`` (m).
    r : ndarray, shape (..., N, m)
        Residual ``y^a_k - C x-_k`` (m).
    x_post : ndarray, shape (..., N, n)
        Estimate after the update ``x+_k`` (m); the position a robot broadcasts.
    """

    x_prior: np.ndarray
    r: np.ndarray
    x_post: np.ndarray


def _check_model(model: Any) -> LTIModel:
    if not isinstance(model, LTIModel):
        raise TypeError(f"model: expected an LTIModel, got {type(model).__name__}")
    return model


def _check_stale(stale: Any, shape: tuple[int, ...]) -> np.ndarray | None:
    if stale is None:
        return None
    s = np.asarray(stale)
    if s.dtype != bool or s.shape != shape:
        raise ValueError(f"stale: expected a bool array of shape {shape}, got {s.dtype} {s.shape}")
    return s


def kalman_step(
    steady: SteadyState,
    model: LTIModel,
    x_post: np.ndarray,
    u_prev: np.ndarray,
    y: np.ndarray,
    stale: np.ndarray | None = None,
) -> Innovation:
    """One constant-gain Kalman step for every robot of every run (the batched twin of :class:`KalmanBank`).

    Parameters
    ----------
    steady : SteadyState
        ``model.steady_state()`` (passed so a loop does not look it up each step).
    model : LTIModel
    x_post : array_like, shape (..., N, n)
        Previous estimates ``x+_{k-1}`` (m).
    u_prev : array_like, shape (..., N, p)
        Inputs applied since (m/s).
    y : array_like, shape (..., N, m)
        Delivered samples ``y^a_k`` (m).
    stale : array_like of bool, shape (..., N), optional
        Robots whose sample is stale skip the update.

    Returns
    -------
    Innovation
    """
    model = _check_model(model)
    if not isinstance(steady, SteadyState):
        raise TypeError(f"steady: expected a SteadyState (model.steady_state()), got {type(steady).__name__}")
    x_post = as_float_array("x_post", x_post, trailing=(None, model.n), min_ndim=2)
    lead = x_post.shape[:-1]
    u_prev = as_float_array("u_prev", u_prev)
    if u_prev.shape != lead + (model.p,):
        raise ValueError(f"u_prev: expected shape {lead + (model.p,)}, got {u_prev.shape}")
    y = as_float_array("y", y)
    if y.shape != lead + (model.m,):
        raise ValueError(f"y: expected shape {lead + (model.m,)}, got {y.shape}")
    stale = _check_stale(stale, lead)
    x_prior = x_post @ model.A.T + u_prev @ model.B.T
    r = y - x_prior @ model.C.T
    gain = r @ steady.K.T
    if stale is not None:
        gain = np.where(stale[..., None], 0.0, gain)
    return Innovation(x_prior=x_prior, r=r, x_post=x_prior + gain)


class KalmanBank:
    """One steady-state :class:`filterpy.kalman.KalmanFilter` per robot (the per-script form).

    Parameters
    ----------
    model : LTIModel
    x0 : array_like, shape (N, n)
        Initial estimates (m), taken as ``x+_{-1}``: the first :meth:`step`
        predicts from them with ``u_prev``.

    Attributes
    ----------
    filters : list of filterpy.kalman.KalmanFilter
        One per robot, holding the DARE solution: ``K`` the steady gain, ``P``
        the a posteriori and ``S`` the residual covariance. Each step runs
        filterpy's ``predict_steadystate`` / ``update_steadystate`` (the
        estimate moves, ``K`` and ``P`` stay: the gain is constant, and a
        skipped update cannot grow ``P``).
    x_post : ndarray, shape (N, n)
        Current estimates.
    """

    def __init__(self, model: LTIModel, x0: np.ndarray):
        # filterpy is imported here: only the per-script form needs it (it travels in a bundle).
        from filterpy.kalman import KalmanFilter

        self.model = _check_model(model)
        x0 = as_float_array("x0", x0, shape=(None, model.n))
        if x0.shape[0] < 1:
            raise ValueError(f"x0: expected at least one robot, got shape {x0.shape}")
        self.steady = model.steady_state()
        self.filters = []
        for i in range(x0.shape[0]):
            kf = KalmanFilter(dim_x=model.n, dim_z=model.m, dim_u=model.p)
            kf.F = np.array(model.A)
            kf.B = np.array(model.B)
            kf.H = np.array(model.C)
            kf.Q = np.array(model.Q)
            kf.R = np.array(model.R)
            kf.P = np.array(self.steady.P_post)
            kf.K = np.array(self.steady.K)
            kf.S = np.array(self.steady.S)
            kf.x = x0[i].reshape(model.n, 1).copy()
            self.filters.append(kf)

    @property
    def n_robots(self) -> int:
        """N."""
        return len(self.filters)

    @property
    def x_post(self) -> np.ndarray:
        """Current estimates ``(N, n)`` (m)."""
        return np.stack([kf.x[:, 0] for kf in self.filters])

    def step(self, y: np.ndarray, u_prev: np.ndarray, stale: np.ndarray | None = None) -> Innovation:
        """Predict with ``u_prev``, then update with ``y`` (skipped for stale robots).

        Parameters
        ----------
        y : array_like, shape (N, m)
            Delivered samples (m).
        u_prev : array_like, shape (N, p)
            Inputs applied since the previous step (m/s).
        stale : array_like of bool, shape (N,), optional

        Returns
        -------
        Innovation
            Arrays of shape ``(N, ...)``.
        """
        m = self.model
        N = self.n_robots
        y = as_float_array("y", y, shape=(N, m.m))
        u_prev = as_float_array("u_prev", u_prev, shape=(N, m.p))
        stale = _check_stale(stale, (N,))
        x_prior = np.empty((N, m.n))
        r = np.empty((N, m.m))
        x_post = np.empty((N, m.n))
        for i, kf in enumerate(self.filters):
            kf.predict_steadystate(u=u_prev[i].reshape(m.p, 1))
            x_prior[i] = kf.x[:, 0]
            z = y[i].reshape(m.m, 1)
            if stale is not None and stale[i]:
                r[i] = (z - m.C @ kf.x)[:, 0]
            else:
                kf.update_steadystate(z)
                r[i] = kf.y[:, 0]
            x_post[i] = kf.x[:, 0]
        return Innovation(x_prior=x_prior, r=r, x_post=x_post)
