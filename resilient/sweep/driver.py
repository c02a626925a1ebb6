"""The sweep's driver: configuration file, resume checks, tasks out to the engines, rows in, files written.

Part of :mod:`resilient.sweep`.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import re
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from resilient import __version__
from resilient.method.config_io import save_json, to_dict
from resilient.method.validation import check_bool, check_int

from .batch import default_team_config, run_task, team_config_for
from .engines import default_workers, execute
from .grid import (
    CONFIG_FORMAT,
    RESULT_COLUMNS,
    RUN_COLUMNS,
    ConfigMismatchError,
    SweepConfig,
    Task,
    cells,
    plan_tasks,
    run_key,
)
from .io import DirectoryLock, append_rows, create_table, first_difference, read_table, repair_tail, rewrite_table
from .table import summarise, write_summary

__all__ = ["SweepResult", "config_document", "load_config", "Job", "run_sweep", "finalise"]

logger = logging.getLogger("resilient.sweep")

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


def config_document(config: SweepConfig, team: Any) -> dict[str, Any]:
    """The content of a sweep's ``config.json``: format, package version, the grid and the base team.

    Parameters
    ----------
    config : SweepConfig
        The grid.
    team : dataclass
        The base team configuration (a ``TeamConfig``, or any dataclass ``to_dict`` takes).

    Returns
    -------
    dict
        ``{"format", "resilient_version", "sweep", "team"}``, as plain JSON values.
    """
    # Through JSON once so tuples/lists and numpy scalars compare as they will be read back.
    doc = {
        "format": CONFIG_FORMAT,
        "resilient_version": __version__,
        "sweep": to_dict(config),
        "team": to_dict(team),
    }
    return json.loads(json.dumps(doc))


def load_config(out: str | Path) -> tuple[SweepConfig, dict[str, Any]]:
    """Read ``DIR/config.json``: the :class:`SweepConfig` and the team configuration as a plain dict.

    Parameters
    ----------
    out : path
        A sweep directory.

    Returns
    -------
    config : SweepConfig
        The grid (fields a file written before they existed take their defaults).
    team : dict
        The base team configuration as saved (``resilient.method.config_io.from_dict`` rebuilds it).

    Raises
    ------
    FileNotFoundError
        ``out`` holds no ``config.json``.
    ValueError
        The file is not JSON, not of this format, or holds a value the grid refuses.
    """
    from resilient.method.config_io import from_dict

    path = Path(out) / "config.json"
    expected = f"expected a sweep configuration of format {CONFIG_FORMAT!r}"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"out: {path} not found: {out} is not a sweep directory") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not JSON ({exc}); {expected}") from None
    if not isinstance(doc, dict) or doc.get("format") != CONFIG_FORMAT:
        raise ValueError(f"{path}: {expected}")
    if not isinstance(doc.get("sweep"), dict) or not isinstance(doc.get("team"), dict):
        raise ValueError(f"{path}: no 'sweep' or no 'team' section; {expected}")
    try:
        config = from_dict(SweepConfig, doc["sweep"])
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: sweep: {exc}") from None
    return config, doc["team"]


def _check_resume(path: Path, given: dict[str, Any]) -> None:
    saved = json.loads(path.read_text(encoding="utf-8"))
    if isinstance(saved.get("sweep"), dict):
        # A config.json written before a SweepConfig field existed (e.g. strengths) holds its default.
        defaults = to_dict(SweepConfig())
        saved["sweep"] = {**{k: v for k, v in json.loads(json.dumps(defaults)).items() if k not in saved["sweep"]},
                          **saved["sweep"]}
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
            stacklevel=4,  # run_sweep's caller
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


class Job:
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


# Long: the docstring documents every argument; the body only calls _checked_arguments, _open_sweep, _execute.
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
        Base team configuration (default ``resilient.method.team_step.TeamConfig()``);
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
    resume, workers, team, runner = _checked_arguments(config, team, resume, workers, dask, runner)
    out = Path(out)
    t0 = time.perf_counter()
    with DirectoryLock(out):
        done = _open_sweep(out, config_document(config, team), resume)
        tasks = plan_tasks(config, team, done=done, batch_size=batch_size)
        logger.info("sweep %s: %d runs, %d finished, %d tasks", out, config.total_runs, len(done), len(tasks))
        todo = sum(len(t.runs) for t in tasks)
        bar = _progress(config.total_runs, len(done), progress and todo > 0)
        try:
            new = _execute(tasks, Job(runner), out / "runs.csv", bar, workers=workers, dask=dask)
        finally:
            bar.close()
        paths = finalise(config, out, figures, team=team)
    return SweepResult(
        out=out,
        total_runs=config.total_runs,
        skipped_runs=len(done),
        new_runs=new,
        wall_s=time.perf_counter() - t0,
        figures=tuple(paths),
    )


def _checked_arguments(
    config: Any,
    team: Any,
    resume: Any,
    workers: Any,
    dask: Any,
    runner: Callable[[Task], Sequence[Mapping[str, Any]]] | None,
) -> tuple[bool, int, Any, Callable[[Task], Sequence[Mapping[str, Any]]]]:
    """:func:`run_sweep`'s arguments checked, defaults filled in: ``(resume, workers, team, runner)``."""
    if not isinstance(config, SweepConfig):
        raise TypeError(f"config: expected a SweepConfig, got {type(config).__name__}")
    resume = check_bool("resume", resume)
    workers = default_workers() if workers is None else check_int("workers", workers, low=1)
    if dask is not None and (not isinstance(dask, str) or not dask):
        raise ValueError(f"dask: expected 'local' or a scheduler address, got {dask!r}")
    if team is None:
        team = default_team_config()
    team_config_for(team, config.defences[0])  # refuse a team config without a defence early
    return resume, workers, team, run_task if runner is None else runner


def _open_sweep(out: Path, doc: dict[str, Any], resume: bool) -> set[str]:
    """Start the sweep's files in ``out``, or check them for a resume; return the keys of the finished runs.

    A new sweep writes ``config.json`` (``doc``) and the header of ``runs.csv``. A
    resume checks ``config.json`` against ``doc`` and drops an unfinished last
    line of ``runs.csv`` (with a warning). Called with the directory's lock held.
    """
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
    if not runs_path.exists():
        create_table(runs_path, RUN_COLUMNS)
        return set()
    dropped = repair_tail(runs_path)
    if dropped:
        warnings.warn(
            f"resume: dropped an unfinished line ({dropped} bytes) at the end of {runs_path}",
            RuntimeWarning,
            stacklevel=3,
        )
    return {row["key"] for row in read_table(runs_path, RUN_COLUMNS)}


def _execute(tasks: Sequence[Task], job: Job, runs_path: Path, bar: Any, *, workers: int, dask: str | None) -> int:
    """Run ``tasks`` on the engine, appending each finished batch to ``runs_path``; return the runs done."""
    new = 0
    for _, rows in execute(tasks, job, workers=workers, dask=dask):
        append_rows(runs_path, RUN_COLUMNS, rows)
        new += len(rows)
        bar.update(len(rows))
    return new


def finalise(config: SweepConfig, out: Path, figures: bool = True, *, team: Any = None) -> list[Path]:
    """Sort runs.csv canonically, write summary.csv (consensus radii of ``team``) and the figures."""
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
    summary = summarise(ordered, config, team)
    write_summary(summary, out / "summary.csv")
    if not figures:
        return []
    from .plot import plot_consensus_rates

    return plot_consensus_rates(summary, config, out / "figures")
