"""Replaying one run of a sweep from its seed: checked against its row, with its log and figures.

Part of :mod:`resilient.sweep`.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from resilient.method import log_writer as logs
from resilient.method.config_io import from_dict
from resilient.method.team_step import TeamConfig
from resilient.report import figures as report
from resilient.report import log_reader
from resilient.simulation.batched import SimResult
from resilient.simulation.plant import run_model_loop

from .batch import result_rows, run_scenario, simulate_batch, team_config_for
from .driver import Job, load_config
from .grid import RUN_COLUMNS, Cell, Task, cells, parse_key, run_seed
from .io import format_value, read_table
from .plot import plot_replay_traces

__all__ = ["ReplayResult", "replay"]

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
        The run's log (:mod:`resilient.method.log_writer` schema), for ``resilient report``.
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
    directory = Path(directory)
    config, team_doc = load_config(directory)
    cell, run = parse_key(key)
    if cell not in cells(config) or run >= config.runs:
        raise ValueError(f"key: {key!r} is not a run of the sweep in {directory} (see its runs.csv)")
    base = from_dict(TeamConfig, team_doc)
    seed = run_seed(config.seed, cell.n, cell.fraction, cell.attack, run, cell.strength)
    task = Task(config, base, cell, (run,), (seed,))
    result = simulate_batch(task, record_traces=True)
    full = Job(lambda t: result_rows(t, result))(task)[0]
    rerun = {c: format_value(full[c]) for c in RUN_COLUMNS}
    row = _saved_row(directory / "runs.csv", key)
    diffs = [] if row is None else [c for c in RUN_COLUMNS if row[c] != rerun[c]]

    target = Path(out) if out is not None else directory / "replay" / key
    target.mkdir(parents=True, exist_ok=True)
    steps = int(result.end_step[0])
    log_path, deviation = None, math.nan
    if config.barrier:
        files = list(plot_replay_traces(result.traces, steps, float(base.dt), key, target, float(result.tol_m)))
    else:
        log_path, deviation = _script_rerun(task, key, seed, result, directory, target)
        files = [log_path, *report.draw_all(log_reader.load_log(log_path), target)]
    return ReplayResult(
        key=key,
        seed=seed,
        row=row,
        rerun=rerun,
        matches=not diffs,
        mismatch=_mismatch(key, row, rerun, diffs),
        script_deviation_m=deviation,
        log=log_path,
        files=tuple(files),
    )


def _saved_row(runs_path: Path, key: str) -> dict[str, str] | None:
    """The run's row of ``runs.csv`` (strings), None if the file or the row is not there yet."""
    if not runs_path.exists():
        return None
    return next((r for r in read_table(runs_path, RUN_COLUMNS) if r["key"] == key), None)


def _mismatch(key: str, row: dict[str, str] | None, rerun: dict[str, str], diffs: list[str]) -> str:
    """What differs between the saved row and the rerun, in words ("" when nothing does)."""
    if not diffs or row is None:
        return ""
    first = diffs[0]
    return (
        f"replay: the rerun of {key} differs from runs.csv in {', '.join(diffs)} "
        f"(e.g. {first}: saved {row[first]!r}, rerun {rerun[first]!r}); was the code changed since the sweep?"
    )


def _script_rerun(
    task: Task, key: str, seed: int, result: SimResult, directory: Path, target: Path
) -> tuple[Path, float]:
    """Rerun the run through the per-script loop on the SI plant; write its log; return it and its deviation (m).

    The deviation is the largest distance between the true positions of this rerun and of the
    batched one (``result``, with traces).
    """
    cell: Cell = task.cell
    steps = int(result.end_step[0])
    x0, schedule, rng = run_scenario(task, seed)
    team_cfg = team_config_for(task.team, cell.defence)
    arrays = run_model_loop(team_cfg, x0, schedule, rng, steps)
    if result.traces is None:
        raise ValueError("result: expected a batched run simulated with record_traces=True")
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
    path = logs.save_log(target / f"{key}.npz", logs.run_log_arrays(arrays, poses, schedule, team_cfg, meta))
    return path, deviation
