"""Detection benchmark: threshold tables and detector rates (seeded Monte Carlo).

    python bench/detection.py [--json OUT] [--runs 400]

Status: resilient.team.simulate (engineer B) did not exist when this was
written, so this script measures the detector statistics from their pure
functions (resilient.detection.cusum_update / bernoulli_increments) on
synthetic inputs with the exact null distributions: z ~ chi2(2) for the
residual CUSUM (the steady-state filter's normalised residual, checked in
tests/resilient/test_estimation.py) and Bernoulli(mu0) stale indicators.
The closed-loop rows (8-robot team with consensus) are to be added on top of
team.simulate; see docs/detection.md.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from resilient import detection as dn
from resilient.model import LTIModel

STEPS = 27000


def bernoulli_table(hs, runs, seed=100):
    rows = []
    for h in hs:
        cfg = dn.DetectionConfig(bernoulli_threshold=h)
        rng = np.random.default_rng([seed, int(h * 10)])
        g = np.zeros(runs)
        alarms = 0
        for _ in range(STEPS):
            g, a = dn.cusum_update(g, dn.bernoulli_increments(cfg, rng.random(runs) < cfg.mu0), h)
            alarms += int(a.sum())
        delays = {}
        for mu in (0.5, 0.8):
            g = np.zeros(runs)
            first = np.full(runs, -1)
            for k in range(600):
                g, a = dn.cusum_update(g, dn.bernoulli_increments(cfg, rng.random(runs) < mu), h)
                first = np.where((first < 0) & a, k, first)
            delays[mu] = first
        rows.append(dict(h=h, false_alarms_per_27k=alarms / runs,
                         delay_median_s_mu05=float(np.median(delays[0.5]) * 0.033), delay_p90_s_mu05=float(np.percentile(delays[0.5], 90) * 0.033),
                         delay_median_s_mu08=float(np.median(delays[0.8]) * 0.033), detection_rate_mu05=float((delays[0.5] >= 0).mean())))
    return rows


def cusum_table(pairs, runs, seed=200, bias_m=(0.2, 0.3, 0.45, 0.6)):
    m = LTIModel.robotarium()
    st = m.steady_state()
    K = st.K[0, 0]
    rows = []
    for b, tau in pairs:
        rng = np.random.default_rng([seed, int(b * 10), int(tau)])
        s = np.zeros(runs)
        alarms = 0
        for _ in range(STEPS):
            z = rng.chisquare(2, runs)
            s, a = dn.cusum_update(s, z - b, tau)
            alarms += int(a.sum())
        row = dict(b=b, tau=tau, false_alarms_per_27k=alarms / runs)
        for a_m in bias_m:
            # residual after a step bias a_m: a (1-K)^j + noise, noise ~ N(0, S)
            s = np.zeros(runs)
            hit = np.zeros(runs, bool)
            for j in range(60):
                r = a_m * (1 - K) ** j * np.stack([np.ones(runs), np.zeros(runs)], -1) + rng.normal(0, np.sqrt(st.S[0, 0]), (runs, 2))
                z = dn.normalised_residual(r, st.S_inv)
                s, al = dn.cusum_update(s, z - b, tau)
                hit |= al
            row[f"detect_{a_m}"] = float(hit.mean())
        rows.append(row)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", default=None)
    ap.add_argument("--runs", type=int, default=400)
    args = ap.parse_args()
    bt = bernoulli_table([8.0, 10.0, 12.0], args.runs)
    ct = cusum_table([(4.0, 20.0), (6.0, 25.0), (8.0, 30.0)], args.runs)
    print("Bernoulli CUSUM (mu0 = 0.05, mu1 = 0.3)")
    for r in bt:
        print("  " + ", ".join(f"{k}={v:.3g}" for k, v in r.items()))
    print("Residual CUSUM (transient of a step bias, 60 steps)")
    for r in ct:
        print("  " + ", ".join(f"{k}={v:.3g}" for k, v in r.items()))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"bernoulli_table": bt, "cusum_table": ct}, fh, indent=2)


if __name__ == "__main__":
    main()
