"""The paper's single-integrator plant as a Robotarium-like object, and one run of the per-script loop on it.

:class:`ModelPlant` answers the V2 calls the per-script loop makes
(``get_poses``, ``set_velocities``, ``step``, ``debug``,
``number_of_robots``, ``TIME_STEP``) with the plant of the batched
:func:`resilient.simulation.batched.simulate`: ``x+ = A x + B u (+ w)`` per robot, no
heading, no certificate. :func:`run_model_loop` runs
:func:`resilient.method.script_loop.run_script_loop`, the loop the experiment scripts
run, on it; drawn from one run's :class:`~resilient.method.streams.Streams` it gives
the run ``simulate`` gives (up to the 1e-12 agreement of the two Kalman
filters).

Used by the sweep's replay (``resilient replay``), ``bench/team.py``,
``bench/sweep.py`` and the tests that compare the per-script path with the
batched one. Runs only here (on the testbed the plant is the Robotarium).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from resilient.method.attacks.plan import AttackPlan
from resilient.method.attacks.schedule import AttackSchedule
from resilient.method.model import LTIModel
from resilient.method.plant_maps import identity_maps
from resilient.method.script_loop import run_script_loop
from resilient.method.streams import Streams
from resilient.method.team_step import TeamConfig
from resilient.method.validation import as_float_array

__all__ = ["ModelPlant", "run_model_loop"]


class ModelPlant:
    """A Robotarium-like single-integrator plant: poses ``[x; y; 0]``, commands are SI velocities.

    Parameters
    ----------
    model : LTIModel
        Its ``A``, ``B`` (and ``Q`` with ``process_noise``); planar (``n = p = 2``).
    x0 : numpy.ndarray, shape (N, 2)
        Initial positions (m).
    dt : float
        ``TIME_STEP`` (s), the model's sampling time.
    streams : Streams, optional
        Draws ``normal("process", (N, 2))`` every step when ``process_noise``.
    process_noise : bool
        Add ``w ~ N(0, Q)`` after every step.
    """

    def __init__(
        self,
        model: LTIModel,
        x0: np.ndarray,
        dt: float,
        streams: Streams | None = None,
        *,
        process_noise: bool = False,
    ):
        if not isinstance(model, LTIModel):
            raise TypeError(f"model: expected an LTIModel, got {type(model).__name__}")
        if model.n != 2 or model.p != 2:
            raise ValueError(f"model: expected a planar model (n = p = 2), got n = {model.n}, p = {model.p}")
        x = as_float_array("x0", x0, ndim=2).copy()
        if x.shape[1] != 2:
            raise ValueError(f"x0: expected shape (N, 2), got {x.shape}")
        if process_noise and not isinstance(streams, Streams):
            raise TypeError("streams: process_noise=True draws from a Streams, got None")
        self.model = model
        self.TIME_STEP = float(dt)
        self._x = x
        self._u = np.zeros_like(x)
        self._streams = streams
        self._process_noise = bool(process_noise)
        self._chol_q = np.linalg.cholesky(model.Q) if process_noise else None

    @property
    def number_of_robots(self) -> int:
        """N."""
        return int(self._x.shape[0])

    @property
    def initial_conditions(self) -> np.ndarray:
        """``3 x N`` poses of the current positions with heading 0 (the start, before any step)."""
        return self.get_poses()

    def get_poses(self) -> np.ndarray:
        """``3 x N`` poses ``[x; y; 0]`` (m, m, rad)."""
        return np.concatenate([self._x.T, np.zeros((1, self.number_of_robots))])

    def set_velocities(self, ids: Any, velocities: np.ndarray) -> None:
        """Set the SI velocities ``2 x len(ids)`` (m/s) of robots ``ids`` for the next step."""
        idx = np.arange(self.number_of_robots)[np.asarray(ids, dtype=np.intp).ravel()]
        vel = as_float_array("velocities", velocities, ndim=2)
        if vel.shape != (2, idx.size):
            raise ValueError(f"velocities: expected shape (2, {idx.size}) for {idx.size} ids, got {vel.shape}")
        self._u[idx] = vel.T

    def step(self) -> None:
        """Advance one ``TIME_STEP``: ``x <- x A^T + u B^T (+ w)``."""
        x = self._x @ self.model.A.T + self._u @ self.model.B.T
        if self._process_noise:
            assert self._streams is not None and self._chol_q is not None  # checked in __init__
            x = x + self._streams.normal("process", x.shape) @ self._chol_q.T
        self._x = x

    def debug(self) -> None:
        """Nothing to report (the Robotarium's end-of-script check has no counterpart here)."""


def run_model_loop(
    team_config: TeamConfig,
    x0: np.ndarray,
    attacks: AttackSchedule | AttackPlan,
    rng: np.random.Generator | Streams,
    steps: int,
) -> dict[str, Any]:
    """Run one single-integrator run for ``steps`` steps through the per-script loop.

    Parameters
    ----------
    team_config : TeamConfig
        With the run's defence.
    x0 : numpy.ndarray, shape (N, 2)
        Initial true positions (m), also the initial estimates.
    attacks : AttackSchedule or AttackPlan
        The run's attacks (a schedule is compiled at ``team_config.dt``); a single-run plan.
    rng : numpy.random.Generator or Streams
        The run's generator (e.g. :func:`resilient.sweep.grid.run_generators` ``["simulation"]``); its
        named streams are shared by the sensor, the attacks, the team and the plant, as in ``simulate``.
    steps : int
        Steps to run (e.g. the batched run's ``end_step``).

    Returns
    -------
    dict of str to numpy.ndarray
        :func:`resilient.method.script_loop.run_script_loop`'s log: ``Team.log()`` plus ``poses (K, N, 3)``
        (the SI point with heading 0: the plant of the paper's simulations has none).
    """
    if not isinstance(team_config, TeamConfig):
        raise TypeError(f"team_config: expected a TeamConfig, got {type(team_config).__name__}")
    cfg = team_config
    x = as_float_array("x0", x0, ndim=2)
    if x.shape[1] != cfg.model.n:
        raise ValueError(f"x0: expected shape (N, {cfg.model.n}), got {x.shape}")
    n = x.shape[0]
    plan = attacks.compile(n, cfg.dt) if isinstance(attacks, AttackSchedule) else attacks
    if not isinstance(plan, AttackPlan) or plan.batch_shape != ():
        raise TypeError("attacks: expected an AttackSchedule or a single-run AttackPlan")
    streams = rng if isinstance(rng, Streams) else Streams(rng)
    plant = ModelPlant(cfg.model, x, cfg.dt, streams, process_noise=cfg.process_noise)
    return run_script_loop(plant, cfg, plan, plant.initial_conditions, steps, streams, identity_maps())
