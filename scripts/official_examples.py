"""Every official example, side by side: each runs headless on the official simulator and on our ``rps``.

For each example script of the official simulator V2 (``PATH/rps/examples``,
19 files besides the companion module ``uni_ekf.py``) this runs

* the **official**: ``OFFICIAL_PYTHON SCRIPT`` with ``PYTHONPATH=PATH``;
* **ours**: ``python SCRIPT`` (this interpreter, whose ``rps`` is ``rps_shim/``)
  on the very same file, with ``RPS_HEADLESS=1 RPS_REALTIME=0``;
* ``resilient run SCRIPT`` (ours, through the dry-run launcher);
* optionally (``--sides ... testbed``) ours again with ``RPS_CERTIFICATE=testbed``,
  the certificate that solves the official's own cvxopt problem;

each in its own temporary working directory (scripts that save ``.npy`` /
``.npz`` / ``.png`` files write them there; nothing is copied or edited), with
``MPLBACKEND=Agg``, the same seed of the global ``np.random`` and ``random``,
and a wall-clock limit per run. Scripts that read files next to themselves
(``GTLogo.png``) find them, since the official file runs in place.

How the official is made headless without touching its files: a generated
``sitecustomize.py`` (put first on the child's ``PYTHONPATH``) runs before the
script and, in that process only, wraps ``rps.robotarium.Robotarium.__init__``
so that ``sim_in_real_time=False`` (the official busy-waits each step
otherwise), turns ``FigureCanvasBase.draw_idle`` and ``plt.show`` into no-ops
(the figure and its artists still exist, ``savefig`` still renders; the Agg
canvas is simply not re-rendered every step, like our headless figure), and
records ``r._errors`` and the step count when ``debug()`` runs, for the full
tally (the official's debug text omits the actuator count when there are hard
errors). For every child it seeds ``np.random`` and ``random`` (``--seed``)
so the official and ours see the same random poses. Ours gets the same
``draw_idle``/``plt.show`` no-ops, so a script's own figures cost the same on
both sides (the EKF example draws two of its own every step), and both sides
run with one BLAS thread (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``,
``MKL_NUM_THREADS`` = 1 unless set): spinning BLAS threads made the
official's wall time swing 4x between runs on the shared 2-core machine.

Recorded per run: steps (from ``Your simulation took approximately X real
seconds``: X / 0.033), the tally printed by ``debug()`` (collisions,
boundary, actuator) and the full tally, the verdict line, wall and CPU time
(the child's own, from ``wait4``), exit status; per example the first line where the two stdouts differ.

The official side does not depend on our code: ``--reuse FILE`` takes the
official records (stdout included) from an earlier ``--out FILE`` and runs
only the other sides.

Usage::

    python scripts/official_examples.py --official /work/official \\
        --python /work/venv-official/bin/python --out official_examples.json
    python scripts/official_examples.py --official /work/official --reuse official_examples.json \\
        --sides ours resilient testbed --out official_examples.json
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "TIME_STEP_S",
    "SIDES",
    "VERDICTS",
    "RunRecord",
    "find_examples",
    "parse_debug",
    "first_difference",
    "run_one",
    "markdown_table",
    "load_records",
    "official_root",
    "run_examples",
    "main",
]

TIME_STEP_S = 0.033
#: What can be run: the official, ours, ``resilient run`` (ours), ours with ``RPS_CERTIFICATE=testbed``.
SIDES = ("official", "ours", "resilient", "testbed")
#: The three verdict lines of ``debug()`` and their short names.
VERDICTS = {
    "No errors or warnings in your simulation!  Your script will run on the Robotarium!": "ok",
    "No hard errors detected, your script will run on the Robotarium!": "warnings",
    "Errors detected, your script will NOT run on the Robotarium!": "errors",
}
_TOOK = re.compile(r"Your simulation took approximately ([0-9.]+) real seconds to execute\.")
_WARN = re.compile(r"WARNING: (\d+) out of (\d+) \(~\d+%\) timesteps had velocity command")
_CLOSE = re.compile(r"Simulation had (\d+) time steps where robots were too close")
_OUT = re.compile(r"Simulation had (\d+) time steps where robots were outside boundaries")
_NOT_RUN = "not run"
_BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_ERROR_KEYS = ("robots_too_close", "robots_outside_boundaries", "exceeded_actuator_limits")

# Runs in each child before its script (our own code, generated into a temporary folder).
_SITECUSTOMIZE = '''\
import json
import os
import random

import numpy


def _quiet(plt):
    from matplotlib.backend_bases import FigureCanvasBase

    FigureCanvasBase.draw_idle = lambda self, *args, **kwargs: None
    plt.show = lambda *args, **kwargs: None


def _quiet_canvases():
    # Both sides: a script's own figures are not re-rendered at every draw_idle (savefig still
    # renders). Patched when pyplot is first imported, not before: importing it here would
    # charge a script that never plots (and a simulator that never imports it) for pyplot.
    import importlib.abc
    import importlib.util
    import sys

    if "matplotlib.pyplot" in sys.modules:
        _quiet(sys.modules["matplotlib.pyplot"])
        return

    class _OnPyplot(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name != "matplotlib.pyplot":
                return None
            sys.meta_path.remove(self)
            spec = importlib.util.find_spec(name)
            run = spec.loader.exec_module

            def exec_module(module):
                run(module)
                _quiet(module)

            spec.loader.exec_module = exec_module
            return spec

    sys.meta_path.insert(0, _OnPyplot())


def _headless_official():
    _quiet_canvases()
    import rps.robotarium as rr

    init, debug = rr.Robotarium.__init__, rr.Robotarium.debug

    def __init__(self, *args, **kwargs):
        kwargs["sim_in_real_time"] = False
        init(self, *args, **kwargs)

    def _debug(self):
        debug(self)
        path = os.environ.get("OFFICIAL_EXAMPLES_TALLY")
        if path:
            errors = {k: int(v) for k, v in getattr(self, "_errors", {}).items()}
            with open(path, "w", encoding="utf-8") as fh:
                json.dump({"iterations": int(self._iteration), "errors": errors}, fh)

    rr.Robotarium.__init__ = __init__
    rr.Robotarium.debug = _debug


if os.environ.get("OFFICIAL_EXAMPLES_PATCH") == "1":
    _headless_official()
elif os.environ.get("OFFICIAL_EXAMPLES_PATCH") == "canvases":
    _quiet_canvases()
_seed = os.environ.get("OFFICIAL_EXAMPLES_SEED", "")
if _seed:
    numpy.random.seed(int(_seed))
    random.seed(int(_seed))
'''


@dataclass
class RunRecord:
    """One run of one example on one simulator.

    Attributes
    ----------
    steps : int or None
        Steps from the ``Your simulation took approximately X`` line (X / 0.033), start-up included.
    tally : dict
        Counts printed by ``debug()``: ``robots_too_close``, ``robots_outside_boundaries``,
        ``exceeded_actuator_limits`` (None where the text does not say).
    full_tally : dict or None
        All three counts, from the simulator itself (report file / patched ``debug``).
    verdict : str or None
        ``ok``, ``warnings`` or ``errors``; None when ``debug()`` printed no verdict.
    verdict_line : str or None
        The verdict line as printed.
    wall_s : float
        Wall time of the run (s).
    cpu_s : float
        CPU time of the run (user + system, s): on a shared machine the steadier measure.
    exit_code : int or None
        Exit status (None when killed at the time limit).
    timed_out : bool
    error : str or None
        Last line of stderr when the run failed.
    stdout : list of str
        The run's stdout lines.
    stderr_tail : list of str
        The last lines of its stderr (warnings, tracebacks).
    """

    steps: int | None = None
    tally: dict[str, int | None] = field(default_factory=dict)
    full_tally: dict[str, int] | None = None
    verdict: str | None = None
    verdict_line: str | None = None
    wall_s: float = 0.0
    cpu_s: float | None = None
    exit_code: int | None = None
    timed_out: bool = False
    error: str | None = None
    stdout: list[str] = field(default_factory=list)
    stderr_tail: list[str] = field(default_factory=list)


def find_examples(root: Path) -> list[Path]:
    """The official example scripts under ``root/rps/examples`` (sorted; package files and ``uni_ekf.py`` left out)."""
    folder = root / "rps" / "examples"
    if not folder.is_dir():
        raise FileNotFoundError(f"--official: no rps/examples folder under {root}")
    return sorted(p for p in folder.rglob("*.py") if p.name not in ("__init__.py", "uni_ekf.py"))


def parse_debug(lines: list[str]) -> dict[str, Any]:
    """Steps, verdict and printed tally from the lines of a ``debug()`` output (the last one printed wins).

    Returns
    -------
    dict
        ``steps`` (int or None), ``verdict``, ``verdict_line`` and ``tally`` (see :class:`RunRecord`).
    """
    out: dict[str, Any] = {"steps": None, "verdict": None, "verdict_line": None,
                           "tally": dict.fromkeys(_ERROR_KEYS)}
    for line in lines:
        text = line.strip()
        m = _TOOK.search(text)
        if m:
            out["steps"] = int(round(float(m.group(1)) / TIME_STEP_S))
            out["tally"] = dict.fromkeys(_ERROR_KEYS)
        if text in VERDICTS:
            out["verdict"], out["verdict_line"] = VERDICTS[text], text
            if out["verdict"] != "errors":
                # Hard errors are printed only when there are some; the actuator count only without them.
                out["tally"]["robots_too_close"] = out["tally"]["robots_outside_boundaries"] = 0
            if out["verdict"] == "ok":
                out["tally"]["exceeded_actuator_limits"] = 0
        for key, pattern in (("exceeded_actuator_limits", _WARN), ("robots_too_close", _CLOSE),
                             ("robots_outside_boundaries", _OUT)):
            m = pattern.search(text)
            if m:
                out["tally"][key] = int(m.group(1))
        if out["verdict"] == "errors" and text.startswith("Please fix the noted errors"):
            for key in ("robots_too_close", "robots_outside_boundaries"):
                if out["tally"][key] is None:
                    out["tally"][key] = 0
    return out


def first_difference(a: list[str], b: list[str]) -> tuple[int, str | None, str | None] | None:
    """The first line (1-based number, line of ``a``, line of ``b``) where two outputs differ; None if identical."""
    for i in range(max(len(a), len(b))):
        x = a[i] if i < len(a) else None
        y = b[i] if i < len(b) else None
        if x != y:
            return i + 1, x, y
    return None


def _run(cmd: list[str], env: dict[str, str], cwd: Path,
         timeout_s: float) -> tuple[int | None, str, str, float, bool, float]:
    """Run ``cmd``: exit code (None when killed at the limit), stdout, stderr, wall s, timed out, CPU s.

    The CPU time (user + system) is the child's own, from ``wait4``: threads running other
    examples at the same time do not mix into it, as they would in ``RUSAGE_CHILDREN``.
    """
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as out_f, tempfile.TemporaryFile() as err_f:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=out_f, stderr=err_f)
        timed_out = False
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - t0 > timeout_s:
                proc.kill()
                _, status, usage = os.wait4(proc.pid, 0)
                timed_out = True
                break
            time.sleep(0.01)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, so Popen must not wait again
        code: int | None = None if timed_out else proc.returncode
        out_f.seek(0)
        err_f.seek(0)
        out, err = out_f.read(), err_f.read()
    cpu = usage.ru_utime + usage.ru_stime
    return code, out.decode("utf-8", "replace"), err.decode("utf-8", "replace"), wall, timed_out, cpu


def _base_env(site_dir: Path, seed: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("RPS_", "OFFICIAL_EXAMPLES_"))}
    env.pop("PYTHONPATH", None)
    env.update(MPLBACKEND="Agg", PYTHONUNBUFFERED="1", OFFICIAL_EXAMPLES_SEED=str(seed))
    # One BLAS thread on both sides unless the caller chose: idle OpenBLAS threads spin, and on a
    # shared 2-core machine they made the official's wall time swing 4x from one run to the next.
    for var in _BLAS_THREAD_VARS:
        env.setdefault(var, "1")
    env["PYTHONPATH"] = str(site_dir)
    return env


def run_one(script: Path, side: str, *, python: str, official_root: Path, site_dir: Path, seed: int,
            timeout_s: float, ours_env: dict[str, str] | None = None) -> RunRecord:
    """Run ``script`` on one side (one of :data:`SIDES`) in a fresh temporary folder.

    ``ours_env`` adds variables to our sides' environment (e.g. ``RPS_STARTUP_CACHE``); by default
    ours runs with the start-up cache off, so every run pays the start-up drive as the official does.
    """
    env = _base_env(site_dir, seed)
    if side != "official":
        env.update({"RPS_STARTUP_CACHE": "0", **(ours_env or {})})
    with tempfile.TemporaryDirectory(prefix=f"ex-{side}-") as tmp:
        cwd = Path(tmp)
        full: dict[str, int] | None = None
        if side == "official":
            env["PYTHONPATH"] = os.pathsep.join((str(site_dir), str(official_root)))
            env["OFFICIAL_EXAMPLES_PATCH"] = "1"
            env["OFFICIAL_EXAMPLES_TALLY"] = str(cwd / "_tally.json")
            cmd = [python, str(script)]
        elif side in ("ours", "testbed"):
            env.update(RPS_HEADLESS="1", RPS_REALTIME="0", RPS_REPORT=str(cwd / "_report.json"))
            env["OFFICIAL_EXAMPLES_PATCH"] = "canvases"
            if side == "testbed":
                env["RPS_CERTIFICATE"] = "testbed"
            cmd = [python, str(script)]
        elif side == "resilient":
            run_dir = cwd / "run"
            cmd = [python, "-c", "import sys; from resilient.cli.main import main; sys.exit(main())", "run",
                   str(script), "--out", str(run_dir), "--quiet", "--no-figures", "--timeout", str(timeout_s)]
        else:
            raise ValueError(f"side: expected one of {', '.join(SIDES)}, got {side!r}")
        code, out, err, wall, timed_out, cpu = _run(cmd, env, cwd, timeout_s + 30.0)
        rec = RunRecord(wall_s=round(wall, 2), cpu_s=round(cpu, 2), exit_code=code, timed_out=timed_out,
                        stdout=out.splitlines(),
                        stderr_tail=[ln[:300] for ln in err.splitlines() if ln.strip()][-4:])
        if side == "resilient":
            try:
                summary = json.loads((cwd / "run" / "summary.json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                summary = {}
            rec.steps = summary.get("steps")
            rec.verdict = summary.get("verdict")
            errors = summary.get("errors") or {}
            if any(errors.get(k) is not None for k in _ERROR_KEYS):
                full = {k: int(errors.get(k) or 0) for k in _ERROR_KEYS}
            rec.tally = dict(full) if full else dict.fromkeys(_ERROR_KEYS)
            rec.full_tally = full
            if summary.get("exception"):
                rec.error = str(summary["exception"])
            return rec
        parsed = parse_debug(rec.stdout)
        rec.steps, rec.verdict, rec.verdict_line, rec.tally = (
            parsed["steps"], parsed["verdict"], parsed["verdict_line"], parsed["tally"])
        report = cwd / ("_tally.json" if side == "official" else "_report.json")
        try:
            data = json.loads(report.read_text(encoding="utf-8"))
            counts = data.get("errors") or {}
            full = {k: int(counts.get(k) or 0) for k in _ERROR_KEYS}
        except (OSError, ValueError):
            full = None
        rec.full_tally = full
        if code != 0:
            lines = [ln for ln in err.splitlines() if ln.strip()]
            rec.error = lines[-1][:200] if lines else ("timed out" if timed_out else f"exit {code}")
        return rec


def _tally_text(rec: RunRecord) -> str:
    t = rec.full_tally or rec.tally
    return "/".join("?" if t.get(k) is None else str(t.get(k)) for k in _ERROR_KEYS)


def _status(rec: RunRecord) -> str:
    if rec.error == _NOT_RUN:
        return "not run"
    if rec.timed_out:
        return "timed out"
    if rec.exit_code != 0:
        return f"exit {rec.exit_code}"
    return rec.verdict or "no debug()"


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The side-by-side table: one row per example (``rows`` as built by :func:`main`)."""
    testbed = any(row.get("testbed") is not None for row in rows)
    head = ("| example | steps official / ours | tally c/b/a official / ours | verdict official / ours "
            "| `resilient run` | wall s official / ours | stdout")
    head += " | ours, testbed certificate: steps, tally, stdout |" if testbed else " |"
    cols = 8 if testbed else 7
    body = []
    for row in rows:
        o, u, r, t = row["official"], row["ours"], row["resilient"], row.get("testbed")
        # `resilient run` exits 1 for the verdict "errors": show the verdict, and the exit status only otherwise.
        res = "-" if r is None else (r.verdict if r.verdict is not None and r.exit_code in (0, 1) else _status(r))
        if r is not None and r.steps is not None:
            res += f" ({r.steps} steps)"
        line = (f"| `{row['example']}` | {o.steps} / {u.steps} | {_tally_text(o)} / {_tally_text(u)} "
                f"| {_status(o)} / {_status(u)} | {res} | {o.wall_s} / {u.wall_s} | {_same(o, u)} |")
        if testbed:
            line += "" if t is None else f" {t.steps}, {_tally_text(t)}, {_same(o, t)} |"
        body.append(line)
    return "\n".join([head, "|" + " --- |" * cols, *body])


def _same(a: RunRecord, b: RunRecord) -> str:
    diff = first_difference(a.stdout, b.stdout)
    return "identical" if diff is None else f"differs from line {diff[0]}"


def official_root(path: Path) -> Path:
    """The folder holding the official ``rps`` package, from that folder or from ``rps`` itself."""
    if (path / "rps" / "robotarium.py").is_file():
        return path
    if path.name == "rps" and (path / "robotarium.py").is_file():
        return path.parent
    raise FileNotFoundError(f"--official: {path} is neither the official rps package nor the folder holding it")


def load_records(paths: list[Path]) -> dict[str, dict[str, dict[str, Any]]]:
    """Records of earlier ``--out`` files by example and side; later files win, runs killed by a signal are skipped."""
    old: dict[str, dict[str, dict[str, Any]]] = {}
    for earlier in paths:
        for e in json.loads(earlier.read_text(encoding="utf-8"))["examples"]:
            for side in SIDES:
                rec = e.get(side)
                if rec is not None and rec.get("error") != _NOT_RUN and (rec.get("exit_code") or 0) >= 0:
                    old.setdefault(e["example"], {})[side] = rec
    return old


def run_examples(root: Path, scripts: list[Path], sides: list[str] | tuple[str, ...], *, python: str,
                 ours_python: str = sys.executable, seed: int = 1, timeout_s: float = 600.0, jobs: int = 1,
                 old: dict[str, dict[str, dict[str, Any]]] | None = None,
                 on_progress: Any = None, ours_env: dict[str, str] | None = None) -> list[dict[str, Any]]:
    """Run each of ``scripts`` on each of ``sides``; one row per example (``bench/dryrun.py --official`` uses it too).

    Parameters
    ----------
    root : Path
        The folder holding the official ``rps`` (:func:`official_root`).
    scripts : list of Path
        Example scripts (:func:`find_examples`).
    sides : sequence of str
        Among :data:`SIDES`; the other sides come from ``old`` where it has them.
    python, ours_python : str
        Interpreters of the official side and of ours.
    seed, timeout_s, jobs
        Seed of every child, wall-clock limit of each run (s), examples run at the same time.
    old : dict, optional
        Earlier records (:func:`load_records`).
    on_progress : callable, optional
        Called with the rows done so far each time an example finishes.
    ours_env : dict, optional
        Variables added to our sides' environment (:func:`run_one`).

    Returns
    -------
    list of dict
        ``{"example", "official", "ours", "resilient", "testbed", "first_difference"}`` in the order of
        ``scripts``; a side is a :class:`RunRecord` or None (``official`` and ``ours`` always records).
    """
    old = old or {}
    done: list[dict[str, Any]] = []
    lock = threading.Lock()
    with tempfile.TemporaryDirectory(prefix="official-examples-site-") as site:
        site_dir = Path(site)
        (site_dir / "sitecustomize.py").write_text(_SITECUSTOMIZE, encoding="utf-8")
        kw: dict[str, Any] = dict(official_root=root, site_dir=site_dir, seed=seed, timeout_s=timeout_s,
                                  ours_env=ours_env)

        def one(script: Path) -> dict[str, Any]:
            examples = root / "rps" / "examples"
            name = str(script.relative_to(examples)) if script.is_relative_to(examples) else script.name
            row: dict[str, Any] = {"example": name}
            for side in SIDES:
                if side in sides:
                    row[side] = run_one(script, side, python=python if side == "official" else ours_python, **kw)
                elif old.get(name, {}).get(side) is not None:
                    row[side] = RunRecord(**old[name][side])
                else:
                    row[side] = None
            for side in ("official", "ours"):
                if row[side] is None:
                    row[side] = RunRecord(error=_NOT_RUN)
            row["first_difference"] = first_difference(row["official"].stdout, row["ours"].stdout)
            print(f"{name}: " + "; ".join(f"{side} {_status(row[side])} {row[side].steps} steps {row[side].wall_s} s"
                                          for side in SIDES if row[side] is not None), file=sys.stderr, flush=True)
            with lock:  # the file grows as examples finish, so a long run that is stopped keeps what it did
                done.append(row)
                if on_progress is not None:
                    on_progress(done)
            return row

        # Each example's runs are subprocesses: threads are enough to run several examples at once.
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            return list(pool.map(one, scripts))


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--official", type=Path, required=True,
                   help="folder holding the official rps package (or rps itself)")
    p.add_argument("--python", default=sys.executable, help="interpreter of the official's environment")
    p.add_argument("--ours-python", default=sys.executable, help="interpreter whose rps is ours (default: this one)")
    p.add_argument("--out", type=Path, default=None, help="write the records as JSON to FILE")
    p.add_argument("--seed", type=int, default=1, help="seed of np.random and random in every run (default 1)")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit of each run (s, default 600)")
    p.add_argument("--only", nargs="*", default=None, help="run only examples whose path contains one of these")
    p.add_argument("--sides", nargs="*", choices=SIDES, default=["official", "ours", "resilient"],
                   help="what to run (default: official ours resilient; none: only merge the --reuse files)")
    p.add_argument("--jobs", type=int, default=1, help="examples run at the same time (default 1)")
    p.add_argument("--reuse", type=Path, nargs="+", default=[],
                   help="take the records of sides not run from these earlier --out FILEs (later files win; "
                        "runs killed by a signal are skipped)")
    args = p.parse_args(argv)
    root = official_root(args.official.resolve())
    scripts = find_examples(root)
    if args.only:
        scripts = [s for s in scripts if any(k in str(s) for k in args.only)]

    def save(rows: list[dict[str, Any]]) -> None:
        if args.out is None:
            return
        data = {"official_root": str(root), "seed": args.seed, "timeout_s": args.timeout,
                "examples": [{k: (asdict(v) if isinstance(v, RunRecord) else v) for k, v in r.items()}
                             for r in sorted(rows, key=lambda r: r["example"])]}
        args.out.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")

    rows = run_examples(root, scripts, args.sides, python=args.python, ours_python=args.ours_python,
                        seed=args.seed, timeout_s=args.timeout, jobs=args.jobs, old=load_records(args.reuse),
                        on_progress=save)
    print(markdown_table(rows))
    for row in rows:
        for side in ("ours", "testbed"):
            diff = None if row[side] is None else first_difference(row["official"].stdout, row[side].stdout)
            if diff is not None:
                n, a, b = diff
                print(f"\n{row['example']}, {side}, stdout line {n}:\n  official: {a!r}\n  {side}: {b!r}")
    save(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
