"""One sweep run through the per-script path: :class:`resilient.team.Team`, one step at a time.

Private helper of :mod:`resilient.sweep`, used by ``resilient replay`` (a
full log of the run in the :mod:`resilient.logs` schema, with every detector
statistic) and by ``bench/sweep.py`` (the one-at-a-time reference the
batched path is compared with). The loop is the one an experiment script
runs - sensor layer, attack layer, the stateful ``Team`` (filterpy's Kalman
bank), actuator attack, plant - with the run's own seed, so its numbers are
those of the batched run up to the 1e-12 agreement of the two Kalman filters.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["run_script"]


def run_script(
    team_config: Any,
    x0: np.ndarray,
    schedule: Any,
    rng: np.random.Generator,
    steps: int,
) -> dict[str, np.ndarray]:
    """Run one single-integrator run for ``steps`` steps with the per-script ``Team``.

    Parameters
    ----------
    team_config : resilient.team.TeamConfig
        With the run's defence.
    x0 : numpy.ndarray, shape (N, 2)
        Initial true positions (m), also the initial estimates.
    schedule : resilient.attacks.AttackSchedule
    rng : numpy.random.Generator
        The run's ``"simulation"`` generator (:func:`resilient.sweep.run_generators`).
    steps : int
        Steps to run (the batched run's ``end_step``).

    Returns
    -------
    dict of str to numpy.ndarray
        ``Team.log()`` (keys of the log schema, ``x`` the true positions)
        plus ``poses (K, N, 3)`` (the SI point with heading 0: the plant of
        the paper's simulations has none).
    """
    from .attacks import attack_commands, attack_measurements, init_attack_state
    from .sensing import measure
    from .streams import Streams
    from .team import Team

    cfg = team_config
    model = cfg.model
    n = x0.shape[0]
    streams = Streams(rng)
    team = Team(cfg, n, x0, streams)
    plan = schedule.compile(n, cfg.dt)
    atk = init_attack_state(plan, model.m, model.p)
    chol_q = np.linalg.cholesky(model.Q)
    x = np.array(x0, dtype=np.float64)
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

