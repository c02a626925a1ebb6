"""The per-script loop: one run of the stateful :class:`resilient.method.team.Team` against a Robotarium-like object.

This is the loop the experiment scripts run on the testbed (through
``experiments/_common.py``, which ``resilient bundle`` embeds with this
module), and the one the sweep's replay, ``bench/team.py`` and the tests run
on the single-integrator plant of :mod:`resilient.simulation.plant`. Every step

1. ``get_poses`` through the sensor layer (measurement noise) and the attack
   layer (deception bias / DoS stale sample) of :mod:`resilient.method.wrappers`;
2. the team steps (``Team.step``: Kalman filters, detectors, flags,
   supervisor, protocols) on the SI points of those poses, with the true SI
   points (for the physical layer) and the SI velocity the robots applied the
   step before;
3. its SI velocities are mapped to the robots' commands and handed to the
   attack layer as the *nominal* command (``AttackLayer(...,
   commands="nominal")``): the layer applies the actuator attack (DoS: stale
   command), then the certificate on the true poses, once, on exactly what
   the robots execute;
4. ``step``.

The maps between the team's single-integrator points and the robots' poses
and commands, and the certificate, are the caller's
(:class:`~resilient.method.plant_maps.PlantMaps`): the rps transformations and
barrier certificate in a script (``plant_maps.robotarium_maps``), the identity
on the single-integrator plant (``plant_maps.identity_maps``). The loop itself needs only the V2 calls
``get_poses``, ``set_velocities``, ``step`` and ``number_of_robots``.

This module runs on the testbed: standard library, numpy and
:mod:`resilient` only (rps is the caller's).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from .attacks.plan import AttackPlan
from .attacks.schedule import AttackSchedule
from .plant_maps import PlantMaps
from .streams import Streams
from .team import Team
from .team_step import TeamConfig
from .wrappers import AttackLayer, SensorLayer

__all__ = ["run_script_loop"]

def _streams_of(rng: np.random.Generator | Streams) -> tuple[Any, Any, Any]:
    if isinstance(rng, Streams):
        if rng.batch is not None:
            raise ValueError(f"rng: expected a single-run Streams, got a batch of {rng.batch}")
        return rng, rng, rng
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected a numpy.random.Generator or a Streams, got {type(rng).__name__}")
    # One child generator per stochastic layer: the numbers of one do not shift when another changes.
    sensor, attack, team = rng.spawn(3)
    return sensor, attack, team


def _log(team: Team, true_poses: list[np.ndarray]) -> dict[str, np.ndarray]:
    log = team.log()
    k = log["t"].shape[0]  # steps the team completed; a pose read before an interruption is dropped
    log["poses"] = np.stack(true_poses[:k]) if k else np.zeros((0, team.n_robots, 3))
    return log


def run_script_loop(
    r: Any,
    team_config: TeamConfig,
    attacks: AttackSchedule | AttackPlan,
    initial_conditions: np.ndarray,
    steps: int,
    rng: np.random.Generator | Streams,
    maps: PlantMaps,
    *,
    on_stop: Callable[[dict[str, np.ndarray]], Any] | None = None,
) -> dict[str, np.ndarray]:
    """Run the team on ``r`` for ``steps`` steps and return the run's log arrays.

    Parameters
    ----------
    r : Robotarium-like
        The testbed's (or our) Robotarium, or :class:`resilient.simulation.plant.ModelPlant`; created with
        ``initial_conditions``, no ``get_poses`` called yet.
    team_config : TeamConfig
        With the run's defence.
    attacks : AttackSchedule or AttackPlan
        The run's attacks (0-based robot ids); a schedule is compiled at ``r.TIME_STEP``.
    initial_conditions : numpy.ndarray, shape (3, N)
        The poses ``r`` starts from; their SI points are the team's initial estimates.
    steps : int
        Control steps to run.
    rng : numpy.random.Generator or Streams
        A Generator (a script's way) is spawned into three children, for the sensor layer, the
        attack layer and the team, in that order. A single-run :class:`Streams` is shared by the
        three (the way :func:`resilient.simulation.batched.simulate` draws a run: the replay of a sweep run).
    maps : PlantMaps
        The transformations and the certificate (``plant_maps.identity_maps()`` for the SI plant).
    on_stop : callable, optional
        Called with the log of the steps done when the loop stops on an exception (which is then
        re-raised): the steps done are data too.

    Returns
    -------
    dict of str to numpy.ndarray
        ``Team.log()`` (keys of the log schema; ``x`` the true SI points at the start of each step)
        plus ``poses (K, N, 3)``, the true poses read at the start of each step.
    """
    if not isinstance(team_config, TeamConfig):
        raise TypeError(f"team_config: expected a TeamConfig, got {type(team_config).__name__}")
    if not isinstance(maps, PlantMaps):
        raise TypeError(f"maps: expected a PlantMaps, got {type(maps).__name__}")
    n = int(r.number_of_robots)
    g_sensor, g_attack, g_team = _streams_of(rng)
    env = AttackLayer(
        SensorLayer(r, team_config.model, g_sensor), attacks, g_attack, safety=maps.safety, commands="nominal"
    )
    x0 = maps.uni_to_si_states(np.asarray(initial_conditions, dtype=float)).T
    team = Team(team_config, n, x0, g_team)
    ids = np.arange(n)
    true_poses: list[np.ndarray] = []
    try:
        for _ in range(int(steps)):
            poses = env.get_poses()  # what the robots' software sees: noisy, possibly attacked
            physical = env.physical_poses  # where the bodies are: for the certificate and the radio channel
            true_poses.append(physical.T.copy())
            # The filter predicts with what the wheels were told last step (certified, maybe stale),
            # mapped to the SI point: not the nominal command, which the certificate may have changed.
            u_applied = maps.uni_to_si_dyn(env.executed_command, physical).T
            x_true = maps.uni_to_si_states(physical).T
            u = team.step(maps.uni_to_si_states(poses).T, env.stale, x_true, u_applied=u_applied)
            env.set_velocities(ids, maps.si_to_uni_dyn(u.T, poses))  # nominal: the layer certifies it
            env.step()
    except BaseException:
        if on_stop is not None:
            try:
                on_stop(_log(team, true_poses))
            except Exception as exc:  # pragma: no cover - reporting only
                warnings.warn(f"the partial log could not be saved: {exc}", RuntimeWarning, stacklevel=2)
        raise
    return _log(team, true_poses)
