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

import dataclasses
import hashlib
import json
import logging
import math
import re
import statistics
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from ._sweep_exec import DaskUnavailableError, default_workers, execute
from ._sweep_io import (
    DirectoryLock,
    SweepLockedError,
    append_rows,
    create_table,
    first_difference,
    read_table,
    repair_tail,
    rewrite_table,
)
from ._validate import check_bool, check_choice, check_int, check_real
from .config import save_json, to_dict
from .constants import DEFENCES, TIME_STEP
from .streams import child_generator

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

logger = logging.getLogger("resilient.sweep")

#: Attack kinds of the grid (``"hybrid"``: each compromised robot draws a type).
ATTACKS = ("deception", "dos", "hybrid")

#: Columns of ``runs.csv`` that identify a run.
ID_COLUMNS = ("key", "seed", "n", "fraction", "attack", "defence", "run", "criterion")
#: Columns of ``runs.csv`` a batch runner fills in, per run.
RESULT_COLUMNS = (
    "consensus",  # 1/0: consensus held for the last hold time (criterion column)
    "time_to_consensus_s",  # first time consensus held for the hold time, s (nan if never)
    "max_pairwise_final_m",  # largest pairwise distance of the true positions at the end, m
    "duration_s",  # simulated time of the run, s
    "n_attacked",  # compromised robots
    "n_detected",  # compromised robots flagged after their attack started
    "detection_delays_s",  # per compromised robot (0-based index order), space-separated, nan = missed
    "wrong_type",  # compromised robots whose first flag named the wrong attack type
    "false_alarms",  # alarms raised by honest robots / outside attack windows
    "false_alarms_per_robot_min",  # false_alarms per robot-minute of observation
    "observed_robot_min",  # robot-minutes over which false alarms were counted
    "isolated_followers",  # P2 followers with no path to a leader at the end
    "connected_at_start",  # 1/0: the 0.8 m disk graph was connected at t = 0
    "stalled",  # 1/0: ended early without consensus (no progress for TeamConfig.stall_s)
)
#: All columns of ``runs.csv``, in file order.
RUN_COLUMNS = ID_COLUMNS + RESULT_COLUMNS
#: Columns of ``summary.csv``, one row per cell.
SUMMARY_COLUMNS = (
    "n",
    "fraction",
    "attack",
    "defence",
    "criterion",
    "runs",
    "consensus_rate",
    "ci_low",
    "ci_high",
    "time_to_consensus_median_s",
    "detection_delay_median_s",
    "false_alarms_per_robot_min",
    "connected_at_start_rate",
    "consensus_rate_connected",
)

_CONFIG_FORMAT = "resilient.sweep/1"


class ConfigMismatchError(ValueError):
    """Raised by a resume when the directory's config.json differs from the one given."""


# --------------------------------------------------------------------------- config


def _tuple_of(name: str, value: Any, check: Callable[[str, Any], Any]) -> tuple:
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise TypeError(f"{name}: expected a sequence, got {type(value).__name__} {value!r}")
    out = tuple(check(f"{name}[{i}]", v) for i, v in enumerate(value))
    if not out:
        raise ValueError(f"{name}: expected at least one value, got an empty sequence")
    if len(set(out)) != len(out):
        raise ValueError(f"{name}: expected distinct values, got {list(out)}")
    return out


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """The grid of a Monte Carlo sweep and everything that changes its numbers.

    Execution choices (batch size, workers, engine) are *not* part of it:
    they never change a result, so a sweep may be resumed with other ones.

    Parameters
    ----------
    sizes : tuple of int
        Team sizes N (each >= 2).
    fractions : tuple of float
        Fractions of compromised robots, each in [0, 1] (the count is
        ``scenarios.random_schedule``'s rounding of ``fraction * N``).
    attacks : tuple of str
        Attack kinds among :data:`ATTACKS`.
    defences : tuple of str
        Defences among :data:`DEFENCES`.
    runs : int
        Runs per cell (>= 1).
    seed : int
        Root seed (>= 0); with the run key it fixes every run.
    max_duration_s : float
        Longest simulated time of a run, s; a run stops earlier once
        consensus has held for the hold time after every attack started.
        30 s is twice the longest time to consensus we measured (15.3 s over
        100 runs, N = 8, deception; 13.7 s over 60 runs, N = 24, hybrid), so
        a run that has not converged by then is counted as failed.
    barrier : bool
        ``False`` (the paper's simulations): single-integrator motion without
        collision avoidance, consensus judged pairwise (every pair within
        0.4 m). ``True``: unicycles behind the barrier certificate, consensus
        judged against the centroid (every robot within 0.4 m of it), see
        SPEC "Packing check".
    attack_start_s : (float, float)
        Range of the attack onsets, s; each compromised robot draws its own
        uniformly (``scenarios.random_schedule``).
    require_connected : bool
        ``False`` (the paper's condition): initial positions only need every
        robot within 0.8 m of another; whether the disk graph was connected is
        recorded (``connected_at_start``). ``True`` redraws until it is.
    """

    sizes: tuple[int, ...] = (8, 12, 16, 20, 24)
    fractions: tuple[float, ...] = (0.25, 0.5, 0.75)
    attacks: tuple[str, ...] = ATTACKS
    defences: tuple[str, ...] = DEFENCES
    runs: int = 1000
    seed: int = 0
    max_duration_s: float = 30.0
    barrier: bool = False
    attack_start_s: tuple[float, float] = (2.0, 6.0)
    require_connected: bool = False

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        set_("sizes", _tuple_of("sizes", self.sizes, lambda n, v: check_int(n, v, low=2)))
        set_("fractions", _tuple_of("fractions", self.fractions, lambda n, v: check_real(n, v, low=0.0, high=1.0)))
        set_("attacks", _tuple_of("attacks", self.attacks, lambda n, v: check_choice(n, v, ATTACKS)))
        set_("defences", _tuple_of("defences", self.defences, lambda n, v: check_choice(n, v, DEFENCES)))
        set_("runs", check_int("runs", self.runs, low=1))
        set_("seed", check_int("seed", self.seed, low=0))
        set_("max_duration_s", check_real("max_duration_s", self.max_duration_s, low=0.0, low_open=True))
        set_("barrier", check_bool("barrier", self.barrier))
        start = tuple(self.attack_start_s) if isinstance(self.attack_start_s, (tuple, list)) else self.attack_start_s
        if not isinstance(start, tuple) or len(start) != 2:
            raise ValueError(f"attack_start_s: expected (low, high) in s, got {self.attack_start_s!r}")
        low = check_real("attack_start_s[0]", start[0], low=0.0)
        high = check_real("attack_start_s[1]", start[1], low=low)
        if high >= self.max_duration_s:
            raise ValueError(
                f"attack_start_s: expected attacks to start before max_duration_s = {self.max_duration_s} s, "
                f"got up to {high} s"
            )
        set_("attack_start_s", (low, high))
        set_("require_connected", check_bool("require_connected", self.require_connected))

    @property
    def criterion(self) -> str:
        """Consensus criterion of this sweep's rows: ``"pairwise"`` or ``"centroid"``."""
        return "centroid" if self.barrier else "pairwise"

    @property
    def dynamics(self) -> str:
        """Motion model passed to the simulation: ``"si"`` or ``"unicycle"``."""
        return "unicycle" if self.barrier else "si"

    def max_steps(self, dt: float = TIME_STEP) -> int:
        """Longest run in control steps of ``dt`` s (the team's control period)."""
        dt = check_real("dt", dt, low=0.0, low_open=True)
        return int(math.ceil(self.max_duration_s / dt - 1e-9))

    @property
    def total_runs(self) -> int:
        """Number of runs of the whole grid."""
        return len(self.sizes) * len(self.fractions) * len(self.attacks) * len(self.defences) * self.runs


@dataclasses.dataclass(frozen=True)
class Cell:
    """One setting of the grid: team size, compromised fraction, attack kind, defence."""

    n: int
    fraction: float
    attack: str
    defence: str


def cells(config: SweepConfig) -> list[Cell]:
    """Return the cells of ``config`` in canonical order (sizes, fractions, attacks, defences)."""
    return [
        Cell(n, f, a, d)
        for n in config.sizes
        for f in config.fractions
        for a in config.attacks
        for d in config.defences
    ]


# --------------------------------------------------------------------------- keys and seeds


def scenario_key(n: int, fraction: float, attack: str, run: int) -> str:
    """Key of a run's scenario, shared by the defences: ``"n8_f0.25_dos_r17"``."""
    return f"n{int(n)}_f{float(fraction)!r}_{attack}_r{int(run)}"


def run_key(cell: Cell, run: int) -> str:
    """Key of one run, unique in a sweep: ``"n8_f0.25_dos_switching_r17"``."""
    return f"n{cell.n}_f{float(cell.fraction)!r}_{cell.attack}_{cell.defence}_r{int(run)}"


_KEY_RE = re.compile(r"^n(\d+)_f([^_]+)_([a-z]+)_([a-z]+)_r(\d+)$")


def parse_key(key: str) -> tuple[Cell, int]:
    """Return ``(cell, run)`` of a run key made by :func:`run_key`.

    Raises
    ------
    ValueError
        If ``key`` is not a run key.
    """
    m = _KEY_RE.match(key) if isinstance(key, str) else None
    if m is None:
        raise ValueError(f"key: expected a run key like 'n8_f0.25_dos_switching_r17', got {key!r}")
    try:
        fraction = float(m.group(2))
    except ValueError:
        raise ValueError(f"key: the fraction {m.group(2)!r} of {key!r} is not a number") from None
    return Cell(int(m.group(1)), fraction, m.group(3), m.group(4)), int(m.group(5))


def run_seed(root_seed: int, n: int, fraction: float, attack: str, run: int) -> int:
    """Return the 128-bit seed of one run: ``np.random.default_rng(seed)`` replays it.

    The seed is drawn by :class:`numpy.random.SeedSequence` from the root seed
    and a SHA-256 digest of the scenario key, so it depends on nothing but
    (root seed, N, fraction, attack, run index); the defence is left out on
    purpose (common random numbers across defences).
    """
    root_seed = check_int("root_seed", root_seed, low=0)
    digest = hashlib.sha256(scenario_key(n, fraction, attack, run).encode("utf-8")).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]
    state = np.random.SeedSequence(entropy=[root_seed, *words]).generate_state(4, np.uint32)
    return sum(int(w) << (32 * i) for i, w in enumerate(state))


def run_generators(seed: int) -> dict[str, np.random.Generator]:
    """Return the generators of one run, all derived from its seed.

    Returns
    -------
    dict
        ``"init"``: initial positions; ``"schedule"``: attack targets, start
        times and types; ``"simulation"``: the generator handed to the
        simulation (its :class:`~resilient.streams.Streams` draw noise, DoS,
        bearings, ... from it). Named children never overlap, so adding a new
        one leaves the others' numbers unchanged.
    """
    ss = np.random.SeedSequence(int(seed))
    return {
        "init": child_generator(ss, "sweep.init"),
        "schedule": child_generator(ss, "sweep.schedule"),
        "simulation": np.random.default_rng(ss),
    }


# --------------------------------------------------------------------------- tasks


@dataclasses.dataclass(frozen=True)
class Task:
    """One batch of runs of one cell: the unit of work sent to a worker.

    Attributes
    ----------
    sweep : SweepConfig
    team : dataclass
        The base team configuration; the runner sets its ``defence`` to the cell's.
    cell : Cell
    runs : tuple of int
        Run indices of this batch.
    seeds : tuple of int
        Their seeds (:func:`run_seed`).
    """

    sweep: SweepConfig
    team: Any
    cell: Cell
    runs: tuple[int, ...]
    seeds: tuple[int, ...]


def default_batch_size(n: int, runs: int) -> int:
    """Runs per task for team size ``n``: large enough to amortise Python, small enough for memory.

    The batched step holds a few dozen ``(B, N, N)`` float arrays; about
    ``1.2e5 / N**2`` runs per batch keeps them in cache-sized blocks (beyond
    ~200 runs a batch amortises no more Python and costs cache: measured ~5 %
    faster at N >= 20 than 4e5 / N**2), capped at 1000 runs.
    """
    n = check_int("n", n, low=2)
    runs = check_int("runs", runs, low=1)
    return max(1, min(runs, 1000, 120_000 // (n * n)))


def plan_tasks(
    config: SweepConfig,
    team: Any,
    *,
    done: set[str] | frozenset[str] = frozenset(),
    batch_size: int | None = None,
) -> list[Task]:
    """Cut the unfinished runs of every cell into tasks, largest teams first.

    Parameters
    ----------
    config : SweepConfig
    team : dataclass
        Base team configuration.
    done : set of str
        Keys of runs already in ``runs.csv`` (skipped).
    batch_size : int, optional
        Runs per task; default :func:`default_batch_size` per N.

    Returns
    -------
    list of Task
        Ordered by decreasing N so the longest tasks start first (better load
        balance at the end of a sweep).
    """
    if batch_size is not None:
        batch_size = check_int("batch_size", batch_size, low=1)
    tasks = []
    for cell in sorted(cells(config), key=lambda c: -c.n):
        todo = [r for r in range(config.runs) if run_key(cell, r) not in done]
        size = batch_size or default_batch_size(cell.n, config.runs)
        for i in range(0, len(todo), size):
            chunk = tuple(todo[i : i + size])
            seeds = tuple(run_seed(config.seed, cell.n, cell.fraction, cell.attack, r) for r in chunk)
            tasks.append(Task(config, team, cell, chunk, seeds))
    return tasks


# --------------------------------------------------------------------------- the real batch runner


def _default_team_config() -> Any:
    from . import team as team_mod

    return team_mod.TeamConfig()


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
    schedule : resilient.attacks.AttackSchedule
        ``scenarios.random_schedule`` for the cell's fraction and attack.
    rng : numpy.random.Generator
        The generator to hand to the simulation.
    """
    from . import scenarios

    gens = run_generators(seed)
    x0 = scenarios.random_initial_positions(
        task.cell.n, gens["init"], connected=task.sweep.require_connected
    )
    schedule = scenarios.random_schedule(
        task.cell.n, task.cell.fraction, task.cell.attack, gens["schedule"], start_range_s=task.sweep.attack_start_s
    )
    return x0, schedule, gens["simulation"]


def simulate_batch(task: Task, *, record_traces: bool = False):
    """Simulate the runs of one task in lock-step with :func:`resilient.team.simulate`.

    Returns
    -------
    SimResult
        The simulation's batched result (``record_traces`` for replays).
    """
    from . import attacks
    from . import team as team_mod

    x0s, plans, rngs = [], [], []
    for seed in task.seeds:
        x0, schedule, rng = run_scenario(task, seed)
        x0s.append(x0)
        plans.append(schedule.compile(task.cell.n, task.team.dt))
        rngs.append(rng)
    return team_mod.simulate(
        team_config_for(task.team, task.cell.defence),
        np.stack(x0s),
        attacks.AttackPlan.stack(plans),
        rngs,
        task.sweep.max_steps(task.team.dt),
        dynamics=task.sweep.dynamics,
        record_traces=record_traces,
    )


def _result_rows(task: Task, result: Any) -> list[dict[str, Any]]:
    """Turn a batched SimResult into one dict of :data:`RESULT_COLUMNS` per run."""
    from ._sweep_rows import rows_from_result

    return rows_from_result(result)


def run_task(task: Task) -> list[dict[str, Any]]:
    """The default runner: simulate one task and return its result rows."""
    return _result_rows(task, simulate_batch(task))


# --------------------------------------------------------------------------- driver


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out : Path
        The sweep directory.
    total_runs, skipped_runs, new_runs : int
        Runs of the grid, runs found finished in ``runs.csv``, runs done now.
    wall_s : float
        Wall time of this call, s.
    figures : tuple of Path
        Figure files written (empty with ``figures=False``).
    """

    out: Path
    total_runs: int
    skipped_runs: int
    new_runs: int
    wall_s: float
    figures: tuple[Path, ...] = ()


def _config_document(config: SweepConfig, team: Any) -> dict[str, Any]:
    # Through JSON once so tuples/lists and numpy scalars compare as they will be read back.
    doc = {
        "format": _CONFIG_FORMAT,
        "resilient_version": __version__,
        "sweep": to_dict(config),
        "team": to_dict(team),
    }
    return json.loads(json.dumps(doc))


def load_config(out: str | Path) -> tuple[SweepConfig, dict[str, Any]]:
    """Read ``DIR/config.json``: the :class:`SweepConfig` and the team configuration as a plain dict."""
    from .config import from_dict

    path = Path(out) / "config.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"out: {path} not found: {out} is not a sweep directory") from None
    if not isinstance(doc, dict) or doc.get("format") != _CONFIG_FORMAT:
        raise ValueError(f"{path}: expected a sweep configuration of format {_CONFIG_FORMAT!r}")
    return from_dict(SweepConfig, doc["sweep"]), doc["team"]


def _check_resume(path: Path, given: dict[str, Any]) -> None:
    saved = json.loads(path.read_text(encoding="utf-8"))
    for part in ("sweep", "team"):
        diff = first_difference(saved.get(part), given[part], part)
        if diff is not None:
            raise ConfigMismatchError(
                f"resume: {path} differs from the given configuration at {diff} "
                f"(saved {_lookup(saved, diff)!r}, given {_lookup(given, diff)!r}); "
                "resume with the same options or choose another --out"
            )
    if saved.get("resilient_version") != given["resilient_version"]:
        warnings.warn(
            f"resume: {path} was written by resilient {saved.get('resilient_version')}, "
            f"this is {given['resilient_version']}; runs of both versions will share runs.csv",
            RuntimeWarning,
            stacklevel=3,
        )


def _lookup(doc: Any, dotted: str) -> Any:
    cur = doc
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", dotted):
        try:
            cur = cur[int(part[1:-1])] if part.startswith("[") else cur[part]
        except (KeyError, IndexError, TypeError):
            return "<missing>"
    return cur


def _identity(task: Task, i: int) -> dict[str, Any]:
    cell, run = task.cell, task.runs[i]
    return {
        "key": run_key(cell, run),
        "seed": task.seeds[i],
        "n": cell.n,
        "fraction": float(cell.fraction),
        "attack": cell.attack,
        "defence": cell.defence,
        "run": run,
        "criterion": task.sweep.criterion,
    }


class _Job:
    """Picklable wrapper: runs ``runner`` on a task and checks what it returns."""

    def __init__(self, runner: Callable[[Task], Sequence[Mapping[str, Any]]]):
        self.runner = runner

    def __call__(self, task: Task) -> list[dict[str, Any]]:
        rows = list(self.runner(task))
        if len(rows) != len(task.runs):
            raise RuntimeError(f"runner: returned {len(rows)} rows for a task of {len(task.runs)} runs")
        out = []
        for i, row in enumerate(rows):
            missing = [c for c in RESULT_COLUMNS if c not in row]
            if missing:
                raise RuntimeError(f"runner: row {i} lacks the columns {', '.join(missing)}")
            full = _identity(task, i)
            full.update({c: row[c] for c in RESULT_COLUMNS})
            out.append(full)
        return out


def _progress(total: int, initial: int, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="run",
        desc="sweep",
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        smoothing=0.05,
    )


def run_sweep(
    config: SweepConfig,
    out: str | Path,
    *,
    team: Any = None,
    resume: bool = False,
    workers: int | None = None,
    dask: str | None = None,
    batch_size: int | None = None,
    progress: bool = True,
    figures: bool = True,
    runner: Callable[[Task], Sequence[Mapping[str, Any]]] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep into directory ``out``.

    Parameters
    ----------
    config : SweepConfig
        The grid.
    out : path
        Sweep directory (created). A directory that already holds a sweep is
        refused unless ``resume``.
    team : dataclass, optional
        Base team configuration (default ``resilient.team.TeamConfig()``);
        each cell uses it with ``defence`` replaced by the cell's.
    resume : bool
        Continue the sweep of ``out``: finished runs (by key) are kept and
        skipped; a different configuration is refused naming the differing key.
        On a directory without a sweep, starts one.
    workers : int, optional
        Worker processes (default: the cores of this machine); 1 runs in this
        process. With ``dask="local"``, the workers of the LocalCluster.
    dask : str, optional
        ``"local"`` for a Dask LocalCluster, or a scheduler address.
    batch_size : int, optional
        Runs per task (default :func:`default_batch_size`). Never changes results.
    progress : bool
        Show a tqdm progress bar (runs/s, time left) on stderr.
    figures : bool
        Draw the figures when the sweep completes.
    runner : callable, optional
        ``runner(task) -> rows``, one mapping of :data:`RESULT_COLUMNS` per run
        of the task; picklable (module level) for process and Dask engines.
        Default: :func:`run_task`, the batched team simulation.

    Returns
    -------
    SweepResult

    Raises
    ------
    FileExistsError
        ``out`` holds a sweep and ``resume`` is false.
    ConfigMismatchError
        ``resume`` with a configuration that differs from ``out/config.json``.
    SweepLockedError
        Another live sweep writes into ``out``.
    KeyboardInterrupt
        Propagated after the finished runs are safely on disk.
    """
    if not isinstance(config, SweepConfig):
        raise TypeError(f"config: expected a SweepConfig, got {type(config).__name__}")
    resume = check_bool("resume", resume)
    workers = default_workers() if workers is None else check_int("workers", workers, low=1)
    if dask is not None and (not isinstance(dask, str) or not dask):
        raise ValueError(f"dask: expected 'local' or a scheduler address, got {dask!r}")
    if team is None:
        team = _default_team_config()
    team_config_for(team, config.defences[0])  # refuse a team config without a defence early
    runner = run_task if runner is None else runner
    out = Path(out)
    t0 = time.perf_counter()
    doc = _config_document(config, team)

    with DirectoryLock(out):
        cfg_path, runs_path = out / "config.json", out / "runs.csv"
        if cfg_path.exists():
            if not resume:
                raise FileExistsError(
                    f"out: {out} already holds a sweep; pass --resume to continue it or choose another --out"
                )
            _check_resume(cfg_path, doc)
        else:
            if runs_path.exists():
                raise FileExistsError(f"out: {runs_path} exists without config.json; choose another --out")
            save_json(doc, cfg_path)

        done: set[str] = set()
        if runs_path.exists():
            dropped = repair_tail(runs_path)
            if dropped:
                warnings.warn(
                    f"resume: dropped an unfinished line ({dropped} bytes) at the end of {runs_path}",
                    RuntimeWarning,
                    stacklevel=2,
                )
            done = {row["key"] for row in read_table(runs_path, RUN_COLUMNS)}
        else:
            create_table(runs_path, RUN_COLUMNS)

        tasks = plan_tasks(config, team, done=done, batch_size=batch_size)
        todo = sum(len(t.runs) for t in tasks)
        logger.info("sweep %s: %d runs, %d finished, %d tasks", out, config.total_runs, len(done), len(tasks))
        new = 0
        bar = _progress(config.total_runs, len(done), progress and todo > 0)
        try:
            for _, rows in execute(tasks, _Job(runner), workers=workers, dask=dask):
                append_rows(runs_path, RUN_COLUMNS, rows)
                new += len(rows)
                bar.update(len(rows))
        finally:
            bar.close()

        paths = _finalise(config, out, figures)
    return SweepResult(
        out=out,
        total_runs=config.total_runs,
        skipped_runs=len(done),
        new_runs=new,
        wall_s=time.perf_counter() - t0,
        figures=tuple(paths),
    )


def _finalise(config: SweepConfig, out: Path, figures: bool = True) -> list[Path]:
    """Sort runs.csv canonically, write summary.csv and the figures."""
    runs_path = out / "runs.csv"
    rows = read_table(runs_path, RUN_COLUMNS)
    order = {run_key(c, r): i for i, (c, r) in enumerate((c, r) for c in cells(config) for r in range(config.runs))}
    unknown = [row["key"] for row in rows if row["key"] not in order]
    if unknown:
        raise ValueError(f"{runs_path}: run {unknown[0]!r} is not part of this sweep's grid")
    seen: dict[str, dict[str, str]] = {}
    for row in rows:
        seen.setdefault(row["key"], row)  # a run is written once; keep the first if ever twice
    missing = len(order) - len(seen)
    if missing:
        raise RuntimeError(f"{runs_path}: {missing} runs of the grid are missing after the sweep")
    ordered = sorted(seen.values(), key=lambda row: order[row["key"]])
    rewrite_table(runs_path, RUN_COLUMNS, ordered)
    summary = summarise(ordered, config)
    write_summary(summary, out / "summary.csv")
    if not figures:
        return []
    from ._sweep_plot import plot_consensus_rates

    return plot_consensus_rates(summary, config, out / "figures")


# --------------------------------------------------------------------------- reading and summarising


def read_runs(out: str | Path) -> list[dict[str, str]]:
    """Return the rows of ``DIR/runs.csv`` (strings), ignoring an unfinished last line."""
    return read_table(Path(out) / "runs.csv", RUN_COLUMNS)


def _float(text: str) -> float:
    return float(text) if text not in ("", "nan") else math.nan


def _median(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


def summarise(rows: Sequence[Mapping[str, Any]], config: SweepConfig) -> list[dict[str, Any]]:
    """One summary row per cell of ``config`` that has runs in ``rows``.

    Columns (:data:`SUMMARY_COLUMNS`): ``consensus_rate`` with its 95 %
    Wilson interval (``resilient.metrics.wilson_interval``); the median time
    to consensus over the runs that reached it; the median detection delay
    over every detected compromised robot of the cell; false alarms per
    robot-minute pooled over the cell (total alarms / total robot-minutes);
    the fraction of runs whose disk graph was connected at t = 0, and the
    consensus rate among those runs (a disconnected start cannot reach
    consensus with a 0.8 m range under any defence).
    """
    from .metrics import wilson_interval

    by_cell: dict[tuple, list[Mapping[str, Any]]] = {}
    for row in rows:
        cell, _ = parse_key(str(row["key"]))
        by_cell.setdefault((cell.n, float(cell.fraction), cell.attack, cell.defence), []).append(row)
    out = []
    for cell in cells(config):
        group = by_cell.get((cell.n, float(cell.fraction), cell.attack, cell.defence))
        if not group:
            continue
        k = sum(int(r["consensus"]) for r in group)
        n = len(group)
        low, high = wilson_interval(k, n, confidence=0.95)
        ttc = [_float(str(r["time_to_consensus_s"])) for r in group if int(r["consensus"])]
        delays = [_float(d) for r in group for d in str(r["detection_delays_s"]).split()]
        alarms = sum(_float(str(r["false_alarms"])) for r in group)
        exposure = sum(_float(str(r["observed_robot_min"])) for r in group)
        connected = [r for r in group if int(r["connected_at_start"])]
        out.append(
            {
                "n": cell.n,
                "fraction": float(cell.fraction),
                "attack": cell.attack,
                "defence": cell.defence,
                "criterion": config.criterion,
                "runs": n,
                "consensus_rate": k / n,
                "ci_low": float(low),
                "ci_high": float(high),
                "time_to_consensus_median_s": _median(ttc),
                "detection_delay_median_s": _median(delays),
                "false_alarms_per_robot_min": alarms / exposure if exposure > 0 else math.nan,
                "connected_at_start_rate": len(connected) / n,
                "consensus_rate_connected": (
                    sum(int(r["consensus"]) for r in connected) / len(connected) if connected else math.nan
                ),
            }
        )
    return out


def write_summary(summary: Sequence[Mapping[str, Any]], path: str | Path) -> None:
    """Write summary rows as CSV (:data:`SUMMARY_COLUMNS`), atomically."""
    rewrite_table(path, SUMMARY_COLUMNS, summary)


# --------------------------------------------------------------------------- replay


@dataclasses.dataclass(frozen=True)
class ReplayResult:
    """What :func:`replay` did.

    Attributes
    ----------
    key : str
    seed : int
    row : dict or None
        The run's row of ``runs.csv`` (strings), None if the run is not there yet.
    rerun : dict
        The rerun's row, formatted as in ``runs.csv``.
    matches : bool
        The rerun reproduces the row (every column), or there is no row.
    mismatch : str
        What differs ("" when it matches).
    script_deviation_m : float
        Largest distance between the true positions of the per-script rerun
        (the log) and of the batched rerun, m (nan with ``barrier``).
    log : Path or None
        The run's log (:mod:`resilient.logs` schema), for ``resilient report``.
    files : tuple of Path
        Everything written (log and figures).
    """

    key: str
    seed: int
    row: dict[str, str] | None
    rerun: dict[str, str]
    matches: bool
    mismatch: str
    script_deviation_m: float
    log: Path | None
    files: tuple[Path, ...]


def replay(directory: str | Path, key: str, *, out: str | Path | None = None) -> ReplayResult:
    """Rerun one run of a sweep from its seed, check it against its row, write its log and figures.

    Parameters
    ----------
    directory : path
        A sweep directory (its ``config.json`` fixes the configuration).
    key : str
        The run's key (:func:`run_key`).
    out : path, optional
        Where the log and figures go (default ``directory/replay/key``).

    Returns
    -------
    ReplayResult

    Raises
    ------
    FileNotFoundError
        ``directory`` is not a sweep directory.
    ValueError
        ``key`` is not a run key of this sweep's grid.
    """
    from . import team as team_mod
    from ._sweep_io import format_value
    from .config import from_dict

    directory = Path(directory)
    config, team_doc = load_config(directory)
    cell, run = parse_key(key)
    if cell not in cells(config) or run >= config.runs:
        raise ValueError(f"key: {key!r} is not a run of the sweep in {directory} (see its runs.csv)")
    base = from_dict(team_mod.TeamConfig, team_doc)
    seed = run_seed(config.seed, cell.n, cell.fraction, cell.attack, run)
    task = Task(config, base, cell, (run,), (seed,))
    result = simulate_batch(task, record_traces=True)
    full = _Job(lambda t: _result_rows(t, result))(task)[0]
    rerun = {c: format_value(full[c]) for c in RUN_COLUMNS}

    row = None
    runs_path = directory / "runs.csv"
    if runs_path.exists():
        row = next((r for r in read_table(runs_path, RUN_COLUMNS) if r["key"] == key), None)
    diffs = [] if row is None else [c for c in RUN_COLUMNS if row[c] != rerun[c]]
    mismatch = (
        ""
        if not diffs or row is None
        else f"replay: the rerun of {key} differs from runs.csv in {', '.join(diffs)} "
        f"(e.g. {diffs[0]}: saved {row[diffs[0]]!r}, rerun {rerun[diffs[0]]!r}); was the code changed since the sweep?"
    )

    target = Path(out) if out is not None else directory / "replay" / key
    target.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    log_path = None
    deviation = math.nan
    steps = int(result.end_step[0])
    if not config.barrier:
        from . import logs, report
        from .script_loop import run_model_loop

        x0, schedule, rng = run_scenario(task, seed)
        team_cfg = team_config_for(base, cell.defence)
        arrays = run_model_loop(team_cfg, x0, schedule, rng, steps)
        deviation = float(np.max(np.abs(arrays["x"] - result.traces["x"][0, :steps]))) if steps else 0.0
        poses = arrays.pop("poses")
        meta = {
            "scenario": f"sweep {key}",
            "n_robots": cell.n,
            "dt": float(team_cfg.dt),
            "seed": str(seed),
            "defence": cell.defence,
            "sweep_dir": str(directory),
            "plant": "single integrator (no heading: poses hold theta = 0)",
            "collision_avoidance": False,
            "consensus_criterion": result.criterion,
        }
        log_path = logs.save_log(target / f"{key}.npz", logs.run_log_arrays(arrays, poses, schedule, team_cfg, meta))
        files.append(log_path)
        files.extend(report.draw_all(logs.load_log(log_path), target))
    else:
        from ._sweep_plot import plot_replay_traces

        files.extend(plot_replay_traces(result.traces, steps, float(base.dt), key, target))
    return ReplayResult(
        key=key,
        seed=seed,
        row=row,
        rerun=rerun,
        matches=not diffs,
        mismatch=mismatch,
        script_deviation_m=deviation,
        log=log_path,
        files=tuple(files),
    )
