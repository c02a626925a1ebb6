"""The Monte Carlo study: grids of batched team simulations, parallel and resumable.

A sweep runs every *cell* of a grid (team size ``n``, compromised
``fraction``, ``attack`` kind, ``defence``) ``runs`` times. Runs of one cell
are cut into batches; each batch is one task that advances its runs in
lock-step through the batched simulation (:func:`resilient.team.simulate`).
Tasks are spread over local processes or a Dask cluster; the driver process
alone writes the results:

``DIR/config.json``
    The :class:`SweepConfig` and the team configuration (``resilient.config``).
``DIR/runs.csv``
    One row per run (:data:`RUN_COLUMNS`), appended batch by batch, each append
    flushed to disk before its runs count as done; rewritten in canonical
    order when the sweep completes.
``DIR/summary.csv``
    One row per cell (:data:`SUMMARY_COLUMNS`) with 95 % Wilson intervals.
``DIR/figures/``
    Consensus rate against N (PNG and PDF).

Reproducibility. Every run has a key (:func:`run_key`) and a seed derived by
:class:`numpy.random.SeedSequence` from the root seed and the run's *scenario*
key (the run key without the defence): all of a run's randomness (initial
positions, attack targets, times and types, sensor noise, DoS draws, ...)
comes from that seed, so a run gives the same row whatever the batch size,
the worker count or the engine, and the three defences face the very same
scenarios (common random numbers: the differences between defences are not
blurred by different draws).
"""

from __future__ import annotations

from ..constants import DEFENCES
from .batch import run_scenario, run_task, simulate_batch, team_config_for
from .driver import SweepResult, load_config, run_sweep
from .engines import DaskUnavailableError, default_workers
from .grid import (
    ATTACKS,
    ID_COLUMNS,
    RESULT_COLUMNS,
    RUN_COLUMNS,
    SUMMARY_COLUMNS,
    Cell,
    ConfigMismatchError,
    SweepConfig,
    Task,
    cells,
    default_batch_size,
    parse_key,
    plan_tasks,
    run_generators,
    run_key,
    run_seed,
    scenario_key,
)
from .io import SweepLockedError
from .replay import ReplayResult, replay
from .table import read_runs, summarise, write_summary

__all__ = [
    "ATTACKS",
    "DEFENCES",
    "ID_COLUMNS",
    "RUN_COLUMNS",
    "RESULT_COLUMNS",
    "SUMMARY_COLUMNS",
    "Cell",
    "SweepConfig",
    "SweepResult",
    "Task",
    "ConfigMismatchError",
    "SweepLockedError",
    "DaskUnavailableError",
    "run_key",
    "scenario_key",
    "parse_key",
    "run_seed",
    "run_generators",
    "cells",
    "default_batch_size",
    "plan_tasks",
    "run_scenario",
    "team_config_for",
    "simulate_batch",
    "run_task",
    "run_sweep",
    "read_runs",
    "summarise",
    "write_summary",
    "load_config",
    "default_workers",
    "ReplayResult",
    "replay",
]
