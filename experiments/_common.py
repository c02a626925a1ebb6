"""What the five experiment scripts share (a companion module): initial conditions, run-time parameters, the loop.

Each script of ``experiments/`` creates its Robotarium (8 robots, fixed
initial conditions), states its attack schedule and defence, runs the loop,
then ``r.debug()``. ``deception.py`` writes its loop out (the tutorial's
form, docs/tutorial.md) and saves its log with :func:`save_log`; the other
four call :func:`run_experiment`, which runs
:func:`resilient.method.script_loop.run_script_loop` (the per-script loop: sensor and
attack layers, the team, the attack layer's certified commands, ``step``) on
the Robotarium with :func:`robotarium_maps`: the rps SI <-> unicycle
transformations at a projection distance of 5 cm, and as the certificate of
every executed command the unicycle barrier certificate *with boundary* on
the true poses followed by the wheel-speed scaling of
:func:`limit_wheel_speeds` (once per step, on exactly what the robots
execute: no attack bypasses the certificate, and no step pays for two). At
the end it writes a log (:mod:`resilient.method.log_writer`, ``np.savez``) in the working
directory, which on the testbed comes back as the experiment's data file.

Run-time parameters, read from the environment so that the *same file* runs
here and on the testbed (where they are unset and the defaults apply):

``RESILIENT_DURATION_S``
    Length of the experiment after start-up (s); default 60, at most 900
    (the testbed's limit). Tests shorten runs with it.
``RESILIENT_SEED``
    Seed of the run's random numbers (measurement noise, attack draws,
    physical layer); default 1. ``resilient run --seed S`` sets it.

Nothing here is specific to our simulator: it uses only the V2 API of
``rps`` (the testbed's own works), numpy, and :mod:`resilient` (which
``resilient bundle`` embeds with this module into one main file).
"""

from __future__ import annotations

import functools
import os
import random
from typing import Any

import numpy as np

from resilient.method import log_writer
from resilient.method.attacks.schedule import AttackSchedule
from resilient.method.consensus_radius import consensus_radius
from resilient.method.plant_maps import PROJECTION_DISTANCE_M, robotarium_maps
from resilient.method.script_loop import run_script_loop
from resilient.method.team import Team
from resilient.method.team_step import TeamConfig

__all__ = [
    "N_ROBOTS",
    "INITIAL_CONDITIONS",
    "DEFAULT_DURATION_S",
    "DEFAULT_SEED",
    "duration_s",
    "seed",
    "steps",
    "team_config",
    "save_log",
    "run_experiment",
]

N_ROBOTS = 8
# Initial poses of every experiment [x; y; theta] (m, m, rad): positions from
# resilient.method.scenarios.experiment_initial_positions(seed=2021) (every robot within 0.8 m of
# another, 0.3 m apart, 0.3 m inside the arena), headings towards their centroid.
INITIAL_CONDITIONS = np.array(
    [
        [0.781, 0.371, -0.688, -0.963, -0.119, -0.206, -0.634, -1.078],
        [0.418, 0.235, -0.669, -0.528, -0.032, -0.540, -0.014, 0.303],
        [-2.699, -2.684, 0.990, 0.581, -2.794, 1.820, -0.275, -0.491],
    ]
)
DEFAULT_DURATION_S = 60.0
DEFAULT_SEED = 1
_MAX_DURATION_S = 900.0


def duration_s() -> float:
    """Experiment length (s): ``RESILIENT_DURATION_S`` if set, else 60; must be in (0, 900]."""
    raw = os.environ.get("RESILIENT_DURATION_S", "").strip()
    if not raw:
        return DEFAULT_DURATION_S
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"RESILIENT_DURATION_S: expected a number of seconds, got {raw!r}") from None
    if not 0.0 < value <= _MAX_DURATION_S:
        raise ValueError(f"RESILIENT_DURATION_S: expected a duration in (0, {_MAX_DURATION_S:.0f}] s, got {value}")
    return value


def seed() -> int:
    """Seed of the run: ``RESILIENT_SEED`` if set, else 1; a non-negative int."""
    raw = os.environ.get("RESILIENT_SEED", "").strip()
    if not raw:
        return DEFAULT_SEED
    try:
        value = int(raw)
    except ValueError:
        raise ValueError(f"RESILIENT_SEED: expected a non-negative integer, got {raw!r}") from None
    if value < 0:
        raise ValueError(f"RESILIENT_SEED: expected a non-negative integer, got {value}")
    return value


# The Robotarium's start-up draws its charger poses from Python's random and its waypoints and sensor
# noise from np.random, as the official simulator's does: seeded here, before the script builds its
# Robotarium, so that a run (start-up included) is reproducible from its seed.
random.seed(seed())
np.random.seed(seed())


def _save(
    arrays: dict, schedule: AttackSchedule, team_config: TeamConfig, meta: dict, path: str, *, complete: bool
) -> Any:
    """Write the log of the steps done (``meta["complete"]`` says whether the run finished)."""
    arrays = dict(arrays)
    poses = arrays.pop("poses")
    meta = {**meta, "complete": complete}
    return log_writer.save_log(path, log_writer.run_log_arrays(arrays, poses, schedule, team_config, meta))


def steps(r: Any) -> int:
    """Control steps of the experiment on ``r``: :func:`duration_s` at ``r.TIME_STEP``."""
    return int(round(duration_s() / float(r.TIME_STEP)))


def team_config(defence: str, r: Any) -> TeamConfig:
    """The team of every experiment: ``defence``, ``r``'s time step, the centroid criterion (collision avoidance on)."""
    return TeamConfig(defence=defence, dt=float(r.TIME_STEP), criterion="centroid")


def _meta(r: Any, scenario: str, defence: str, initial_conditions: np.ndarray, run_seed: int, duration: float) -> dict:
    return {
        "scenario": scenario,
        "seed": run_seed,
        "defence": defence,
        "n_robots": int(r.number_of_robots),
        "dt": float(r.TIME_STEP),
        "duration_s": duration,
        "complete": False,  # set when the log is written
        "collision_avoidance": True,
        "consensus_criterion": "centroid",
        "consensus_radius_m": consensus_radius(int(r.number_of_robots), "centroid"),
        "projection_distance_m": PROJECTION_DISTANCE_M,
        "initial_conditions": np.asarray(initial_conditions, dtype=float).tolist(),
    }


def save_log(
    r: Any, team: Team, true_poses: list, *, scenario: str, schedule: AttackSchedule, initial_conditions: np.ndarray
) -> str:
    """Write ``<scenario>_log.npz`` in the working directory from a script's own loop; return its path.

    ``true_poses`` holds the ``3 x N`` true poses read at each step (``r.physical_poses``);
    only the steps the team completed are kept, and the log says whether all
    :func:`steps` were done (``meta["complete"]``): a run stopped early keeps its data.
    """
    arrays = team.log()
    done = arrays["t"].shape[0]
    poses = [np.asarray(p, dtype=float).T for p in true_poses[:done]]
    arrays["poses"] = np.stack(poses) if poses else np.zeros((0, team.n_robots, 3))
    meta = _meta(r, scenario, team.config.defence, initial_conditions, seed(), duration_s())
    path = os.path.join(os.getcwd(), f"{scenario}_log.npz")
    return str(_save(arrays, schedule, team.config, meta, path, complete=done == steps(r)))


def run_experiment(
    r: Any,
    *,
    scenario: str,
    schedule: AttackSchedule,
    defence: str,
    initial_conditions: np.ndarray,
    duration: float | None = None,
    run_seed: int | None = None,
    log_file: str | None = None,
) -> str:
    """Run the experiment loop on ``r`` and save its log; return the log's path.

    Parameters
    ----------
    r : Robotarium
        The testbed's (or our) Robotarium, already created with ``initial_conditions``.
    scenario : str
        Name stored in the log (``"deception"`` ...).
    schedule : AttackSchedule
        The attacks (0-based robot ids).
    defence : {"none", "wmsr", "switching"}
        The team's defence.
    initial_conditions : ndarray, shape (3, N)
        The poses ``r`` was created with (the team's initial estimates).
    duration : float, optional
        Seconds of experiment; default :func:`duration_s`.
    run_seed : int, optional
        Default :func:`seed`.
    log_file : str, optional
        Default ``<scenario>_log.npz`` in the working directory.
    """
    dt = float(r.TIME_STEP)
    duration = duration_s() if duration is None else float(duration)
    run_seed = seed() if run_seed is None else int(run_seed)
    config = team_config(defence, r)
    meta = _meta(r, scenario, defence, initial_conditions, run_seed, duration)
    save = functools.partial(
        _save, schedule=schedule, team_config=config, meta=meta,
        path=os.path.join(os.getcwd(), log_file or f"{scenario}_log.npz"),
    )
    arrays = run_script_loop(
        r, config, schedule, initial_conditions, int(round(duration / dt)), np.random.default_rng(run_seed),
        robotarium_maps(r), on_stop=functools.partial(save, complete=False),
    )
    return str(save(arrays, complete=True))
