"""How close N honest robots settle around their centroid behind the default barrier certificate (issue 20).

For each N, ``--runs`` runs: random connected initial positions (the sweep's
``scenarios.random_initial_positions``: every robot within 0.8 m of another,
0.2 m apart), no attack, nominal consensus (defence ``none``), unicycles
behind the unicycle barrier certificate with boundary (the ``--barrier``
sweep's plant, ``simulate(dynamics="unicycle")``). The consensus stop is
disabled (tolerance 1 mm), so each run goes on until it has settled: the
stall rule ends it when the farthest robot's distance to the centroid has not
dropped by 1 cm in 10 s, or at ``--max-duration``. The settled radius of a
run is that distance at its end (``SimResult.max_centroid_final_m``).

The settled radii are bimodal: most runs gather around the centroid, a few
stop in a stretched deadlock that the certificate holds apart (counted per N
as ``deadlocked``: more than ``GATHERED_FACTOR`` times the median). The
criterion's radius for N is ``max(0.4, p99 of the gathered runs + 0.05)``,
made non-decreasing in N.

Writes ``OUT/reachable-radius-runs.csv`` (one row per run: N, run (its seed is
``SeedSequence([ROOT_SEED, N]).spawn(runs)[run]``), settled radius, end time,
whether it stalled) and
``OUT/reachable-radius-summary.csv`` (per N: runs, deadlocked runs, median,
90th and 99th percentiles, the gathered runs' 99th percentile and maximum,
and the radius), and prints the summary as a markdown table. ``--from-runs
CSV`` recomputes the summary from a runs file without simulating.

Usage::

    python scripts/reachable_radius.py --sizes 4-24 --runs 100 --workers 2 --out docs/results
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from resilient.method.attacks.plan import AttackPlan
from resilient.method.attacks.schedule import AttackSchedule
from resilient.method.scenarios import random_initial_positions
from resilient.method.team_step import TeamConfig
from resilient.simulation.batched import simulate

#: The criterion's radius is never below the paper's 0.4 m, and keeps this margin above the 99th percentile (m).
FLOOR_M = 0.4
MARGIN_M = 0.05
#: A run is gathered (not deadlocked) when it settles within this many times the median radius of its N.
GATHERED_FACTOR = 1.5
ROOT_SEED = 20_2012


def _sizes(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def settle(n: int, runs: int, max_duration_s: float, root_seed: int = ROOT_SEED) -> list[dict]:
    """``runs`` settled runs of ``n`` honest robots behind the certificate; one dict per run."""
    seeds = np.random.SeedSequence([root_seed, n]).spawn(runs)
    init = [np.random.default_rng(s.spawn(2)[0]) for s in seeds]
    rngs = [np.random.default_rng(s.spawn(2)[1]) for s in seeds]
    x0 = np.stack([random_initial_positions(n, g, connected=True) for g in init])
    config = TeamConfig(defence="none", criterion="centroid", consensus_tol_m=1e-3)
    plan = AttackPlan.stack([AttackSchedule(()).compile(n, config.dt)] * runs)
    steps = int(round(max_duration_s / config.dt))
    res = simulate(config, x0, plan, rngs, steps, dynamics="unicycle")
    return [
        {"n": n, "run": i, "settled_radius_m": float(res.max_centroid_final_m[i]), "end_s": float(res.duration_s[i]),
         "stalled": bool(res.stalled[i])}
        for i in range(runs)
    ]


def summary_row(n: int, radii: np.ndarray) -> dict:
    """Per-N statistics of the settled radii, the deadlocked runs set apart, and the criterion's radius.

    The settled radii are bimodal (measured: docs/results/reachable-radius.md): most runs gather
    around the centroid, a few stop in a stretched deadlock (a chain or an arc the certificate holds
    apart, 1.7 to 2.6 times the median). A run is *gathered* when its radius is at most
    ``GATHERED_FACTOR`` times the median of its N; the radius is ``max(0.4, p99 + 0.05)`` of those.
    """
    med = float(np.median(radii))
    gathered = radii[radii <= GATHERED_FACTOR * med]
    p99 = float(np.percentile(gathered, 99))
    return {
        "n": n, "runs": int(radii.size), "deadlocked": int(radii.size - gathered.size), "median_m": med,
        "p90_m": float(np.percentile(radii, 90)), "p99_all_m": float(np.percentile(radii, 99)),
        "p99_gathered_m": p99, "max_gathered_m": float(gathered.max()),
        "radius_m": round(max(FLOOR_M, p99 + MARGIN_M), 2),
    }


def monotone(summary: list[dict]) -> None:
    """Make the radius non-decreasing in N (more robots never fit in less room): a running maximum."""
    top = 0.0
    for row in summary:
        top = max(top, row["radius_m"])
        row["radius_m"] = top


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="4-24", help="team sizes, e.g. 4-24 or 8,16,24")
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--max-duration", type=float, default=90.0, help="longest run (s)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("docs/results"))
    ap.add_argument("--from-runs", type=Path, default=None, help="summarise this runs CSV instead of simulating")
    args = ap.parse_args(argv)
    sizes = _sizes(args.sizes)
    t0 = time.time()
    if args.from_runs is not None:
        rows = [{"n": int(r["n"]), "run": int(r["run"]), "settled_radius_m": float(r["settled_radius_m"]),
                 "end_s": float(r["end_s"]), "stalled": r["stalled"] == "True"}
                for r in csv.DictReader(open(args.from_runs))]
        results = [[r for r in rows if r["n"] == n] for n in sizes]
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(pool.map(settle, sizes, [args.runs] * len(sizes), [args.max_duration] * len(sizes)))
    rows = [r for per_n in results for r in per_n]
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "reachable-radius-runs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = [summary_row(n, np.array([r["settled_radius_m"] for r in per_n]))
               for n, per_n in zip(sizes, results, strict=True)]
    monotone(summary)
    with open(args.out / "reachable-radius-summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(summary[0]))
        w.writeheader()
        w.writerows(summary)
    meta = {"sizes": sizes, "runs": args.runs, "max_duration_s": args.max_duration, "root_seed": ROOT_SEED,
            "floor_m": FLOOR_M, "margin_m": MARGIN_M, "gathered_factor": GATHERED_FACTOR,
            "wall_s": round(time.time() - t0, 1),
            "stalled_runs": int(sum(r["stalled"] for r in rows)), "total_runs": len(rows)}
    if args.from_runs is None:  # the simulation's own record (its wall time) stays with its runs
        (args.out / "reachable-radius-config.json").write_text(json.dumps(meta, indent=1) + "\n")
    print("| N | runs | deadlocked | median (m) | p90 (m) | p99, all (m) | p99, gathered (m) | radius (m) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for s in summary:
        print(f"| {s['n']} | {s['runs']} | {s['deadlocked']} | {s['median_m']:.3f} | {s['p90_m']:.3f} "
              f"| {s['p99_all_m']:.3f} | {s['p99_gathered_m']:.3f} | {s['radius_m']:.2f} |")
    print(json.dumps(meta))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
