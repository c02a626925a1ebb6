"""The team of one run for an experiment script (:class:`Team`).

:class:`Team` is the stateful form of the team step for experiment scripts:
filterpy's KalmanBank for the estimates, the same step as the batched path
(:func:`resilient.method.team_step.team_step_kernel`) for the rest. Its
configuration, :class:`~resilient.method.team_step.TeamConfig`, lives with
the step.

This module runs on the testbed: standard library, numpy, the method's
modules and filterpy.
"""

from __future__ import annotations

import numpy as np

from . import host_kernels
from .metrics import phi
from .streams import Streams
from .team_step import (
    StepRecord,
    TeamConfig,
    check_team_config,
    init_team_state,
    team_step_kernel,
)
from .validation import as_float_array, check_int

__all__ = ["Team"]


_LOG_FIELDS = (
    "x_hat",
    "residual",
    "u",
    "cusum",
    "bernoulli",
    "doa",
    "glr",
    "alarm_deception",
    "alarm_dos",
    "flag",
    "mode",
)


class Team:
    """The team of one run, stateful, for an experiment script.

    Parameters
    ----------
    config : TeamConfig
    n_robots : int
    x0 : array_like, shape (N, 2)
        Initial estimates (m), e.g. the SI points of the initial poses.
    rng : numpy.random.Generator or Streams
        Randomness of the physical layer (streams ``"doa"``, ``"rss"``,
        ``"packet_loss"``); pass the run's :class:`Streams` to share it with
        the sensor and attack layers.

    Notes
    -----
    Estimation uses filterpy's :class:`resilient.method.estimation.KalmanBank`; every
    other piece is :func:`team_step`, the code the batched :func:`simulate` runs.
    The DoA rows are the ones a host lent when the team was built
    (:mod:`resilient.method.host_kernels`; the numpy search otherwise), with
    the same numbers either way.
    """

    def __init__(self, config: TeamConfig, n_robots: int, x0: np.ndarray, rng: np.random.Generator | Streams):
        from .estimation import KalmanBank

        self.config = check_team_config(config)
        n = check_int("n_robots", n_robots, low=1)
        x0 = as_float_array("x0", x0, shape=(n, 2))
        if isinstance(rng, Streams):
            if rng.batch is not None:
                raise ValueError(f"rng: expected a single-run Streams, got a batch of {rng.batch}")
            self.streams = rng
        else:
            self.streams = Streams(rng)
        self.state = init_team_state(config, x0)
        self.bank = KalmanBank(config.model, x0)
        # A host's compiled DoA rows, fixed at construction (same numbers as numpy's; host_kernels).
        self._doa_rows = host_kernels.doa_rows()
        self._records: list[StepRecord] = []
        self._inputs: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    @property
    def n_robots(self) -> int:
        """N."""
        return int(self.state.x_post.shape[0])

    @property
    def modes(self) -> np.ndarray:
        """Modes of the last step ``(N,)`` int8 (zeros before the first step)."""
        return self._records[-1].mode if self._records else np.zeros(self.n_robots, np.int8)

    def step(
        self, y_a: np.ndarray, stale: np.ndarray, x_true: np.ndarray, u_applied: np.ndarray | None = None
    ) -> np.ndarray:
        """Advance one step.

        Parameters
        ----------
        y_a : array_like, shape (N, 2)
            Samples from the attack layer (m).
        stale : array_like of bool, shape (N,)
        x_true : array_like, shape (N, 2)
            True SI points (physical layer only).
        u_applied : array_like, shape (N, 2), optional
            The single-integrator velocity each robot actually applied since
            the previous step (m/s): the previous command after the actuator
            attack and, behind the barrier certificate, the certified unicycle
            command mapped back to the SI point (``uni_to_si``, or the SI
            point's displacement over the step divided by ``dt``). The filter
            predicts with it. Default: the velocity this object returned at
            the previous step (zero at the first), right only when nothing
            between the team and the wheels changes the command; behind the
            certificate, predicting with the command raises the false-alarm
            rate (measured in docs/detection.md).

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            Commanded SI velocities (m/s).
        """
        n = self.n_robots
        y_a = as_float_array("y_a", y_a, shape=(n, 2))
        x_true = as_float_array("x_true", x_true, shape=(n, 2))
        stale = np.asarray(stale)
        if stale.dtype != np.bool_ or stale.shape != (n,):
            raise ValueError(f"stale: expected a bool array of shape ({n},), got {stale.dtype} {stale.shape}")
        if u_applied is not None:
            u_applied = as_float_array("u_applied", u_applied, shape=(n, 2))
            self.state = self.state._replace(u_prev=u_applied.copy())
        # The arguments are checked above and the state and streams are this object's own: the
        # filter and the kernel run without checking them again (team_step would repeat every check).
        inn = self.bank.step_unchecked(y_a, self.state.u_prev, stale)
        u, self.state, rec = team_step_kernel(
            self.config, self.state, y_a, stale, x_true, self.streams, inn, self._doa_rows
        )
        self._records.append(rec)
        self._inputs.append((y_a.copy(), stale.copy(), x_true.copy()))
        return u.copy()

    def log(self) -> dict[str, np.ndarray]:
        """Everything logged so far, stacked over steps (keys of the ``.npz`` log schema).

        Returns
        -------
        dict of str to numpy.ndarray
            ``t (K,)``, ``x``, ``y``, ``x_hat``, ``residual``, ``u`` ``(K, N, 2)``;
            ``stale``, ``cusum``, ``bernoulli``, ``doa``, ``glr``, ``alarm_deception``,
            ``alarm_dos``, ``flag``, ``mode``, ``phi`` ``(K, N)``; ``extra_phi_mean (K,)``
            (the team mean of ``phi``, an ``extra_`` key of the schema);
            ``threshold_cusum``, ``threshold_bernoulli``, ``threshold_doa``,
            ``threshold_glr`` scalars.
        """
        n = self.n_robots
        k = len(self._records)
        out: dict[str, np.ndarray] = {"t": np.arange(k) * self.config.dt}
        if k == 0:
            for name in ("x", "y", "x_hat", "residual", "u"):
                out[name] = np.zeros((0, n, 2))
            for name in ("cusum", "bernoulli", "doa", "glr", "phi"):
                out[name] = np.zeros((0, n))
            for name in ("stale", "alarm_deception", "alarm_dos"):
                out[name] = np.zeros((0, n), bool)
            out["flag"] = np.zeros((0, n), np.int8)
            out["mode"] = np.zeros((0, n), np.int8)
            out["extra_phi_mean"] = np.zeros(0)
        else:
            out["x"] = np.stack([i[2] for i in self._inputs])
            out["y"] = np.stack([i[0] for i in self._inputs])
            out["stale"] = np.stack([i[1] for i in self._inputs])
            for name in _LOG_FIELDS:
                out[name] = np.stack([getattr(r, name) for r in self._records])
            out["phi"] = phi(out["x_hat"], out["x"])
            out["extra_phi_mean"] = out["phi"].mean(axis=-1)
        last = self._records[-1] if self._records else None
        det = self.config.detection
        out["threshold_cusum"] = np.array(last.tau if last else det.cusum_threshold)
        out["threshold_bernoulli"] = np.array(last.h if last else det.bernoulli_threshold)
        out["threshold_doa"] = np.array(last.tau_doa if last else det.doa_threshold)
        out["threshold_glr"] = np.array(last.h_glr if last else det.glr_threshold)
        return out
