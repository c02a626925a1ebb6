"""Dry-run wall time of the five experiment scripts, ours against the testbed-style certificate.

Each experiment of ``experiments/`` is dry-run the way ``resilient run`` does
it (a subprocess, headless, no real-time pacing, no figures), so the wall
time counts everything a user waits for: interpreter start, imports, rps's
start-up drive to the initial poses, the experiment's steps and the log.
Reported per experiment: steps, simulated time, wall time (median over
``--repeat`` runs, with min/max), the wall time of rps's validated steps
alone, the real-time factor ``sim_time / wall_time`` and the script's median
per-step compute time.

Where it applies (every experiment uses the unicycle certificate with
boundary), the same script is also run with that certificate replaced by the
official-style reference of ``bench/barrier.py`` (``testbed_uni_with_boundary``:
Python loops filling dense A, b and ``cvxopt.solvers.qp``, as the testbed's
own simulator does), in the same session, so the two columns compare like
with like.

Cold and warm (issue 21): rps remembers the start-up drive (docs/rps.md,
"Start-up cache"). ``ours`` runs each experiment *cold* (``RPS_STARTUP_CACHE=0``:
the drive computed, as in a first run) and *warm* (a cache folder of the
bench's own, primed by one untimed run: the drive restored), and reports
both (``wall_time_s_cold``, ``wall_time_s_warm``; ``wall_time_s`` is the warm
one). Targets (issue 21): every experiment <= 2 s warm and <= 6 s cold.

With ``--official PATH`` each experiment is also bundled (``resilient bundle``)
and the bundle run on the official simulator and on ours through the harness
of ``scripts/official_examples.py`` (same file, same seed, headless on both),
in the same session: ``experiments_official`` rows give the official's wall
time, ours cold and warm, and the ratios.

Every timed run uses what ``resilient run`` uses by default: with numba
installed, the DoA rows built ahead of time (:mod:`resilient.simulation.doa_ahead`;
the bench builds them first, untimed, as a first run on a machine would; each
row's ``doa_kernel`` says what ran), and the filter's Riccati solution
remembered in the same cache folder (:mod:`resilient.simulation.dare_memo`:
the five experiments share one model, so only a machine's first dry run
solves it; a cold run here is the start-up drive computed).

Bytecode: a default Python writes each module's bytecode (``__pycache__``)
on its first import and reads it afterwards; where ``PYTHONDONTWRITEBYTECODE``
is set (as on the development VM) nothing is written, and every run compiles
our ~70 modules again, about 0.15 s a process (measured 2026-12-21). So that
the numbers are what a user's default Python gives, the bench compiles our
packages' bytecode first, untimed, as a first run would write it; with
``--no-bytecode`` it removes it instead and times the runs without. The JSON's
``meta.bytecode`` says which (``"compiled"`` or ``"none"``) and
``meta.PYTHONDONTWRITEBYTECODE`` what the environment set. With ``--kernels`` each experiment also
runs warm three ways, interleaved: the DoA rows on numpy
(``RESILIENT_KERNEL=numpy``), built ahead of time (the default) and numba's
just-in-time rows (``RESILIENT_KERNEL=numba`` with no cache folder to build in;
numba's import and load inside the run's wall time); ``experiments_kernels``
rows give the three medians, the ratios to numpy and whether the logs are
the same bytes. With ``--floor`` each experiment runs warm once more with
``Team.step`` timed inside the run (a driver wraps it): ``experiments_floor``
rows give the wall time, the team step's share and the difference, what the
dry run costs with a free team step.

With ``--official PATH`` (the folder holding the official ``rps``) it also
runs each official V2 example headless on the official simulator (with
``--official-python``, the official's environment) and on ours, through the
machinery of ``scripts/official_examples.py`` (same seeds, same headless
switches, a fresh working folder per run), and prints both wall times, their
ratio, both CPU times (user + system of each child) and their ratio, and
whether the verdict is the same. Both sides run with one BLAS thread and
with ``draw_idle`` made a no-op for the script's own figures (see that
script's docstring). ``--official-exclude ekf`` leaves out examples whose
path contains ``ekf``; ``--no-experiments`` runs only the examples.

Run: ``python bench/dryrun.py [--quick] [--repeat N] [--no-reference] [--kernels] [--floor] [--json PATH]
[--official PATH [--official-python PY] [--official-only S ...] [--official-exclude S ...]]``;
``--json`` writes ``{"experiments": [{"script", "variant", "sim_time_s",
"wall_time_s", "wall_time_s_cold", "wall_time_s_warm", "realtime_factor", ...}],
"experiments_official": [{"script", "official_wall_s", "ours_wall_s_cold", "ours_wall_s_warm",
"ratio_cold", "ratio_warm", "same_verdict"}], "experiments_kernels": [{"script",
"wall_time_s_warm_numpy", "wall_time_s_warm_ahead", "wall_time_s_warm_jit", "ratio_ahead",
"ratio_jit", "same_log", ...}], "official_examples": [{"example",
"official_wall_s", "ours_wall_s", "ratio", "official_cpu_s", "ours_cpu_s", "cpu_ratio",
"same_verdict", ...}], "meta": {...}}``.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

from _timing import Column, benchmark_parser, environment, print_table

from resilient.method.config_io import atomic_write_text
from resilient.report import log_reader
from resilient.run import dry_run as runner
from resilient.simulation import kernels

ROOT = Path(__file__).resolve().parents[1]
#: Ours at least this many times faster than the official on every example (issue 14).
TARGET_OFFICIAL_RATIO = 3.0
EXPERIMENTS = ("no_attack", "undefended", "deception", "dos", "hybrid")
TARGET_WALL_S = 2.0  # warm (the start-up restored)
TARGET_WALL_COLD_S = 6.0

_REFERENCE_DRIVER = '''\
"""Run {script} with the unicycle certificate with boundary replaced by the testbed-style reference."""
import runpy
import sys

sys.path.insert(0, {bench!r})
sys.path.insert(0, {experiments!r})
import rps.utilities.barrier_certificates as bc
from barrier import testbed_uni_with_boundary


def create_uni_barrier_certificate_with_boundary(
    safety_radius=0.12, barrier_gain=150.0, projection_distance=0.03, velocity_magnitude_limit=0.2, boundary_points=None
):
    def certificate(dxu, x, obstacles=None):
        return testbed_uni_with_boundary(
            dxu, x, safety_radius, barrier_gain, projection_distance, velocity_magnitude_limit
        )

    return certificate


bc.create_uni_barrier_certificate_with_boundary = create_uni_barrier_certificate_with_boundary
sys.argv = [{script!r}]
runpy.run_path({script!r}, run_name="__main__")
'''


_FLOOR_DRIVER = '''\
"""Run {script} with Team.step timed: what the dry run would cost with a free team step."""
import json
import runpy
import sys
import time

sys.path.insert(0, {experiments!r})
from resilient.method import team

_step = team.Team.step
_spent = [0.0, 0]


def timed_step(self, *args, **kwargs):
    t = time.perf_counter()
    try:
        return _step(self, *args, **kwargs)
    finally:
        _spent[0] += time.perf_counter() - t
        _spent[1] += 1


team.Team.step = timed_step
sys.argv = [{script!r}]
try:
    runpy.run_path({script!r}, run_name="__main__")
finally:
    with open({out!r}, "w") as f:
        json.dump({{"team_step_s": _spent[0], "team_steps": _spent[1]}}, f)
'''


def floor_runs(names: tuple[str, ...], tmp: Path, duration: float, repeat: int) -> list[dict]:
    """Each experiment warm with ``Team.step`` timed inside the run: the wall time without it is the floor.

    The floor of item 3 of issue 21 for any team step: what the interpreter,
    the imports, the restored start-up, the sensor and attack layers, the
    certificate, rps's ``step()`` and the log cost when the team step is free.
    """
    rows = []
    for name in names:
        script = ROOT / "experiments" / f"{name}.py"
        cache = tmp / f"{name}-floor-cache"
        _one(script, tmp / f"{name}-floor-prime", duration, cache)
        samples = []
        for i in range(repeat):
            spent = tmp / f"{name}-floor-{i}.json"
            driver = tmp / f"floor_{name}_{i}.py"
            driver.write_text(_FLOOR_DRIVER.format(script=str(script), experiments=str(script.parent), out=str(spent)))
            summary = _one(driver, tmp / f"{name}-floor-{i}", duration, cache)
            team_s = json.loads(spent.read_text())["team_step_s"]
            samples.append((summary["wall_time_s"], team_s, summary.get("doa_kernel")))
        wall = statistics.median(w for w, _, _ in samples)
        team_s = statistics.median(t for _, t, _ in samples)
        rest = statistics.median(w - t for w, t, _ in samples)
        rows.append({
            "script": f"experiments/{name}.py",
            "wall_time_s_warm": round(wall, 3),
            "team_step_s": round(team_s, 3),
            "floor_s": round(rest, 3),
            "samples": [[round(w, 3), round(t, 3)] for w, t, _ in samples],
            "doa_kernel": ", ".join(sorted({k or "none" for _, _, k in samples})),
        })
        print(f"  {name:<11s} floor {rest:.2f} s (wall {wall:.2f} s, Team.step {team_s:.2f} s)", file=sys.stderr)
    return rows


def _print_floor(rows: list[dict]) -> None:
    print_table(
        rows,
        [
            Column("script", "script"),
            Column("wall_time_s_warm", "warm s", ".2f"),
            Column("team_step_s", "Team.step s", ".2f"),
            Column("floor_s", "warm s without it", ".2f"),
            Column("doa_kernel", "DoA rows"),
        ],
        title="Each experiment warm, Team.step timed inside the run: the dry run's floor for a free team step",
    )


def _one(script: Path, out: Path, duration_s: float, cache: Path | None, env: tuple[tuple[str, str], ...] = ()) -> dict:
    """One dry run; ``cache`` the start-up cache folder (None: the cache off, the drive computed).

    ``env``: more variables of the run (``RESILIENT_KERNEL`` ...; none: the caller's environment's).
    """
    off = (("RPS_STARTUP_CACHE", "0"),)
    startup = off if cache is None else (("RPS_STARTUP_CACHE", "1"), ("RPS_CACHE_DIR", str(cache)))
    opts = runner.RunOptions(
        echo=False, figures=False, timeout_s=1800.0,
        env=(("RESILIENT_DURATION_S", repr(duration_s)), *startup, *env),
    )
    return runner.summarize(runner.run_script(script, out, opts))


def kernel_comparison(names: tuple[str, ...], tmp: Path, duration: float, repeat: int) -> list[dict]:
    """Each experiment warm with the DoA rows on numpy, built ahead of time and numba's just-in-time, interleaved.

    The same script, seed and restored start-up; the logs are compared byte for byte
    (``same_log``: every array equal, the meta but its creation time).
    """
    blocked = tmp / "no-kernel-cache"
    blocked.write_text("")  # a file: no cache folder under it, so "numba" lends the just-in-time rows
    ways = {
        "numpy": (("RESILIENT_KERNEL", "numpy"),),
        "ahead": (("RESILIENT_KERNEL", "auto"),),
        "jit": (("RESILIENT_KERNEL", "numba"), ("RESILIENT_CACHE_DIR", str(blocked / "cache"))),
    }
    rows = []
    for name in names:
        script = ROOT / "experiments" / f"{name}.py"
        cache = tmp / f"{name}-kernels-cache"
        _one(script, tmp / f"{name}-kernels-prime", duration, cache)
        runs: dict[str, list[dict]] = {way: [] for way in ways}
        for i in range(repeat):
            for way, env in ways.items():
                runs[way].append(_one(script, tmp / f"{name}-{way}-{i}", duration, cache, env))
        walls = {k: statistics.median(r["wall_time_s"] for r in v) for k, v in runs.items()}
        logs = [log_reader.load_log(Path(v[-1]["out_dir"]) / v[-1]["log"]) for v in runs.values()]
        rows.append({
            "script": f"experiments/{name}.py",
            **{f"wall_time_s_warm_{way}": round(walls[way], 3) for way in ways},
            "ratio_ahead": round(walls["numpy"] / walls["ahead"], 3),
            "ratio_jit": round(walls["numpy"] / walls["jit"], 3),
            **{f"samples_{way}": [round(r["wall_time_s"], 3) for r in runs[way]] for way in ways},
            "doa_kernels": {way: sorted({r["doa_kernel"] for r in runs[way]}) for way in ways},
            "same_log": all(not log_reader.differing_entries(logs[0], other) for other in logs[1:]),
        })
        print(f"  {name:<11s} " + ", ".join(f"{w} {walls[w]:.2f} s" for w in ways), file=sys.stderr)
    return rows


def _print_kernels(rows: list[dict]) -> None:
    print_table(
        rows,
        [
            Column("script", "script"),
            Column("wall_time_s_warm_numpy", "warm s, numpy DoA", ".2f"),
            Column("wall_time_s_warm_ahead", "warm s, built ahead", ".2f"),
            Column("wall_time_s_warm_jit", "warm s, numba JIT", ".2f"),
            Column("ratio_ahead", "numpy/ahead", ".2f"),
            Column("ratio_jit", "numpy/JIT", ".2f"),
            Column("same_log", "same logs"),
        ],
        title="Each experiment warm: the DoA rows on numpy, built ahead of time, numba's JIT (interleaved)",
    )


def _cold_and_warm(target: Path, tmp: Path, tag: str, duration: float, repeat: int) -> tuple[list, list]:
    """``repeat`` cold runs and ``repeat`` warm runs (after one untimed run that fills the cache)."""
    cold = [_one(target, tmp / f"{tag}-cold-{i}", duration, None) for i in range(repeat)]
    cache = tmp / f"{tag}-cache"
    _one(target, tmp / f"{tag}-prime", duration, cache)
    warm = [_one(target, tmp / f"{tag}-warm-{i}", duration, cache) for i in range(repeat)]
    return cold, warm


def _row(name: str, variant: str, runs: list[dict], cold: list[dict] | None = None) -> dict:
    walls = [r["wall_time_s"] for r in runs]
    last = runs[-1]
    wall = statistics.median(walls)
    startup = (last.get("startup") or {}).get("source")
    sim = last.get("sim_time_s") or 0.0
    comp = last.get("step_compute_s") or {}
    return {
        "script": f"experiments/{name}.py",
        "variant": variant,
        "steps": last.get("steps"),
        "sim_time_s": sim,
        "wall_time_s": round(wall, 3),
        "wall_min_s": round(min(walls), 3),
        "wall_max_s": round(max(walls), 3),
        "rps_wall_time_s": None if last.get("rps_wall_time_s") is None else round(last["rps_wall_time_s"], 3),
        "realtime_factor": round(sim / wall, 2) if wall > 0 else None,
        "step_compute_median_ms": None if comp.get("median") is None else round(1e3 * comp["median"], 3),
        "verdict": last.get("verdict"),
        "consensus": last.get("consensus"),
        "repeats": len(runs),
        "startup": startup,
        "doa_kernel": ", ".join(sorted({r.get("doa_kernel") or "none" for r in runs + (cold or [])})),
        "wall_time_s_warm": round(wall, 3) if cold is not None else None,
        "wall_time_s_cold": round(statistics.median(r["wall_time_s"] for r in cold), 3) if cold else None,
    }


def official_examples(path: Path, python: str, only: list[str] | None, exclude: list[str] | None,
                      timeout_s: float, seed: int = 1) -> list[dict]:
    """Each official example on the official simulator and on ours: wall times, ratio, same verdict.

    Runs through :func:`official_examples.run_examples` (``scripts/``), sides ``official`` and ``ours``.
    """
    sys.path.insert(0, str(ROOT / "scripts"))
    import official_examples as oe

    root = oe.official_root(path.resolve())
    scripts = oe.find_examples(root)
    if only:
        scripts = [p for p in scripts if any(k in str(p) for k in only)]
    if exclude:
        scripts = [p for p in scripts if not any(k in str(p) for k in exclude)]
    rows = []
    for row in oe.run_examples(root, scripts, ("official", "ours"), python=python, seed=seed, timeout_s=timeout_s):
        o, u = row["official"], row["ours"]
        ok = o.exit_code == 0 and u.exit_code == 0
        rows.append({
            "example": row["example"],
            "official_wall_s": o.wall_s,
            "ours_wall_s": u.wall_s,
            "ratio": round(o.wall_s / u.wall_s, 2) if ok and u.wall_s > 0 else None,
            "official_cpu_s": o.cpu_s,
            "ours_cpu_s": u.cpu_s,
            "cpu_ratio": round(o.cpu_s / u.cpu_s, 2) if ok and o.cpu_s and u.cpu_s else None,
            "same_verdict": ok and o.verdict is not None and o.verdict == u.verdict,
            "official_verdict": o.verdict,
            "ours_verdict": u.verdict,
            "official_steps": o.steps,
            "ours_steps": u.steps,
        })
    return rows


def official_experiments(names: tuple[str, ...], path: Path, python: str, duration: float, timeout_s: float,
                         seed: int = 1) -> list[dict]:
    """Each experiment, bundled, on the official simulator and on ours (cold and warm), side by side."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import official_examples as oe

    from resilient.bundle import bundle_script

    root = oe.official_root(path.resolve())
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-bundles-") as tmp:
        tmp_path = Path(tmp)
        bundles = [bundle_script(ROOT / "experiments" / f"{n}.py", tmp_path / "upload").path for n in names]
        env = {"RESILIENT_DURATION_S": repr(duration)}
        cache = {"RPS_STARTUP_CACHE": "1", "RPS_CACHE_DIR": str(tmp_path / "cache"), **env}
        os.environ["RESILIENT_DURATION_S"] = repr(duration)  # the official side's environment is os.environ's
        try:
            official = oe.run_examples(root, bundles, ("official",), python=python, seed=seed, timeout_s=timeout_s)
            cold = oe.run_examples(root, bundles, ("ours",), python=python, seed=seed, timeout_s=timeout_s,
                                   ours_env=env)
            oe.run_examples(root, bundles, ("ours",), python=python, seed=seed, timeout_s=timeout_s,
                            ours_env=cache)  # fills the cache, untimed
            warm = oe.run_examples(root, bundles, ("ours",), python=python, seed=seed, timeout_s=timeout_s,
                                   ours_env=cache)
        finally:
            os.environ.pop("RESILIENT_DURATION_S", None)
    for name, o, c, w in zip(names, official, cold, warm, strict=True):
        off, oc, ow = o["official"], c["ours"], w["ours"]
        rows.append({
            "script": f"experiments/{name}.py",
            "official_wall_s": off.wall_s,
            "ours_wall_s_cold": oc.wall_s,
            "ours_wall_s_warm": ow.wall_s,
            "ratio_cold": round(off.wall_s / oc.wall_s, 2) if oc.wall_s else None,
            "ratio_warm": round(off.wall_s / ow.wall_s, 2) if ow.wall_s else None,
            "official_verdict": off.verdict,
            "ours_verdict": ow.verdict,
            "same_verdict": off.verdict is not None and off.verdict == oc.verdict == ow.verdict,
        })
    return rows


def _print_bundled(rows: list[dict]) -> None:
    print_table(
        rows,
        [
            Column("script", "bundled experiment"),
            Column("official_wall_s", "official s", ".2f"),
            Column("ours_wall_s_cold", "ours cold s", ".2f"),
            Column("ours_wall_s_warm", "ours warm s", ".2f"),
            Column("ratio_cold", "ratio cold", ".2f"),
            Column("ratio_warm", "ratio warm", ".2f"),
            Column("same_verdict", "same verdict"),
        ],
        title="Each experiment's bundle on the official simulator and on ours (headless, same seed, same file)",
    )


def _print_official(rows: list[dict]) -> None:
    print_table(
        rows,
        [
            Column("example", "example"),
            Column("official_steps", "steps official", "d"),
            Column("ours_steps", "steps ours", "d"),
            Column("official_wall_s", "official wall s", ".2f"),
            Column("ours_wall_s", "ours wall s", ".2f"),
            Column("ratio", "official/ours", ".1f"),
            Column("official_cpu_s", "official CPU s", ".2f"),
            Column("ours_cpu_s", "ours CPU s", ".2f"),
            Column("cpu_ratio", "CPU official/ours", ".1f"),
            Column("official_verdict", "verdict official"),
            Column("ours_verdict", "verdict ours"),
            Column("same_verdict", "same verdict"),
        ],
        title="Official V2 examples, headless: the official simulator against ours (wall time per run)",
    )
    slow = [r["example"] for r in rows if r["ratio"] is None or r["ratio"] < TARGET_OFFICIAL_RATIO]
    differ = [r["example"] for r in rows if not r["same_verdict"]]
    verdict = "not measured (no example ran)" if not rows else "met" if not slow and not differ else "NOT met"
    print(f"\ntarget: ours >= {TARGET_OFFICIAL_RATIO:.0f}x faster on every example, same verdict: {verdict}"
          + (f"; under {TARGET_OFFICIAL_RATIO:.0f}x: {', '.join(slow)}" if slow else "")
          + (f"; verdict differs: {', '.join(differ)}" if differ else ""))


def main(argv: list[str] | None = None) -> int:
    parser = benchmark_parser(__doc__.split("\n\n")[0])
    parser.add_argument(
        "--repeat", type=int, default=3, help="runs per experiment and variant (median reported; default 3)"
    )
    parser.add_argument("--duration", type=float, default=60.0, help="experiment length (s), via RESILIENT_DURATION_S")
    parser.add_argument("--no-reference", action="store_true", help="skip the testbed-style certificate runs")
    parser.add_argument("--only", action="append", choices=EXPERIMENTS, help="run only these experiments (repeatable)")
    parser.add_argument("--official", type=Path, default=None, metavar="PATH",
                        help="also run the official V2 examples on the official simulator (PATH holds its rps/) "
                             "and on ours")
    parser.add_argument("--official-python", default=sys.executable, metavar="PY",
                        help="interpreter of the official's environment (default: this one)")
    parser.add_argument("--official-only", nargs="+", default=None, metavar="S",
                        help="run only the examples whose path contains one of these")
    parser.add_argument("--official-exclude", nargs="+", default=None, metavar="S",
                        help="leave out the examples whose path contains one of these (e.g. ekf)")
    parser.add_argument("--official-timeout", type=float, default=1800.0,
                        help="wall-clock limit of each example run (s, default 1800)")
    parser.add_argument("--kernels", action="store_true",
                        help="also run each experiment warm with the DoA rows on numpy, built ahead of time and "
                             "numba's JIT, interleaved, and compare wall times and logs")
    parser.add_argument("--floor", action="store_true",
                        help="also run each experiment warm with Team.step timed inside the run (the floor)")
    parser.add_argument("--no-experiments", action="store_true", help="skip the experiment dry runs")
    parser.add_argument("--no-bytecode", action="store_true",
                        help="remove our packages' bytecode and time without it (default: compile it first, "
                             "as a default Python's first import writes it)")
    args = parser.parse_args(argv)
    duration = 10.0 if args.quick else args.duration
    names = () if args.no_experiments else tuple(args.only or EXPERIMENTS)
    variants = ["ours"] + ([] if args.no_reference or args.quick else ["reference"])
    rows = []
    # What a first run on a machine does, untimed: build the DoA rows ahead of time (numba installed),
    # and write our modules' bytecode (unless asked to time without it).
    kernels.ahead_rows(build_missing=True)
    bytecode = _bytecode(compiled=not args.no_bytecode)
    with tempfile.TemporaryDirectory(prefix="bench-dryrun-") as tmp:
        tmp_path = Path(tmp)
        for name in names:
            script = ROOT / "experiments" / f"{name}.py"
            for variant in variants:
                target = script
                if variant == "reference":
                    target = tmp_path / f"reference_{name}.py"
                    target.write_text(
                        _REFERENCE_DRIVER.format(
                            script=str(script), bench=str(ROOT / "bench"), experiments=str(script.parent)
                        )
                    )
                repeat = max(1, args.repeat)
                if variant == "ours":
                    cold, warm = _cold_and_warm(target, tmp_path, f"{name}-{variant}", duration, repeat)
                    rows.append(_row(name, variant, warm, cold))
                else:
                    runs = [_one(target, tmp_path / f"{name}-{variant}-{i}", duration, None) for i in range(repeat)]
                    rows.append(_row(name, variant, runs))
                print(f"  {name:<11s} {variant:<9s} wall {rows[-1]['wall_time_s']:.2f} s", file=sys.stderr)
        kernel_rows = kernel_comparison(names, tmp_path, duration, max(1, args.repeat)) if args.kernels else None
        floor_rows = floor_runs(names, tmp_path, duration, max(1, args.repeat)) if args.floor else None
    if rows:
        _print_experiments(rows, duration)
    if kernel_rows:
        _print_kernels(kernel_rows)
    if floor_rows:
        _print_floor(floor_rows)
    examples = bundled = None
    if args.official is not None and names:
        bundled = official_experiments(names, args.official, args.official_python, duration, args.official_timeout)
        _print_bundled(bundled)
    if args.official is not None:
        examples = official_examples(args.official, args.official_python, args.official_only, args.official_exclude,
                                     args.official_timeout)
        _print_official(examples)
    if args.json:
        payload: dict = {"experiments": rows}
        if examples is not None:
            payload["official_examples"] = examples
        if bundled is not None:
            payload["experiments_official"] = bundled
        if kernel_rows is not None:
            payload["experiments_kernels"] = kernel_rows
        if floor_rows is not None:
            payload["experiments_floor"] = floor_rows
        payload["meta"] = {
            **environment(), "duration_s": duration, "repeat": args.repeat, "bytecode": bytecode,
            "PYTHONDONTWRITEBYTECODE": os.environ.get("PYTHONDONTWRITEBYTECODE"),
        }
        atomic_write_text(args.json, json.dumps(payload, indent=2) + "\n")
    return 0


#: Our code a dry run imports: the method, the simulator (``rps`` is built from ``rps_shim``), the scripts.
_OURS = ("resilient", "rps_shim", "experiments")


def _bytecode(*, compiled: bool) -> str:
    """Our packages' bytecode as a default Python's first run leaves it (``"compiled"``), or removed (``"none"``)."""
    import compileall

    for folder in _OURS:
        if compiled:
            compileall.compile_dir(ROOT / folder, quiet=1)
        else:
            for path in (ROOT / folder).rglob("__pycache__/*.pyc"):
                path.unlink(missing_ok=True)
    return "compiled" if compiled else "none"


def _print_experiments(rows: list[dict], duration: float) -> None:
    print_table(
        rows,
        [
            Column("script", "script"),
            Column("variant", "certificate"),
            Column("steps", "steps", "d"),
            Column("sim_time_s", "sim s", ".1f"),
            Column("wall_time_s_cold", "cold s", ".2f"),
            Column("wall_time_s", "warm s", ".2f"),
            Column("wall_min_s", "min", ".2f"),
            Column("wall_max_s", "max", ".2f"),
            Column("rps_wall_time_s", "steps wall s", ".2f"),
            Column("realtime_factor", "x real time", ".1f"),
            Column("step_compute_median_ms", "step ms", ".2f"),
            Column("doa_kernel", "DoA rows"),
            Column("verdict", "verdict"),
            Column("consensus", "consensus"),
        ],
        title=f"Dry runs of the experiments ({duration:.0f} s each, headless, no pacing; wall includes start-up)",
    )
    ours = [r for r in rows if r["variant"] == "ours"]
    if duration == 60.0 and ours:
        for key, target, what in (("wall_time_s_warm", TARGET_WALL_S, "warm (start-up restored)"),
                                  ("wall_time_s_cold", TARGET_WALL_COLD_S, "cold (start-up computed)")):
            worst = max(r[key] for r in ours)
            verdict = "met" if worst <= target else "NOT met"
            print(f"\ntarget: 60 s dry run {what} <= {target} s wall: {verdict} (slowest experiment {worst:.2f} s)")
    for r in ours:
        ref = next((x for x in rows if x["script"] == r["script"] and x["variant"] == "reference"), None)
        if ref:
            print(f"{r['script']}: reference/ours wall = {ref['wall_time_s'] / r['wall_time_s']:.2f}")


if __name__ == "__main__":
    sys.exit(main())
