"""Consensus rate of the three defences under the paper's three attack scenarios (8 robots).

For each scenario (deception on robots 0, 1, 3, 7; DoS on 0, 1, 3, 4; hybrid on
0, 2, 5, 6: deception 3-8 s then DoS from 11 s; paper Figs. 3-5, 0-based ids)
and each defence (none = P0 only, W-MSR with F = 1, ours = switching), run
``--runs`` seeded runs from random connected initial positions with the
single-integrator team (no collision avoidance), and print the consensus rate
with its 95 % Wilson interval, the median time to consensus and the median
detection delay. Run ``r`` uses initial positions from seed ``r`` and the
simulation seed ``10_000 + r`` under every defence (common random numbers).
``--mu`` repeats the DoS and hybrid scenarios for each DoS stale probability
(the detection benchmark uses 0.5, the attacks' default, and 0.8); the
deception scenario does not depend on it and runs once.

    python bench/scenarios.py [--runs 200] [--max-steps 1200] [--mu 0.5 0.8] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from resilient.method import scenarios, team_step
from resilient.method.attacks import plan as attack_plan
from resilient.method.constants import DEFENCES, TIME_STEP
from resilient.method.metrics import wilson_interval
from resilient.simulation import batched

SCENARIOS = ("deception", "dos", "hybrid")
N_ROBOTS = 8
DT = TIME_STEP


def run(runs: int, max_steps: int, batch: int, mus=(None,), scenario_names=SCENARIOS, defences=DEFENCES) -> list[dict]:
    rows = []
    for name in scenario_names:
        for mu in mus if name != "deception" else mus[:1]:
            plan = scenarios.experiment_schedule(name, mu=mu).compile(N_ROBOTS, DT)
            mu_used = float(plan.dos_mu.max()) if name != "deception" else None
            for defence in defences:
                rows.append(_row(name, mu_used, defence, plan, runs, max_steps, batch))
    return rows


def _row(name, mu, defence, plan, runs, max_steps, batch) -> dict:
    config = team_step.TeamConfig(defence=defence)
    cons, ttc, delay, wall, ends, stalled = [], [], [], 0.0, [], []
    for start in range(0, runs, batch):
        seeds = range(start, min(runs, start + batch))
        x0 = np.stack([scenarios.random_initial_positions(N_ROBOTS, np.random.default_rng(s)) for s in seeds])
        plans = attack_plan.AttackPlan.stack([plan] * len(seeds))
        rngs = [np.random.default_rng(10_000 + s) for s in seeds]
        t0 = time.perf_counter()
        res = batched.simulate(config, x0, plans, rngs, max_steps)
        wall += time.perf_counter() - t0
        cons.append(res.consensus)
        ttc.append(res.time_to_consensus_s)
        delay.append(res.detection_delay_s[res.attacked])
        ends.append(res.end_step)
        stalled.append(res.stalled)
    c = np.concatenate(cons)
    lo, hi = wilson_interval(int(c.sum()), c.size)
    t = np.concatenate(ttc)
    d = np.concatenate(delay)
    return {
        "scenario": name,
        "mu": mu,
        "defence": defence,
        "runs": int(c.size),
        "consensus_rate": float(c.mean()),
        "ci_low": float(lo),
        "ci_high": float(hi),
        "time_to_consensus_median_s": float(np.nanmedian(t)) if np.isfinite(t).any() else None,
        "detection_delay_median_s": float(np.nanmedian(d)) if np.isfinite(d).any() else None,
        "detected_fraction": float(np.isfinite(d).mean()),
        "stalled": int(np.concatenate(stalled).sum()),
        "wall_s": wall,
        "run_steps_per_s": float(np.concatenate(ends).sum() / wall),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--max-steps", type=int, default=1200, help="longest run in steps (1200 = 39.6 s)")
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--mu", type=float, nargs="+", default=None, help="DoS stale probabilities (default: the attack's)")
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    ap.add_argument("--defences", nargs="+", default=list(DEFENCES), choices=DEFENCES)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    a = ap.parse_args(argv)
    rows = run(a.runs, a.max_steps, a.batch, tuple(a.mu) if a.mu else (None,), a.scenarios, a.defences)
    if a.json:
        json.dump({"n_robots": N_ROBOTS, "criterion": "pairwise", "tol_m": 0.4, "rows": rows}, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(f"{N_ROBOTS} robots, single integrator, criterion: every pair within 0.4 m held 1 s, {a.runs} runs each")
    print(
        f"{'scenario':10s} {'mu':>4s} {'defence':10s} {'rate':>6s} {'95% CI':>15s} {'t_cons med s':>13s} "
        f"{'delay med s':>12s} {'stalled':>8s} {'run-steps/s':>12s}"
    )
    for r in rows:
        fmt = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731
        print(
            f"{r['scenario']:10s} {fmt(r['mu']):>4s} {r['defence']:10s} {r['consensus_rate']:6.3f} "
            f"[{r['ci_low']:.3f}, {r['ci_high']:.3f}] {fmt(r['time_to_consensus_median_s']):>13s} "
            f"{fmt(r['detection_delay_median_s']):>12s} {r['stalled']:8d} {r['run_steps_per_s']:12.0f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
