"""The per-script loop on the model plant: one run, the stateful :class:`resilient.team.Team`, one step at a time.

Every step, as an experiment script does it (``experiments/_common.py``, where
the Robotarium is the plant): the true positions go through the sensor layer
(:func:`resilient.sensing.measure`) and the attack layer
(:func:`resilient.attacks.attack_measurements`), the team steps
(``Team.step``, filterpy's Kalman bank) with the velocity the plant applied
the step before, the actuator attack acts on its command
(:func:`resilient.attacks.attack_commands`), and the plant moves. Here the
plant is the paper's single integrator ``x+ = A x + B u_a (+ w)``, the one of
the batched :func:`resilient.team.simulate`: with the same generator the two
give the same run (up to the 1e-12 agreement of the two Kalman filters).

Used by the sweep's replay (``resilient replay``), ``bench/team.py`` and the
tests that compare the per-script path with the batched one. This module runs
only here (the testbed runs the Robotarium loop of the scripts).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .attacks import AttackPlan, AttackSchedule, attack_commands, attack_measurements, init_attack_state
from .sensing import measure
from .streams import Streams
from .team import Team, TeamConfig

__all__ = ["run_model_loop"]


def run_model_loop(
    team_config: TeamConfig,
    x0: np.ndarray,
    attacks: AttackSchedule | AttackPlan,
    rng: np.random.Generator | Streams,
    steps: int,
) -> dict[str, Any]:
    """Run one single-integrator run for ``steps`` steps with the per-script ``Team``.

    Parameters
    ----------
    team_config : TeamConfig
        With the run's defence.
    x0 : numpy.ndarray, shape (N, 2)
        Initial true positions (m), also the initial estimates.
    attacks : AttackSchedule or AttackPlan
        The run's attacks (a schedule is compiled at ``team_config.dt``); a single-run plan.
    rng : numpy.random.Generator or Streams
        The run's generator (e.g. :func:`resilient.sweep.run_generators` ``["simulation"]``).
    steps : int
        Steps to run (e.g. the batched run's ``end_step``).

    Returns
    -------
    dict of str to numpy.ndarray
        ``Team.log()`` (keys of the log schema, ``x`` the true positions at the
        start of each step) plus ``poses (K, N, 3)`` (the SI point with heading 0:
        the plant of the paper's simulations has none).
    """
    if not isinstance(team_config, TeamConfig):
        raise TypeError(f"team_config: expected a TeamConfig, got {type(team_config).__name__}")
    cfg = team_config
    model = cfg.model
    x = np.array(x0, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != model.n:
        raise ValueError(f"x0: expected shape (N, {model.n}), got {x.shape}")
    n = x.shape[0]
    plan = attacks.compile(n, cfg.dt) if isinstance(attacks, AttackSchedule) else attacks
    if not isinstance(plan, AttackPlan) or plan.batch_shape != ():
        raise TypeError("attacks: expected an AttackSchedule or a single-run AttackPlan")
    streams = rng if isinstance(rng, Streams) else Streams(rng)
    team = Team(cfg, n, x, streams)
    atk = init_attack_state(plan, model.m, model.p)
    chol_q = np.linalg.cholesky(model.Q)
    u_a = np.zeros((n, model.p))  # the applied command of the previous step (DoS may repeat an old one)
    for k in range(int(steps)):
        y = measure(x, model, streams)
        y_a, stale, atk = attack_measurements(plan, k, y, atk, streams)
        u = team.step(y_a, stale, x, u_applied=u_a)
        u_a, atk = attack_commands(plan, k, u, atk, stale)
        x = x @ model.A.T + u_a @ model.B.T
        if cfg.process_noise:
            x = x + streams.normal("process", (n, model.n)) @ chol_q.T
    log = team.log()
    log["poses"] = np.concatenate([log["x"], np.zeros(log["x"].shape[:-1] + (1,))], axis=-1)
    return log
