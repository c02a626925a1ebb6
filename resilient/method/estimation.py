"""Steady-state Kalman filter per robot: filterpy for scripts, its batched twin for sweeps.

Per robot and step (paper, Sec. II-C; a priori form)::

    x-_k = A x+_{k-1} + B u_{k-1}          prediction
    r_k  = y^a_k - C x-_k                  residual (innovation), covariance S = C P C' + R
    x+_k = x-_k + K r_k                    update with the constant gain K = P C' S^-1

with ``P`` the DARE solution (:meth:`resilient.method.model.LTIModel.steady_state`).
The filter starts at the steady state, so its gain is constant from the first
step (the paper's "steady-state Kalman filter").

Stale samples (DoS or link loss, known from sequence numbers) are not new
information: with ``stale`` given, those robots skip the update
(``x+ = x-``) and their residual is reported but carries no innovation.
The gain stays the steady one (the covariance is not grown on a skipped
step), so both implementations keep computing the same numbers.

* :class:`KalmanBank` - the team's filters as one block-diagonal
  :class:`filterpy.kalman.KalmanFilter` (the per-script form; filterpy
  travels in a testbed bundle).
* :func:`kalman_step` - the same arithmetic over arrays ``(..., N, n)``.

A test shows the two agree to 1e-12.

This module runs on the testbed: numpy, and filterpy inside :class:`KalmanBank`.
"""

from __future__ import annotations

import sys
import types
from typing import Any, NamedTuple

import numpy as np

from .model import LTIModel, SteadyState
from .validation import as_float_array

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


def _kalman_filter_class() -> Any:
    """filterpy's ``KalmanFilter`` class, loaded without the rest of filterpy where possible.

    ``import filterpy.kalman`` runs every filterpy subpackage, which imports
    scipy.stats, scipy.optimize and scipy.ndimage: about a second of a dry
    run, for a class that needs numpy alone. So filterpy's own
    ``kalman/kalman_filter.py`` is executed as a module of its own, with
    ``filterpy.common``'s helpers loaded from their file and ``logpdf`` (used
    only by the likelihood properties) imported from ``filterpy.stats`` on its
    first call. The stand-ins exist in ``sys.modules`` only while that file
    runs, so a later ``import filterpy`` is the real one. Where filterpy is
    already imported, or its files are not laid out as expected, the class
    comes from ``filterpy.kalman`` as usual.
    """
    import importlib.util

    if "filterpy.kalman" not in sys.modules:
        try:
            return _load_kalman_filter(importlib.util)
        except Exception:  # noqa: BLE001 - any surprise in the layout: the ordinary import below
            pass
    from filterpy.kalman import KalmanFilter

    return KalmanFilter


def _load_kalman_filter(util: Any) -> Any:
    spec = util.find_spec("filterpy")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("filterpy")
    from pathlib import Path

    root = Path(next(iter(spec.submodule_search_locations)))

    def load(name: str, path: Path) -> types.ModuleType:
        file_spec = util.spec_from_file_location(name, path)
        if file_spec is None or file_spec.loader is None:
            raise ImportError(str(path))
        module = util.module_from_spec(file_spec)
        file_spec.loader.exec_module(module)
        return module

    def logpdf(*args: Any, **kwargs: Any) -> Any:
        from filterpy.stats import logpdf as real

        return real(*args, **kwargs)

    helpers = load("_resilient_filterpy_helpers", root / "common" / "helpers.py")
    stand_ins = {
        "filterpy": types.ModuleType("filterpy"),
        "filterpy.stats": types.ModuleType("filterpy.stats"),
        "filterpy.common": types.ModuleType("filterpy.common"),
    }
    stand_ins["filterpy"].__path__ = []
    stand_ins["filterpy.stats"].logpdf = logpdf  # type: ignore[attr-defined]
    stand_ins["filterpy.common"].pretty_str = helpers.pretty_str  # type: ignore[attr-defined]
    stand_ins["filterpy.common"].reshape_z = helpers.reshape_z  # type: ignore[attr-defined]
    saved = {name: sys.modules.get(name) for name in stand_ins}
    if any(module is not None for module in saved.values()):
        raise ImportError("filterpy is partly imported")
    sys.modules.update(stand_ins)
    try:
        module = load("_resilient_filterpy_kalman_filter", root / "kalman" / "kalman_filter.py")
    finally:
        for name in stand_ins:
            sys.modules.pop(name, None)
    return module.KalmanFilter


class KalmanBank:
    """The steady-state Kalman filters of a team as one :class:`filterpy.kalman.KalmanFilter` (the per-script form).

    The team's states are stacked, robot after robot (``x = [x_0; x_1; ...]``,
    ``N n`` entries), and the filter's matrices are block diagonal
    (``F = I_N kron A``, likewise ``B``, ``H``, ``Q``, ``R``, ``P``, ``K``,
    ``S``): one filterpy filter steps every robot at once, and each robot's
    numbers are those of a filter of its own (the off-diagonal blocks add
    exact zeros).

    Parameters
    ----------
    model : LTIModel
    x0 : array_like, shape (N, n)
        Initial estimates (m), taken as ``x+_{-1}``: the first :meth:`step`
        predicts from them with ``u_prev``.

    Attributes
    ----------
    filter : filterpy.kalman.KalmanFilter
        The stacked filter (``dim_x = N n``), holding the DARE solution: ``K``
        the steady gain, ``P`` the a posteriori and ``S`` the residual
        covariance, block by block. Each step runs filterpy's
        ``predict_steadystate`` / ``update_steadystate`` (the estimate moves,
        ``K`` and ``P`` stay: the gain is constant, and a skipped update cannot
        grow ``P``).
    x_post : ndarray, shape (N, n)
        Current estimates.
    """

    def __init__(self, model: LTIModel, x0: np.ndarray):
        KalmanFilter = _kalman_filter_class()
        self.model = _check_model(model)
        x0 = as_float_array("x0", x0, shape=(None, model.n))
        n_robots = x0.shape[0]
        if n_robots < 1:
            raise ValueError(f"x0: expected at least one robot, got shape {x0.shape}")
        self.steady = model.steady_state()
        eye = np.eye(n_robots)
        kf = KalmanFilter(dim_x=n_robots * model.n, dim_z=n_robots * model.m, dim_u=n_robots * model.p)
        kf.F = np.kron(eye, model.A)
        kf.B = np.kron(eye, model.B)
        kf.H = np.kron(eye, model.C)
        kf.Q = np.kron(eye, model.Q)
        kf.R = np.kron(eye, model.R)
        kf.P = np.kron(eye, self.steady.P_post)
        kf.K = np.kron(eye, self.steady.K)
        kf.S = np.kron(eye, self.steady.S)
        kf.x = x0.reshape(-1, 1).copy()
        self.filter = kf
        self._n_robots = n_robots

    @property
    def n_robots(self) -> int:
        """N."""
        return self._n_robots

    @property
    def x_post(self) -> np.ndarray:
        """Current estimates ``(N, n)`` (m)."""
        return self.filter.x.reshape(self._n_robots, self.model.n).copy()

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
        N = self._n_robots
        y = as_float_array("y", y, shape=(N, m.m))
        u_prev = as_float_array("u_prev", u_prev, shape=(N, m.p))
        stale = _check_stale(stale, (N,))
        return self.step_unchecked(y, u_prev, stale)

    def step_unchecked(self, y: np.ndarray, u_prev: np.ndarray, stale: np.ndarray | None) -> Innovation:
        """:meth:`step` on checked arguments: float64 ``y`` (N, m), ``u_prev`` (N, p), bool ``stale`` (N,) or None."""
        m = self.model
        N = self._n_robots
        kf = self.filter
        kf.predict_steadystate(u=u_prev.reshape(-1, 1))
        x_prior = kf.x.reshape(N, m.n).copy()
        z = y.reshape(-1, 1)
        r = (z - kf.H @ kf.x).reshape(N, m.m)
        if stale is not None and stale.any():
            # A stale robot's measurement is replaced by its prediction: its innovation is exactly zero,
            # so the update leaves its estimate where the prediction put it (x+ = x-).
            z = z.copy()
            z.reshape(N, m.m)[stale] = (kf.H @ kf.x).reshape(N, m.m)[stale]
        kf.update_steadystate(z)
        return Innovation(x_prior=x_prior, r=r, x_post=kf.x.reshape(N, m.n).copy())
