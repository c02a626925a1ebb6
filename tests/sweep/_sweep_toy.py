"""A small deterministic stand-in for the batched simulation, for engine tests only.

It draws every number of a run from that run's own seed (like the real
runner), so the engine's promises (same rows whatever the batch size, worker
count or engine; resume after a kill) can be checked in milliseconds. The
shipped default runner is the real simulation; this module lives in tests/.
"""

from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from resilient.sweep.grid import Task, run_generators

__all__ = ["ToyTeam", "toy_runner"]


@dataclasses.dataclass(frozen=True)
class ToyTeam:
    """Team configuration of the toy: a defence and one parameter that changes its numbers."""

    defence: str = "none"
    skill: float = 0.5


_BONUS = {"none": 0.0, "wmsr": 0.2, "switching": 0.4}


def toy_runner(task: Task) -> list[dict]:
    """Rows of RESULT_COLUMNS for the runs of ``task``, from their seeds alone."""
    delay = float(os.environ.get("TOY_SLEEP_S", "0"))
    if delay:
        time.sleep(delay)  # lets a test kill the sweep between batches
    rows = []
    n = task.cell.n
    p = min(1.0, task.team.skill * (1.0 - task.cell.fraction) + _BONUS[task.cell.defence])
    for seed in task.seeds:
        gens = run_generators(seed)
        u = gens["simulation"].random(4)
        n_att = int(round(task.cell.fraction * n))
        delays = gens["schedule"].exponential(0.5, size=n_att)
        delays[gens["init"].random(n_att) < 0.1] = np.nan
        ok = bool(u[0] < p)
        duration = 5.0 + 10.0 * u[1]
        rows.append(
            {
                "consensus": ok,
                "time_to_consensus_s": float(duration - 1.0) if ok else float("nan"),
                "max_pairwise_final_m": float(0.1 + 2 * u[2]),
                "duration_s": duration,
                "n_attacked": n_att,
                "n_detected": int(np.isfinite(delays).sum()),
                "detection_delays_s": " ".join(repr(float(d)) for d in delays),
                "wrong_type": 0,
                "false_alarms": int(u[3] < 0.3),
                "false_alarms_per_robot_min": int(u[3] < 0.3) / ((n - n_att) * duration / 60.0) if n > n_att else 0.0,
                "observed_robot_min": (n - n_att) * duration / 60.0,
                "isolated_followers": 0,
                "connected_at_start": bool(u[3] < 0.9),
                "stalled": (not ok) and bool(u[2] < 0.5),
            }
        )
    return rows
