"""The real batch runner: one task's runs through the batched team simulation, to ``runs.csv`` rows.

Part of :mod:`resilient.sweep`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .grid import Task, run_generators

__all__ = ["default_team_config", "team_config_for", "run_scenario", "simulate_batch", "result_rows", "run_task"]

# --------------------------------------------------------------------------- the real batch runner


def default_team_config() -> Any:
    from resilient.method import team_step

    return team_step.TeamConfig()


def team_config_for(team: Any, defence: str) -> Any:
    """Return the base team configuration ``team`` with its ``defence`` set to ``defence``."""
    if any(f.name == "defence" for f in dataclasses.fields(team)):
        return dataclasses.replace(team, defence=defence)
    raise TypeError(f"team: expected a team configuration with a 'defence' field, got {type(team).__name__}")


def run_scenario(task: Task, seed: int) -> tuple[np.ndarray, Any, np.random.Generator]:
    """The scenario of one run of ``task``, from its seed alone.

    Returns
    -------
    x0 : numpy.ndarray, shape (N, 2)
        Initial positions (m), ``scenarios.random_initial_positions``.
    schedule : resilient.method.attacks.schedule.AttackSchedule
        ``scenarios.random_schedule`` for the cell's fraction, attack and
        strength (the level's DoS ``mu`` and deception magnitudes; the
        default level passes neither, so its draws are those of the paper's attack).
        A user-defined attack (a key token of ``SweepConfig.user_attacks``) is imported from its
        spec (:func:`resilient.sweep.user_attack.load_user_attack`); a stealthy attacker knows the
        team's detectors and model.
    rng : numpy.random.Generator
        The generator to hand to the simulation.
    """
    from resilient.method import scenarios

    from .strength import parse_strength

    gens = run_generators(seed)
    level = parse_strength(task.cell.strength)
    x0 = scenarios.random_initial_positions(
        task.cell.n, gens["init"], connected=task.sweep.require_connected
    )
    attack: Any = task.cell.attack
    spec = task.sweep.user_spec(attack)
    if spec is not None:
        from .user_attack import load_user_attack

        attack = load_user_attack(spec)
    extra: dict[str, Any] = {}
    if attack == "stealthy":
        extra = {"detection": task.team.detection, "model": task.team.model}
    schedule = scenarios.random_schedule(
        task.cell.n,
        task.cell.fraction,
        attack,
        gens["schedule"],
        start_range_s=task.sweep.attack_start_s,
        magnitude=level.magnitude,
        mu=level.mu,
        delay_steps=level.delay_steps,
        **extra,
    )
    return x0, schedule, gens["simulation"]


def simulate_batch(task: Task, *, record_traces: bool = False):
    """Simulate the runs of one task in lock-step with :func:`resilient.simulation.batched.simulate`.

    Returns
    -------
    SimResult
        The simulation's batched result (``record_traces`` for replays).
    """
    from resilient.method.attacks import plan as attack_plan
    from resilient.simulation import batched

    x0s, plans, rngs = [], [], []
    for seed in task.seeds:
        x0, schedule, rng = run_scenario(task, seed)
        x0s.append(x0)
        plans.append(schedule.compile(task.cell.n, task.team.dt))
        rngs.append(rng)
    return batched.simulate(
        team_config_for(task.team, task.cell.defence),
        np.stack(x0s),
        attack_plan.AttackPlan.stack(plans),
        rngs,
        task.sweep.max_steps(task.team.dt),
        dynamics=task.sweep.dynamics,
        record_traces=record_traces,
    )


def result_rows(task: Task, result: Any) -> list[dict[str, Any]]:
    """Turn a batched SimResult into one dict of :data:`RESULT_COLUMNS` per run."""
    from .rows import rows_from_result

    return rows_from_result(result)


def run_task(task: Task) -> list[dict[str, Any]]:
    """The default runner: simulate one task and return its result rows."""
    return result_rows(task, simulate_batch(task))
