"""Dry-run a Robotarium script on our ``rps`` and summarise what happened.

``run_script`` starts ``python -m resilient.run.dry_run SCRIPT`` in a subprocess
whose working directory is the run's output folder, so every file the script
writes (its ``.npz`` log, a video) lands there, exactly as the testbed
collects a script's data files. The launcher (this module's ``__main__``)
behaves as ``python SCRIPT`` would - the script's folder first on
``sys.path`` so companion modules import, ``__name__ == "__main__"``,
``sys.argv[0]`` the script - and in addition

* counts the steps of every ``rps.robotarium.Robotarium`` and stops the
  script once it exceeds ``max_sim_time_s`` of simulated time (the testbed
  stops experiments at 900 s), so a loop that never ends is reported, not
  waited for;
* asks each Robotarium for its ``validation_report()`` at the end, whether
  or not the script reached ``r.debug()``, and writes it with the exit
  status and any exception to ``_launch.json`` in the output folder;
* with numba installed (the ``fast`` extra), lends the script's teams the
  host's compiled DoA rows (:mod:`resilient.method.host_kernels`), the ones
  built ahead of time (:mod:`resilient.simulation.doa_ahead`: built on the
  first run on a machine, 5-10 s, then imported in milliseconds, numba not
  loaded): the same numbers, bit for bit. ``RESILIENT_KERNEL=numpy`` keeps
  numpy; ``numba`` lends numba's just-in-time rows where the built ones
  cannot be had (about 1 s of load a run). The summary's ``doa_kernel``
  says which ran;
* lends them scipy's solution of their filter's Riccati equation, remembered
  in the host's cache folder (:mod:`resilient.simulation.dare_memo`: a run
  whose model was solved before does not import ``scipy.linalg``, 0.2-0.3 s);
  the summary's ``dare`` counts the solutions restored and solved.

Environment of the subprocess (the ``rps`` contract): ``RPS_HEADLESS=1``
(Agg canvas; figure objects kept) unless ``show``; ``RPS_SHOW_FIGURE``;
``RPS_REALTIME=0`` unless ``realtime``; ``RPS_VIDEO`` (absolute) when a video
is asked for (``RunOptions.video``), else unset; ``RPS_REPORT`` (``rps_report.json``, written by ``debug()``); and
``RESILIENT_SEED`` when a seed is given (read by our experiment scripts).

:func:`summarize` turns a run into the dict written as ``summary.json``:
validation (``verdict``, ``errors`` ...) for any script, plus the method's
results (consensus, detections, false alarms) when the script saved one of
our logs (:mod:`resilient.method.log_writer`).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import os
import subprocess
import sys
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from resilient.method.config_io import atomic_write_text
from resilient.method.constants import TIME_STEP
from resilient.method.validation import check_bool, check_int, check_real

if TYPE_CHECKING:  # the memo is imported when lent, in the child only
    from resilient.simulation.dare_memo import DareMemo

__all__ = [
    "RunOptions",
    "RunResult",
    "default_out_dir",
    "run_script",
    "summarize",
    "write_summary",
    "LAUNCH_FILE",
    "RPS_REPORT_FILE",
    "STDOUT_FILE",
    "SUMMARY_FILE",
]

LAUNCH_FILE = "_launch.json"
RPS_REPORT_FILE = "rps_report.json"
STDOUT_FILE = "stdout.txt"
SUMMARY_FILE = "summary.json"


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """How to dry-run a script.

    Attributes
    ----------
    seed : int or None
        Exported as ``RESILIENT_SEED`` (our experiment scripts read it; others ignore it).
    realtime : bool
        Pace steps to ``TIME_STEP`` of wall time (``RPS_REALTIME=1``).
    show : bool
        Show the figure on screen (``RPS_SHOW_FIGURE=1``, not headless).
    video : str or None
        Record a video to this path (``RPS_VIDEO`` of the script), relative to the
        caller's folder (resolved before the script starts in ``out_dir``). None: no
        video, whatever the caller's own ``RPS_VIDEO`` says (so ``resilient check``'s
        dry run never records one); ``resilient run`` turns a ``RPS_VIDEO`` set around
        it into this option.
    timeout_s : float or None
        Wall-clock limit of the subprocess (s); ``None`` for none.
    max_sim_time_s : float or None
        Stop the script after this much simulated time (s); ``None`` for no limit.
    echo : bool
        Pass the script's output through to our stdout while it runs.
    figures : bool
        Draw the report figures of our log (if any) into the output folder.
    env : tuple of (str, str)
        Extra environment variables for the script.
    """

    seed: int | None = None
    realtime: bool = False
    show: bool = False
    video: str | None = None
    timeout_s: float | None = None
    max_sim_time_s: float | None = 900.0
    echo: bool = True
    figures: bool = True
    env: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.seed is not None:
            check_int("seed", self.seed, low=0)
        for name in ("realtime", "show", "echo", "figures"):
            check_bool(name, getattr(self, name))
        if self.video is not None and not isinstance(self.video, str):
            raise TypeError(f"video: expected a path string or None, got {type(self.video).__name__}")
        if self.timeout_s is not None:
            check_real("timeout_s", self.timeout_s, low=0.0, low_open=True)
        if self.max_sim_time_s is not None:
            check_real("max_sim_time_s", self.max_sim_time_s, low=0.0, low_open=True)
        for i, kv in enumerate(self.env):
            if not (isinstance(kv, tuple) and len(kv) == 2 and all(isinstance(s, str) for s in kv)):
                raise TypeError(f"env[{i}]: expected a (name, value) pair of str, got {kv!r}")


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What a dry run left behind.

    Attributes
    ----------
    script : pathlib.Path
        The script (absolute).
    out_dir : pathlib.Path
        Its working directory (absolute).
    returncode : int
        Exit status of the subprocess (negative: killed by a signal).
    wall_time_s : float
        Wall time of the whole subprocess, interpreter start and rps start-up drive included (s).
    timed_out : bool
        The wall-clock timeout killed it.
    launch : dict
        The launcher's record (``_launch.json``): steps, reports, exception; empty if it wrote none.
    video : pathlib.Path or None
        The video this run wrote (``RunOptions.video``, or the GIF rps records
        instead of an ``.mp4`` when ffmpeg is missing); None when none was written.
    """

    script: Path
    out_dir: Path
    returncode: int
    wall_time_s: float
    timed_out: bool
    launch: dict[str, Any]
    video: Path | None = None


def default_out_dir(script: str | os.PathLike[str], root: str | os.PathLike[str] = "runs") -> Path:
    """``root/<script stem>-<YYYYmmdd-HHMMSS>`` (a suffix ``-2``, ``-3``... if it exists)."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{Path(script).stem}-{stamp}"
    out, i = base, 1
    while out.exists():
        i += 1
        out = base.with_name(f"{base.name}-{i}")
    return out


def _child_env(options: RunOptions, out_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["RPS_HEADLESS"] = "0" if options.show else "1"
    env["RPS_SHOW_FIGURE"] = "1" if options.show else "0"
    env["RPS_REALTIME"] = "1" if options.realtime else "0"
    env["RPS_REPORT"] = str(out_dir / RPS_REPORT_FILE)
    if not options.show:
        env["MPLBACKEND"] = "Agg"
    elif env.get("MPLBACKEND", "").lower() == "agg":
        # A headless default inherited from the caller (e.g. a test run) would hide the window.
        del env["MPLBACKEND"]
    if options.video:
        env["RPS_VIDEO"] = str(Path(options.video).resolve())
    else:
        env.pop("RPS_VIDEO", None)
    if options.seed is not None:
        env["RESILIENT_SEED"] = str(options.seed)
    env["RESILIENT_LAUNCH_REPORT"] = str(out_dir / LAUNCH_FILE)
    env["RESILIENT_MAX_SIM_TIME_S"] = "" if options.max_sim_time_s is None else repr(float(options.max_sim_time_s))
    env["PYTHONUNBUFFERED"] = "1"
    env.update(dict(options.env))
    return env


def run_script(
    script: str | os.PathLike[str],
    out_dir: str | os.PathLike[str] | None = None,
    options: RunOptions | None = None,
) -> RunResult:
    """Dry-run ``script`` in a subprocess with ``out_dir`` as its working directory.

    Parameters
    ----------
    script : path-like
        Any Robotarium-style script.
    out_dir : path-like, optional
        Working directory (created); default :func:`default_out_dir`.
    options : RunOptions, optional
        Defaults: headless, no pacing, 900 s simulated-time limit, output echoed.

    Returns
    -------
    RunResult
        The stdout+stderr of the script is in ``out_dir/stdout.txt``.
    """
    options = options or RunOptions()
    if not isinstance(options, RunOptions):
        raise TypeError(f"options: expected RunOptions, got {type(options).__name__}")
    script = Path(script).resolve()
    if not script.is_file():
        raise FileNotFoundError(f"script: no such file {script}")
    out = Path(out_dir if out_dir is not None else default_out_dir(script)).resolve()
    out.mkdir(parents=True, exist_ok=True)
    for stale in (LAUNCH_FILE, RPS_REPORT_FILE):
        (out / stale).unlink(missing_ok=True)
    env = _child_env(options, out)
    cmd = [sys.executable, "-m", "resilient.run.dry_run", str(script)]
    started = time.time()
    t0 = time.perf_counter()
    timed_out = False
    with open(out / STDOUT_FILE, "wb") as log:
        proc = subprocess.Popen(
            cmd, cwd=out, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
        )
        assert proc.stdout is not None
        deadline = None if options.timeout_s is None else t0 + options.timeout_s
        try:
            _pump(proc, log, options.echo, deadline)
        except TimeoutError:
            timed_out = True
            proc.kill()
        except BaseException:
            # Ctrl-C or an error on our side: never leave the script running behind us.
            proc.kill()
            proc.wait()
            raise
        finally:
            proc.stdout.close()  # our end of the pipe (left to the garbage collector, it warns)
        proc.wait()
    wall = time.perf_counter() - t0
    launch: dict[str, Any] = {}
    try:
        launch = json.loads((out / LAUNCH_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    return RunResult(
        script=script,
        out_dir=out,
        returncode=proc.returncode,
        wall_time_s=wall,
        timed_out=timed_out,
        launch=launch,
        video=_video_written(options.video, started),
    )


def _video_written(requested: str | None, since: float) -> Path | None:
    """The video file this run wrote: the requested one or its GIF fallback, modified after ``since``."""
    if not requested:
        return None
    path = Path(requested).resolve()
    for candidate in (path, path.with_suffix(".gif")):
        try:
            if candidate.stat().st_mtime >= since - 1.0:  # file-system timestamps are coarse
                return candidate
        except OSError:
            continue
    return None


def _pump(proc: subprocess.Popen, log: Any, echo: bool, deadline: float | None) -> None:
    """Copy the child's output to the log file (and our stdout) until it exits or the deadline passes."""
    import selectors

    if proc.stdout is None:
        raise ValueError("proc: expected a process started with stdout=PIPE")
    fd = proc.stdout.fileno()
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        while True:
            timeout = None if deadline is None else max(0.0, deadline - time.perf_counter())
            if deadline is not None and timeout == 0.0:
                raise TimeoutError
            if not sel.select(timeout):
                continue
            chunk = os.read(fd, 65536)
            if not chunk:
                return
            log.write(chunk)
            if echo:
                try:
                    sys.stdout.buffer.write(chunk)
                    sys.stdout.flush()
                except BrokenPipeError:
                    # Our reader went away: the script runs on and its output still goes to the log.
                    echo = False


# ----------------------------------------------------------------------------- summary


def _validation_part(result: RunResult) -> dict[str, Any]:
    reports = result.launch.get("reports") or []
    report = reports[0] if reports else None
    if report is None:
        try:
            report = json.loads((result.out_dir / RPS_REPORT_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            report = None
    part: dict[str, Any] = {
        "n_robots": None,
        "steps": None,
        "sim_time_s": None,
        "verdict": None,
        "errors": {"robots_too_close": None, "robots_outside_boundaries": None, "exceeded_actuator_limits": None},
        "actuator_limit_fraction": None,
        "first_error_step": None,
        "step_compute_s": None,
        "rps_wall_time_s": None,
        "startup": None,
    }
    if report:
        part["n_robots"] = report.get("n_robots")
        part["steps"] = report.get("iterations")
        part["sim_time_s"] = report.get("duration_s")
        part["verdict"] = report.get("verdict")
        part["errors"] = {k: (report.get("errors") or {}).get(k) for k in part["errors"]}
        part["actuator_limit_fraction"] = report.get("actuator_limit_fraction")
        part["first_error_step"] = report.get("first_error_step")
        part["step_compute_s"] = report.get("step_compute_s")
        part["rps_wall_time_s"] = report.get("wall_time_s")
        # steps, wall_time_s, source ("computed", "restored" from rps's start-up cache, "skipped"), ...
        part["startup"] = report.get("startup")
        if part["sim_time_s"] is None and isinstance(part["steps"], int):
            part["sim_time_s"] = part["steps"] * TIME_STEP
    if len(reports) > 1:
        part["other_robotariums"] = reports[1:]
    return part


def summarize(result: RunResult, *, figures: bool = False) -> dict[str, Any]:
    """Return the summary of a dry run (the content of ``summary.json``).

    Keys always present: ``script``, ``out_dir``, ``returncode``, ``timed_out``,
    ``step_limit_hit``, ``exception``, ``n_robots``, ``steps``, ``sim_time_s``,
    ``wall_time_s`` (subprocess wall time, start-up included), ``realtime_factor``
    (``sim_time_s / wall_time_s``), ``verdict`` ("ok" | "warnings" | "errors",
    ``None`` when no Robotarium stepped), ``errors`` (``robots_too_close``,
    ``robots_outside_boundaries``, ``exceeded_actuator_limits``), ``debug_called``,
    ``log`` (None or the log's file name), ``video`` (None or the path of the
    video written), ``startup`` (None, or the report's start-up entry:
    ``steps``, ``wall_time_s``, ``source`` ``"computed"`` / ``"restored"`` /
    ``"skipped"``, ...), ``doa_kernel`` (``"numpy"``, ``"numba-aot"`` or ``"numba"``: the DoA
    rows the host lent the script's teams, :func:`resilient.simulation.kernels.lend_to_teams`;
    the same numbers), ``dare`` (None without a cache folder, else ``{"restored": k, "solved": m}``:
    the steady-state filters' Riccati equations read from the host's memo and solved by scipy,
    :mod:`resilient.simulation.dare_memo`; the same numbers). With one of our logs, the keys of
    :func:`resilient.report.figures.summarize_log` are added (``consensus``,
    ``consensus_criterion``, ``time_to_consensus_s``, ``attacked``,
    ``detections``, ``false_alarms`` ...). With ``figures=True`` the report
    figures are drawn into the output folder and listed under ``figures``.
    """
    launch = result.launch
    summary: dict[str, Any] = {
        "script": str(result.script),
        "out_dir": str(result.out_dir),
        "returncode": result.returncode,
        "timed_out": result.timed_out,
        "step_limit_hit": bool(launch.get("step_limit_hit", False)),
        "exception": launch.get("exception"),
        "exception_line": launch.get("exception_line"),
        "debug_called": launch.get("debug_called"),
        "doa_kernel": launch.get("doa_kernel"),
        "dare": launch.get("dare"),
    }
    summary.update(_validation_part(result))
    summary["wall_time_s"] = round(result.wall_time_s, 4)
    sim = summary.get("sim_time_s")
    summary["realtime_factor"] = (
        round(sim / result.wall_time_s, 3) if isinstance(sim, (int, float)) and result.wall_time_s > 0 else None
    )
    summary["video"] = None if result.video is None else str(result.video)
    summary["log"] = None
    from resilient.method import log_writer as logs
    from resilient.report import log_reader

    found = log_reader.find_logs(result.out_dir)
    if found:
        from resilient.report import figures as report

        summary["log"] = found[0].name
        if len(found) > 1:
            summary["other_logs"] = [p.name for p in found[1:]]
        try:
            log = log_reader.load_log(found[0])
        except logs.LogFormatError as exc:
            summary["log_error"] = str(exc)
        else:
            summary.update(report.summarize_log(log))
            if figures:
                paths = report.draw_all(log, result.out_dir)
                summary["figures"] = [str(Path(p).relative_to(result.out_dir)) for p in paths]
    return _json_safe(summary)


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", 1) == 0:
        return _json_safe(value.item())
    return value


def write_summary(summary: Mapping[str, Any], out_dir: str | os.PathLike[str]) -> Path:
    """Write ``summary`` as ``out_dir/summary.json`` (atomically); return the path."""
    path = Path(out_dir) / SUMMARY_FILE
    atomic_write_text(path, json.dumps(_json_safe(dict(summary)), indent=2) + "\n")
    return path


# ----------------------------------------------------------------------------- launcher (child side)


class _StepLimitExceeded(BaseException):
    """Raised inside ``Robotarium.step`` once the simulated-time limit is passed.

    A BaseException: scripts' ``except Exception`` do not swallow it.
    """


def _install_hooks(state: dict[str, Any], max_steps: int | None) -> None:
    """Count steps and remember instances of ``rps.robotarium.Robotarium`` (our rps, in this process only)."""
    import rps.robotarium as rr

    cls = rr.Robotarium
    orig_init, orig_step, orig_debug = cls.__init__, cls.step, getattr(cls, "debug", None)

    def __init__(self, *args, **kwargs):
        orig_init(self, *args, **kwargs)
        state["instances"].append(self)

    def step(self, *args, **kwargs):
        starting = getattr(self, "initializing", False)  # rps's start-up drive steps too, as the official's
        out = orig_step(self, *args, **kwargs)
        if starting:
            return out
        state["steps"] += 1
        if max_steps is not None and state["steps"] > max_steps:
            state["step_limit_hit"] = True
            raise _StepLimitExceeded(f"stopped after {state['steps']} steps: over the simulated-time limit")
        return out

    def debug(self, *args, **kwargs):
        state["debug_called"] = True
        return orig_debug(self, *args, **kwargs)

    cls.__init__ = __init__
    cls.step = step
    if orig_debug is not None:
        cls.debug = debug


def _exception_line(exc: BaseException, script: str) -> int | None:
    tb = traceback.extract_tb(exc.__traceback__)
    lines = [fr.lineno for fr in tb if os.path.abspath(fr.filename) == script]
    return lines[-1] if lines else None


def _lend_kernels(state: dict[str, Any]) -> DareMemo | None:
    """Lend the host's kernels to the script's teams (the same numbers); return the Riccati memo or None.

    The compiled DoA rows when asked (``RESILIENT_KERNEL``; a bad value is a
    ValueError), recorded in ``state["doa_kernel"]``, and the filter's Riccati
    equation as scipy solved it before on this machine (no ``scipy.linalg`` import).
    """
    from resilient.simulation import dare_memo
    from resilient.simulation.kernels import lend_to_teams

    state["doa_kernel"] = lend_to_teams()
    return dare_memo.lend_to_teams()


def _launch(argv: list[str]) -> int:
    """Child side of :func:`run_script`: run the script as ``python SCRIPT`` would, with step counting."""
    import runpy

    if not argv:
        print("usage: python -m resilient.run.dry_run SCRIPT [ARGS...]", file=sys.stderr)
        return 2
    script = os.path.abspath(argv[0])
    report_path = os.environ.get("RESILIENT_LAUNCH_REPORT")
    limit = os.environ.get("RESILIENT_MAX_SIM_TIME_S", "")
    max_steps = None
    if limit:
        # Steps of TIME_STEP seconds; one step of slack so a script of exactly the limit passes.
        max_steps = int(math.ceil(float(limit) / TIME_STEP)) + 1
    state: dict[str, Any] = {"instances": [], "steps": 0, "step_limit_hit": False, "debug_called": False}
    try:
        source = Path(script).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        print(f"cannot read {script}: {exc}", file=sys.stderr)
        return 2
    if "rps" in source:
        try:
            _install_hooks(state, max_steps)
        except Exception as exc:  # rps missing or unusual: run without hooks
            state["hook_error"] = f"{type(exc).__name__}: {exc}"
    try:
        memo = _lend_kernels(state)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    sys.argv = [script, *argv[1:]]
    sys.path[0] = os.path.dirname(script)
    code = 0
    exc_text = None
    exc_line = None
    try:
        runpy.run_path(script, run_name="__main__")
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        if exc.code is not None and not isinstance(exc.code, int):
            print(exc.code, file=sys.stderr)
    except _StepLimitExceeded as exc:
        code = 3
        exc_text = str(exc)
        exc_line = _exception_line(exc, script)
    except BaseException as exc:
        traceback.print_exc()
        code = 1
        exc_text = f"{type(exc).__name__}: {exc}"
        exc_line = _exception_line(exc, script)
    reports = []
    for inst in state["instances"]:
        try:
            reports.append(inst.validation_report())
        except Exception as exc:  # an instance that never started: record why
            reports.append({"error": f"{type(exc).__name__}: {exc}"})
    record = {
        "script": script,
        "exit_code": code,
        "steps": state["steps"],
        "step_limit_hit": state["step_limit_hit"],
        "max_steps": max_steps,
        "debug_called": state["debug_called"],
        "exception": exc_text,
        "exception_line": exc_line,
        "reports": reports,
        "hook_error": state.get("hook_error"),
        "doa_kernel": state.get("doa_kernel"),
        "dare": None if memo is None else {"restored": memo.restored, "solved": memo.solved},
    }
    if report_path:
        try:
            atomic_write_text(report_path, json.dumps(_json_safe(record), indent=2, default=str) + "\n")
        except OSError as exc:
            print(f"cannot write {report_path}: {exc}", file=sys.stderr)
    sys.stdout.flush()
    return code


if __name__ == "__main__":
    sys.exit(_launch(sys.argv[1:]))
