"""Benchmark of the Monte Carlo sweep: batched lock-step runs against one run at a time.

What it measures, on this machine, for one defence (default: ours):

1. A representative slice of the full grid - every cell (5 sizes x 3
   fractions x 3 attacks) with ``--runs-per-cell`` runs each - through the
   sweep engine with ``--workers`` processes, the way ``resilient sweep``
   runs it; the full grid's time is extrapolated from it (x 1000 / runs per
   cell). Batches in the slice hold ``--runs-per-cell`` runs, fewer than the
   sweep's default batches (about 700 to 1000 runs), so the estimate is on
   the safe side.
2. For each team size, the cell (50 % compromised, hybrid) of the slice
   again in this process, as one batch: runs per second per N on one core.
3. ``--script-runs`` runs of each of those cells again, one at a time through the
   per-script path (``resilient.method.team.Team`` stepping one run, as an
   experiment script does), for as many steps as their batched run took:
   seconds per run-step, compared with the batched path's on one core.
4. Peak memory (RSS) of a worker running one default-size batch of the
   largest team.

Targets (issue 7): full grid for one defence <= 600 s (issue 14: <= 300 s, and <= 40 us of CPU per
run-step at N = 24); >= 50x faster per run
than one at a time; memory below 4 GB. Prints a table; ``--json FILE``
writes the numbers (keys ``full_grid_runs``, ``estimated_full_grid_s``,
``runs_per_s``, ``speedup_vs_one_at_a_time``, ...).

Usage: ``python bench/sweep.py [--runs-per-cell 20] [--script-runs 2] [--workers 2] [--json out.json]``

Side by side with another commit (issue 14): ``python bench/sweep.py --reference TREE [--sizes 8,24]
[--repeats 3] [--batch-runs 160] [--barrier] [--json out.json]`` runs one batch per N of this tree and
of the source tree TREE (``git worktree add /tmp/base <commit>``) in fresh processes, interleaved, and
prints the median CPU per run-step of each and their ratio (keys ``sizes.<N>.cpu_us_per_run_step``,
``reference_cpu_us_per_run_step``, ``ratio``).

Behind the barrier certificate (issue 21, item 5): ``python bench/sweep.py --barrier [--defences switching]
[--sizes 8,12,16,20,24] [--batch-runs 100] [--repeats 1] [--grid-runs 100] [--no-reference] [--engine]
[--json out.json]`` runs, per defence and N, one batch (50 % compromised, hybrid) of unicycles behind the
certificate in fresh processes: this tree's batched certificate and, interleaved with it, the reference, the
same tree's per-run certificate (``RESILIENT_BARRIER=per-run``, the code before item 5); it prints the median
CPU per run-step of each (numba's import and first load included, as a worker pays them), their ratio, the
steps per run, and the 45-cell ``--barrier`` grid (5 sizes x 3 fractions x 3 attacks) at ``--grid-runs`` runs
per cell estimated for ``--workers`` cores from them (CPU per run-step x steps per run x runs, per N).
``--engine`` also runs that grid (this tree) through the engine as ``resilient sweep --barrier`` does and
times it. Keys: ``defences.<d>.sizes.<N>.cpu_us_per_run_step``, ``reference_cpu_us_per_run_step``,
``ratio``, ``steps_per_run``; ``defences.<d>.estimated_grid_s``, ``reference_estimated_grid_s``;
``estimated_grid_s`` (every defence given); ``engine``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from resilient.method import constants, team_step
from resilient.simulation.plant import run_model_loop
from resilient.sweep import batch, driver, engines, grid

__all__ = ["main"]

TARGET_FULL_GRID_S = 600.0
# Issue 14's tighter targets: the grid for one defence in 5 minutes, 40 us of CPU per run-step at N = 24.
TARGET_FULL_GRID_S_14 = 300.0
TARGET_US_PER_RUN_STEP_14 = {"24": 40.0}
TARGET_SPEEDUP = 50.0
# Issue 21, item 5: behind the certificate, <= 100 us of CPU per run-step at N = 8 and the 45-cell barrier grid
# at 100 runs per cell (our defence) in 10 minutes on 2 cores.
TARGET_BARRIER_US_PER_RUN_STEP = {"8": 100.0}
TARGET_BARRIER_GRID_S = 600.0
TARGET_MEMORY_MB = 4096.0

# The probes import both layouts: a --reference checkout may predate the layout of issue 22.
_IMPORTS = """
try:
    from resilient.method.team_step import TeamConfig
    from resilient.sweep import batch, grid
except ImportError:  # a checkout before resilient.method
    from resilient import sweep as grid, team
    batch, TeamConfig = grid, team.TeamConfig
"""

_MEMORY_PROBE = _IMPORTS + """
import resource, sys
n = int(sys.argv[1])
cfg = grid.SweepConfig(sizes=(n,), fractions=(0.5,), attacks=("hybrid",), defences=(sys.argv[2],), runs=1000,
                       max_duration_s=float(sys.argv[3]), attack_start_s=(0.5, 1.0))
task = grid.plan_tasks(cfg, TeamConfig())[0]
batch.run_task(task)
print(len(task.runs), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


# One batch (50 % compromised, hybrid) of one N in a fresh process: the per-run-step CPU of the batched
# step. Run under PYTHONPATH=<tree> it measures another checkout (``--reference``) the same way.
_STEP_PROBE = _IMPORTS + """
import json, sys, time
n, runs, barrier, defence, dur = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "1", sys.argv[4], float(sys.argv[5])
cfg = grid.SweepConfig(sizes=(n,), fractions=(0.5,), attacks=("hybrid",), defences=(defence,), runs=runs,
                       max_duration_s=dur, barrier=barrier, attack_start_s=(2.0, 6.0) if dur > 6.0 else (0.5, dur / 2))
task = grid.plan_tasks(cfg, TeamConfig(), batch_size=runs)[0]
p0 = time.process_time()
result = batch.simulate_batch(task)
cpu = time.process_time() - p0
print(json.dumps({"module": batch.__file__, "runs": result.batch, "steps": int(result.end_step.sum()), "cpu_s": cpu}))
"""


def _step_probe(tree: Path | None, n: int, runs: int, barrier: bool, defence: str, max_duration_s: float,
                env_extra: dict | None = None) -> dict:
    """CPU per run-step (us) of one batch in a fresh process, of this tree or of ``tree`` (a checkout)."""
    env = dict(os.environ, **(env_extra or {}))
    if tree is not None:
        env["PYTHONPATH"] = str(tree) + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run(
        [sys.executable, "-c", _STEP_PROBE, str(n), str(runs), "1" if barrier else "0", defence, str(max_duration_s)],
        capture_output=True, text=True, env=env, cwd=tree or Path(__file__).resolve().parent.parent,
    )
    if out.returncode:
        raise RuntimeError(f"step probe failed (tree {tree or 'this'}):\n{out.stderr}")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    if tree is not None and not Path(row["module"]).resolve().is_relative_to(Path(tree).resolve()):
        raise RuntimeError(f"--reference: the probe imported {row['module']}, not the tree {tree}")
    row["cpu_us_per_run_step"] = 1e6 * row["cpu_s"] / max(row["steps"], 1)
    return row


def side_by_side(args: argparse.Namespace) -> dict:
    """This tree against ``args.reference``, interleaved, ``args.repeats`` times per N: medians and ratios."""
    import statistics

    out: dict = {"reference": str(args.reference), "repeats": args.repeats, "barrier": args.barrier,
                 "batch_runs": args.batch_runs, "defence": args.defence, "max_duration_s": args.max_duration,
                 "sizes": {}}
    for n in args.sizes:
        ours, ref = [], []
        for _ in range(args.repeats):
            ref.append(_step_probe(args.reference, n, args.batch_runs, args.barrier, args.defence, args.max_duration))
            ours.append(_step_probe(None, n, args.batch_runs, args.barrier, args.defence, args.max_duration))
        if [r["steps"] for r in ours] != [r["steps"] for r in ref]:
            raise RuntimeError(f"N = {n}: the two trees simulated different steps; they do not run the same runs")
        m_ours = statistics.median(r["cpu_us_per_run_step"] for r in ours)
        m_ref = statistics.median(r["cpu_us_per_run_step"] for r in ref)
        out["sizes"][str(n)] = {
            "runs": ours[0]["runs"], "run_steps": ours[0]["steps"],
            "cpu_us_per_run_step": m_ours, "reference_cpu_us_per_run_step": m_ref, "ratio": m_ref / m_ours,
            "samples_us": [r["cpu_us_per_run_step"] for r in ours],
            "reference_samples_us": [r["cpu_us_per_run_step"] for r in ref],
        }
    out["load_average_1min_at_end"] = os.getloadavg()[0]
    return out


def _side_table(res: dict) -> str:
    lines = [
        f"per-run-step CPU, this tree against {res['reference']} ({'barrier' if res['barrier'] else 'SI'}, "
        f"defence {res['defence']}, one batch of {res['batch_runs']} runs, 50 % hybrid, median of "
        f"{res['repeats']}, interleaved; load average {res['load_average_1min_at_end']:.1f})",
        f"{'N':>4} {'run-steps':>10} {'reference us':>13} {'ours us':>8} {'ratio':>6}",
    ]
    for n, r in res["sizes"].items():
        lines.append(
            f"{n:>4} {r['run_steps']:>10} {r['reference_cpu_us_per_run_step']:>13.1f} "
            f"{r['cpu_us_per_run_step']:>8.1f} {r['ratio']:>6.2f}"
        )
    return "\n".join(lines)


def barrier_bench(args: argparse.Namespace) -> dict:
    """Behind the certificate: the batched certificate against the per-run reference, per defence and N; the grid."""
    import statistics

    full = grid.SweepConfig(barrier=True)  # its fractions and attacks (and, by default, sizes: --sizes)
    cells_per_n = len(full.fractions) * len(full.attacks)
    out: dict = {"mode": "barrier", "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                 "load_average_1min_at_start": os.getloadavg()[0], "batch_runs": args.batch_runs,
                 "repeats": args.repeats, "grid_runs": args.grid_runs, "grid_cells": cells_per_n * len(args.sizes),
                 "workers": args.workers, "max_duration_s": args.max_duration, "reference": not args.no_reference,
                 "kernel": os.environ.get("RESILIENT_KERNEL", "auto"), "defences": {}}
    paths = {"ours": {"RESILIENT_BARRIER": "batched"}, "reference": {"RESILIENT_BARRIER": "per-run"}}
    for defence in args.defences:
        sizes: dict = {}
        for n in args.sizes:
            probes: dict = {"ours": [], "reference": []}
            for _ in range(args.repeats):
                for path in ("reference", "ours") if not args.no_reference else ("ours",):
                    probes[path].append(_step_probe(None, n, args.batch_runs, True, defence, args.max_duration,
                                                    paths[path]))
            row: dict = {}
            for path, key in (("ours", ""), ("reference", "reference_")):
                if probes[path]:
                    row[f"{key}cpu_us_per_run_step"] = statistics.median(r["cpu_us_per_run_step"] for r in probes[path])
                    row[f"{key}steps_per_run"] = statistics.median(r["steps"] / r["runs"] for r in probes[path])
                    row[f"{key}samples_us"] = [r["cpu_us_per_run_step"] for r in probes[path]]
            if probes["reference"]:
                row["ratio"] = row["reference_cpu_us_per_run_step"] / row["cpu_us_per_run_step"]
            sizes[str(n)] = row
        res: dict = {"sizes": sizes}
        for key in ("", "reference_"):
            if all(f"{key}cpu_us_per_run_step" in r for r in sizes.values()):
                cpu = sum(cells_per_n * args.grid_runs * r[f"{key}steps_per_run"] * r[f"{key}cpu_us_per_run_step"]
                          * 1e-6 for r in sizes.values())
                res[f"{key}estimated_grid_cpu_s"], res[f"{key}estimated_grid_s"] = cpu, cpu / args.workers
        out["defences"][defence] = res
    out["estimated_grid_s"] = sum(d.get("estimated_grid_s", 0.0) for d in out["defences"].values())
    if args.engine:
        dur = args.max_duration
        start = (2.0, 6.0) if dur > 6.0 else (0.5, dur / 2)
        cfg = grid.SweepConfig(barrier=True, runs=args.grid_runs, defences=tuple(args.defences),
                               sizes=tuple(args.sizes), max_duration_s=dur, attack_start_s=start)
        wall, cpu, rss = _engine_slice(cfg, team_step.TeamConfig(), args.workers)
        out["engine"] = {"runs": cfg.total_runs, "wall_s": wall, "cpu_s": cpu, "idle_s": cpu / args.workers,
                         "peak_rss_mb_workers": rss}
    out["load_average_1min_at_end"] = os.getloadavg()[0]
    out["sizes_measured"] = [int(n) for n in args.sizes]
    return out


def _barrier_table(res: dict) -> str:
    ok = lambda b: "ok" if b else "MISSED"  # noqa: E731
    lines = [
        f"behind the barrier certificate ({res['date_utc']}; load average {res['load_average_1min_at_start']:.1f} at "
        f"the start, {res['load_average_1min_at_end']:.1f} at the end; RESILIENT_KERNEL={res['kernel']}): one batch "
        f"of {res['batch_runs']} runs per N (50 % hybrid) in fresh processes, median of {res['repeats']}; "
        + ("reference: the per-run certificate (RESILIENT_BARRIER=per-run), interleaved" if res["reference"]
           else "no reference"),
    ]
    for defence, d in res["defences"].items():
        lines.append(f"defence {defence}")
        lines.append(f"{'N':>4} {'steps/run':>10} {'reference us/run-step':>22} {'ours us/run-step':>17} {'ratio':>6}")
        for n, r in d["sizes"].items():
            ref = r.get("reference_cpu_us_per_run_step")
            ratio = "-" if ref is None else f"{r['ratio']:.2f}"
            lines.append(f"{n:>4} {r['steps_per_run']:>10.0f} {'-' if ref is None else f'{ref:.1f}':>22} "
                         f"{r['cpu_us_per_run_step']:>17.1f} {ratio:>6}")
            target = TARGET_BARRIER_US_PER_RUN_STEP.get(n)
            if target is not None:
                lines.append(f"     N = {n}: {r['cpu_us_per_run_step']:.0f} us per run-step (target <= {target:.0f}: "
                             f"{ok(r['cpu_us_per_run_step'] <= target)})")
        if "estimated_grid_s" in d:
            ref = d.get("reference_estimated_grid_s")
            lines.append(
                f"     {res['grid_cells']}-cell grid at {res['grid_runs']} runs per cell on {res['workers']} cores: "
                f"estimated {d['estimated_grid_s']:.0f} s (target <= {TARGET_BARRIER_GRID_S:.0f} s: "
                f"{ok(d['estimated_grid_s'] <= TARGET_BARRIER_GRID_S)})"
                + ("" if ref is None else f"; reference {ref:.0f} s, ratio {ref / d['estimated_grid_s']:.1f}")
            )
    if len(res["defences"]) > 1:
        lines.append(f"every defence given: estimated {res['estimated_grid_s']:.0f} s")
    if "engine" in res:
        e = res["engine"]
        lines.append(f"through the engine: {e['runs']} runs in {e['wall_s']:.0f} s wall, {e['cpu_s']:.0f} CPU s "
                     f"({e['idle_s']:.0f} s on {res['workers']} idle cores)")
    return "\n".join(lines)


def _children_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _slice(runs_per_cell: int, defence: str, max_duration_s: float) -> grid.SweepConfig:
    return grid.SweepConfig(runs=runs_per_cell, defences=(defence,), max_duration_s=max_duration_s)


def _engine_slice(cfg: grid.SweepConfig, base: team_step.TeamConfig, workers: int) -> tuple[float, float, float]:
    """The slice through the engine, as `resilient sweep` runs it: wall s, CPU s, workers' peak RSS (MB)."""
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        c0 = _children_cpu_s()
        p0 = time.process_time()
        t0 = time.perf_counter()
        driver.run_sweep(cfg, Path(tmp) / "slice", team=base, workers=workers, progress=False, figures=False)
        engine_s = time.perf_counter() - t0
        # CPU seconds of the workers (reaped at pool shutdown) and of the driver: on a
        # shared machine wall time depends on the others' load, CPU time much less.
        engine_cpu_s = _children_cpu_s() - c0 + time.process_time() - p0
    return engine_s, engine_cpu_s, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


def _batched_per_n(args: argparse.Namespace, sizes, base: team_step.TeamConfig) -> dict[int, dict]:
    """One cell per team size (50 % compromised, hybrid) in this process, one batch: one core's rate."""
    per_n: dict[int, dict] = {}
    probe_cfg = _slice(args.batch_runs, args.defence, args.max_duration)
    for n in sizes:
        task = next(
            t for t in grid.plan_tasks(probe_cfg, base, batch_size=args.batch_runs)
            if (t.cell.n, t.cell.fraction, t.cell.attack) == (n, 0.5, "hybrid")
        )
        t0, p0 = time.perf_counter(), time.process_time()
        result = batch.simulate_batch(task)
        elapsed, cpu = time.perf_counter() - t0, time.process_time() - p0
        per_n[n] = {
            "runs": result.batch,
            "steps": int(result.end_step.sum()),
            "batched_s": elapsed,
            "batched_cpu_s": cpu,
            "probe": (task, result),
        }
    return per_n


def _add_script_rates(row: dict, script_runs: int, base: team_step.TeamConfig) -> None:
    """The same runs one at a time through the per-script path; their rates and ratios into ``row``."""
    task, result = row.pop("probe")
    script_s, script_cpu, script_steps = 0.0, 0.0, 0
    for i in range(min(script_runs, len(task.runs))):
        x0, schedule, rng = batch.run_scenario(task, task.seeds[i])
        cfg_d = batch.team_config_for(base, task.cell.defence)
        steps = int(result.end_step[i])
        t0, p0 = time.perf_counter(), time.process_time()
        run_model_loop(cfg_d, x0, schedule, rng, steps)
        script_s += time.perf_counter() - t0
        script_cpu += time.process_time() - p0
        script_steps += steps
    # Per run-step, in CPU seconds: the same runs for the same steps, so the
    # ratio is the cost of one run either way, and the others' load on this
    # shared machine drops out.
    row["script_cpu_s_per_step"] = script_cpu / max(script_steps, 1)
    row["batched_cpu_s_per_run_step"] = row["batched_cpu_s"] / max(row["steps"], 1)
    row["speedup"] = row["script_cpu_s_per_step"] / row["batched_cpu_s_per_run_step"]
    row["steps_per_run"] = row["steps"] / row["runs"]
    row["runs_per_s"] = row["runs"] / row["batched_cpu_s"]
    row["script_runs_per_s"] = 1.0 / (row["script_cpu_s_per_step"] * row["steps_per_run"])
    row["wall_speedup"] = (script_s / max(script_steps, 1)) / (row["batched_s"] / max(row["steps"], 1))


def bench(args: argparse.Namespace) -> dict:
    """Run the benchmark; return its numbers."""
    cfg = _slice(args.runs_per_cell, args.defence, args.max_duration)
    base = team_step.TeamConfig()
    full = grid.SweepConfig(defences=(args.defence,), max_duration_s=args.max_duration)
    engine_s, engine_cpu_s, workers_rss_mb = _engine_slice(cfg, base, args.workers)
    per_n = _batched_per_n(args, cfg.sizes, base)
    for row in per_n.values():
        _add_script_rates(row, args.script_runs, base)

    # Memory of one default-size batch of the largest team.
    n_max = max(cfg.sizes)
    probe = subprocess.run(
        [sys.executable, "-c", _MEMORY_PROBE, str(n_max), args.defence, "1.5"],
        capture_output=True, text=True, check=True,
    )
    probe_batch, probe_kb = (int(v) for v in probe.stdout.split())

    # Full grid: every cell of each N has 1000 runs costing, per run, that N's measured
    # steps per run x CPU per run-step; spread over the workers.
    cells_per_n = len(full.fractions) * len(full.attacks) * len(full.defences)
    grid_cpu = sum(
        cells_per_n * full.runs * r["steps_per_run"] * r["batched_cpu_s_per_run_step"] for r in per_n.values()
    )
    grid_script_cpu = sum(
        cells_per_n * full.runs * r["steps_per_run"] * r["script_cpu_s_per_step"] for r in per_n.values()
    )
    scale = full.runs / cfg.runs
    return {
        "defence": args.defence,
        "workers": args.workers,
        "max_duration_s": args.max_duration,
        "slice_runs": cfg.total_runs,
        "slice_engine_s": engine_s,
        "full_grid_runs": full.total_runs,
        "estimated_full_grid_s": grid_cpu / args.workers,
        "estimated_full_grid_cpu_s": grid_cpu,
        "slice_engine_cpu_s": engine_cpu_s,
        "slice_extrapolated_full_grid_s": engine_s * scale,
        "slice_extrapolated_full_grid_s_idle_machine": engine_cpu_s * scale / args.workers,
        "load_average_1min_at_end": os.getloadavg()[0],
        "batch_runs": args.batch_runs,
        "runs_per_s": {str(n): r["runs_per_s"] for n, r in per_n.items()},
        "one_at_a_time_runs_per_s": {str(n): r["script_runs_per_s"] for n, r in per_n.items()},
        "cpu_us_per_run_step": {str(n): 1e6 * r["batched_cpu_s_per_run_step"] for n, r in per_n.items()},
        "one_at_a_time_cpu_us_per_step": {str(n): 1e6 * r["script_cpu_s_per_step"] for n, r in per_n.items()},
        "speedup_per_n": {str(n): r["speedup"] for n, r in per_n.items()},
        "speedup_vs_one_at_a_time": grid_script_cpu / grid_cpu,
        "wall_speedup_per_n": {str(n): r["wall_speedup"] for n, r in per_n.items()},
        "mean_steps_per_run": {str(n): r["steps_per_run"] for n, r in per_n.items()},
        "peak_rss_mb_driver": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "peak_rss_mb_workers": workers_rss_mb,
        "peak_rss_mb_default_batch": probe_kb / 1024.0,
        "default_batch_probe": {"n": n_max, "batch": probe_batch},
        "targets": {
            "full_grid_s": TARGET_FULL_GRID_S,
            "full_grid_s_issue_14": TARGET_FULL_GRID_S_14,
            "cpu_us_per_run_step_issue_14": TARGET_US_PER_RUN_STEP_14,
            "speedup": TARGET_SPEEDUP,
            "memory_mb": TARGET_MEMORY_MB,
        },
        "cpu_count": os.cpu_count(),
    }


def _table(res: dict) -> str:
    lines = [
        f"sweep benchmark, defence {res['defence']}, {res['workers']} workers, max {res['max_duration_s']} s per run, "
        f"batches of {res['batch_runs']} runs (CPU time: the machine is shared)",
        f"{'N':>4} {'batched runs/s':>15} {'one-at-a-time runs/s':>21} {'us/run-step':>12} {'us/step alone':>14} "
        f"{'speedup':>8} {'steps/run':>10}",
    ]
    for n in res["runs_per_s"]:
        lines.append(
            f"{n:>4} {res['runs_per_s'][n]:>15.2f} {res['one_at_a_time_runs_per_s'][n]:>21.3f} "
            f"{res['cpu_us_per_run_step'][n]:>12.0f} {res['one_at_a_time_cpu_us_per_step'][n]:>14.0f} "
            f"{res['speedup_per_n'][n]:>8.1f} {res['mean_steps_per_run'][n]:>10.0f}"
        )
    ok = lambda b: "ok" if b else "MISSED"  # noqa: E731
    est, sp, mem = res["estimated_full_grid_s"], res["speedup_vs_one_at_a_time"], res["peak_rss_mb_default_batch"]
    lines += [
        f"full grid ({res['full_grid_runs']} runs) on {res['workers']} idle cores: estimated {est:.0f} s "
        f"(target <= {TARGET_FULL_GRID_S:.0f} s: {ok(est <= TARGET_FULL_GRID_S)})",
        f"issue 14: full grid <= {TARGET_FULL_GRID_S_14:.0f} s: {ok(est <= TARGET_FULL_GRID_S_14)}; "
        + "; ".join(
            f"N = {n}: {res['cpu_us_per_run_step'][n]:.0f} us/run-step (target <= {t:.0f}: "
            f"{ok(res['cpu_us_per_run_step'][n] <= t)})"
            for n, t in TARGET_US_PER_RUN_STEP_14.items()
            if n in res["cpu_us_per_run_step"]
        ),
        f"speedup vs one at a time (grid-weighted, per core): {sp:.1f}x (target >= {TARGET_SPEEDUP:.0f}x: "
        f"{ok(sp >= TARGET_SPEEDUP)})",
        f"slice through the engine: {res['slice_runs']} runs in {res['slice_engine_s']:.1f} s wall, "
        f"{res['slice_engine_cpu_s']:.1f} CPU s (load average {res['load_average_1min_at_end']:.1f} on "
        f"{res['cpu_count']} cores); x {res['full_grid_runs'] // res['slice_runs']}: "
        f"{res['slice_extrapolated_full_grid_s']:.0f} s wall here, "
        f"{res['slice_extrapolated_full_grid_s_idle_machine']:.0f} s idle (small batches: an upper bound)",
        f"peak RSS: default batch of {res['default_batch_probe']['batch']} runs "
        f"at N = {res['default_batch_probe']['n']}: "
        f"{mem:.0f} MB (target < {TARGET_MEMORY_MB:.0f} MB: {ok(mem < TARGET_MEMORY_MB)}); "
        f"workers {res['peak_rss_mb_workers']:.0f} MB; driver {res['peak_rss_mb_driver']:.0f} MB",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line of the benchmark."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--runs-per-cell", type=int, default=20, help="runs per cell of the slice (default 20; the docs quote 100)"
    )
    p.add_argument(
        "--batch-runs",
        type=int,
        default=None,
        help="runs of the per-N batch (default 160: the cost per run-step has levelled off by then; with "
        "--barrier alone 100, the grid's batch at 100 runs per cell)",
    )
    p.add_argument("--script-runs", type=int, default=2, help="one-at-a-time runs per N (default 2)")
    p.add_argument("--workers", type=int, default=engines.default_workers(), help="engine workers (default: cores)")
    p.add_argument("--defence", default="switching", choices=constants.DEFENCES)
    p.add_argument("--max-duration", type=float, default=grid.SweepConfig().max_duration_s)
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON")
    p.add_argument(
        "--reference", type=Path, default=None, metavar="TREE",
        help="instead: per-run-step CPU of this tree against the source tree TREE (e.g. a `git worktree add` "
        "of another commit), one batch per N in fresh processes, interleaved",
    )
    p.add_argument("--sizes", default=None,
                   help="with --reference: team sizes (default 8,24); with --barrier alone: default 8,12,16,20,24")
    p.add_argument("--repeats", type=int, default=None,
                   help="with --reference: probes per N and tree (default 3); with --barrier alone: default 1")
    p.add_argument("--barrier", action="store_true",
                   help="unicycles behind the certificate: with --reference, against TREE; alone, the batched "
                   "certificate against the per-run one and the barrier grid's estimate (see the module docstring)")
    p.add_argument("--defences", default="switching", help="with --barrier alone: defences (default switching)")
    p.add_argument("--grid-runs", type=int, default=100, help="with --barrier alone: runs per cell of the grid")
    p.add_argument("--no-reference", action="store_true", help="with --barrier alone: skip the per-run reference")
    p.add_argument("--engine", action="store_true", help="with --barrier alone: also run the grid through the engine")
    args = p.parse_args(argv)
    barrier_only = args.barrier and args.reference is None
    if args.batch_runs is None:
        args.batch_runs = 100 if barrier_only else 160
    if args.repeats is None:
        args.repeats = 1 if barrier_only else 3
    if args.sizes is None:
        args.sizes = "8,12,16,20,24" if barrier_only else "8,24"
    if min(args.runs_per_cell, args.batch_runs, args.script_runs, args.workers, args.repeats, args.grid_runs) < 1:
        p.error("--runs-per-cell, --batch-runs, --script-runs, --workers, --repeats and --grid-runs must be >= 1")
    if barrier_only:
        args.sizes = [int(v) for v in args.sizes.split(",")]
        args.defences = [d.strip() for d in args.defences.split(",")]
        bad = [d for d in args.defences if d not in constants.DEFENCES]
        if bad:
            p.error(f"--defences: expected some of {', '.join(constants.DEFENCES)}, got {', '.join(bad)}")
        res = barrier_bench(args)
        print(_barrier_table(res))
        if args.json is not None:
            args.json.write_text(json.dumps(res, indent=2) + "\n")
        return 0
    if args.reference is not None:
        if not (args.reference / "resilient" / "__init__.py").is_file():
            p.error(f"--reference: {args.reference} holds no resilient/ package")
        args.sizes = [int(v) for v in args.sizes.split(",")]
        res = side_by_side(args)
        print(_side_table(res))
        if args.json is not None:
            args.json.write_text(json.dumps(res, indent=2) + "\n")
        return 0
    res = bench(args)
    print(_table(res))
    if args.json is not None:
        args.json.write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
