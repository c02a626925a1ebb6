"""How far the stealthy deception pushes a robot's estimate before any detector fires: computed and measured.

Computed: :func:`resilient.method.attacks.stealthy.stealthy_bound` (the rate
and the reach the detectors' definitions allow, docs/detection.md). Measured:
closed-loop runs of the team (``resilient.simulation.batched.simulate``, our
defence, every detector on), each with ``--liars`` of ``--n`` robots under the
stealthy attack from a random onset, observed for ``--duration`` s (no early
end). For each liar: the largest push ``||x_hat - x||`` (its estimate, hence
its broadcast claim, against its true position) before its first flag of any
type, or over the whole window when it is never flagged, as the systematic
offset: the norm of the mean of ``x_hat - x`` over the last second before the
first flag (or the end), which averages the filter's noise (0.03 m per axis)
out; whether it was flagged; beside it the same runs with the ramp ``--factors`` times faster and
reaching ``factor`` times as far (a plain ``Deception`` ramp), which the
detectors should catch.

Usage::

    python scripts/stealthy_reach.py --runs 200 [--json out.json]

Prints one line per factor: liars flagged, the median and 90th percentile of
the push before the first flag (m), and the median time to the first flag (s).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from resilient.method import scenarios
from resilient.method.attacks.plan import AttackPlan, window_step
from resilient.method.attacks.schedule import AttackSchedule, Deception
from resilient.method.attacks.stealthy import Stealthy, stealthy_bound
from resilient.method.team_step import TeamConfig
from resilient.simulation import batched

__all__ = ["measure", "main"]


def _schedule(targets: tuple[int, ...], onset_s: float, factor: float, config: TeamConfig) -> AttackSchedule:
    if factor == 1.0:
        return AttackSchedule(
            tuple(Stealthy((t,), onset_s, detection=config.detection, model=config.model) for t in targets)
        )
    reach, ramp_steps = Stealthy((0,), onset_s, detection=config.detection, model=config.model).ramp(config.dt)
    mag = (factor * reach, factor * reach)  # the same ramp time: factor times the rate, to factor times the reach
    return AttackSchedule(
        tuple(Deception((t,), onset_s, profile="ramp", magnitude=mag, ramp_s=ramp_steps * config.dt) for t in targets)
    )


def measure(
    factor: float = 1.0, *, runs: int = 100, n: int = 8, liars: int = 2, duration_s: float = 16.0, seed: int = 0
) -> dict[str, Any]:
    """Closed-loop push of ``liars`` stealthy robots (``factor`` times the bound's rate and reach).

    Returns
    -------
    dict
        ``flagged`` (share of liars flagged during their window), ``push_median_m``, ``push_p90_m``,
        ``push_max_m`` (over liars: ``||mean(x_hat - x)||`` over the last second before the first flag),
        ``delay_median_s`` (first flag minus onset, flagged liars), ``liars``.
    """
    config = TeamConfig(consensus_tol_m=1e-9, stall_s=0.0)  # observe every run for the whole duration
    steps = int(round(duration_s / config.dt))
    root = np.random.default_rng(seed)
    x0s, plans, rngs, onsets, targets = [], [], [], [], []
    for _ in range(runs):
        g = np.random.default_rng(root.integers(2**63))
        x0s.append(scenarios.random_initial_positions(n, g))
        t = tuple(sorted(int(i) for i in g.choice(n, size=liars, replace=False)))
        onset = float(g.uniform(2.0, 6.0))
        plans.append(_schedule(t, onset, factor, config).compile(n, config.dt))
        rngs.append(np.random.default_rng(g.integers(2**63)))
        onsets.append(window_step(onset, config.dt))
        targets.append(t)
    res = batched.simulate(config, np.stack(x0s), AttackPlan.stack(plans), rngs, steps, record_traces=True)
    assert res.traces is not None
    push, flagged, delays = [], [], []
    last = int(round(1.0 / config.dt))
    for b in range(runs):
        err = res.traces["x_hat"][b] - res.traces["x"][b]  # (T, N, 2)
        flags = res.traces["flag"][b]
        for i in targets[b]:
            up = np.nonzero(flags[onsets[b]:, i] > 0)[0]
            stop = onsets[b] + (int(up[0]) if up.size else steps - onsets[b])
            seen = err[max(onsets[b], stop - last):max(stop, onsets[b] + 1), i]
            push.append(float(np.linalg.norm(seen.mean(axis=0))))
            flagged.append(bool(up.size))
            if up.size:
                delays.append(float(up[0]) * config.dt)
    push_a = np.asarray(push)
    return {
        "factor": factor,
        "liars": len(push),
        "flagged": float(np.mean(flagged)),
        "push_median_m": float(np.median(push_a)),
        "push_p90_m": float(np.quantile(push_a, 0.9)),
        "push_max_m": float(push_a.max()),
        "delay_median_s": float(np.median(delays)) if delays else math.nan,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=200, help="closed-loop runs per factor (default 200)")
    parser.add_argument("--n", type=int, default=8, help="robots (default 8)")
    parser.add_argument("--liars", type=int, default=2, help="stealthy robots per run (default 2)")
    parser.add_argument("--duration", type=float, default=16.0, help="observed time per run, s (default 16)")
    parser.add_argument("--factors", type=float, nargs="+", default=[1.0, 2.0, 4.0],
                        help="ramp rate and reach as multiples of the bound (default 1 2 4)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="write the numbers here too")
    args = parser.parse_args(argv)
    bound = stealthy_bound()
    print(f"computed (default DetectionConfig): rate {bound.rate_m_per_step:.5f} m/step "
          f"({bound.rate_m_per_step / TeamConfig().dt:.3f} m/s; residual CUSUM allows "
          f"{bound.rate_cusum_m_per_step:.5f}, bias GLR {bound.rate_glr_m_per_step:.5f}), reach {bound.reach_m:.4f} m "
          f"(DoA check) in {bound.ramp_steps:.1f} steps")
    rows = []
    for factor in args.factors:
        row = measure(factor, runs=args.runs, n=args.n, liars=args.liars, duration_s=args.duration, seed=args.seed)
        rows.append(row)
        print(f"x{factor:g}: {row['liars']} liars, flagged {row['flagged']:.3f}, push at the first flag median "
              f"{row['push_median_m']:.4f} m, p90 {row['push_p90_m']:.4f} m, max {row['push_max_m']:.4f} m, "
              f"first flag median {row['delay_median_s']:.2f} s after onset")
    if args.json is not None:
        args.json.write_text(json.dumps({"bound": bound._asdict(), "measured": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
