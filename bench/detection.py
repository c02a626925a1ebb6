"""Detection benchmark: threshold tables and closed-loop detector rates (seeded Monte Carlo).

    python bench/detection.py [--runs 1000] [--null-steps 2700] [--table-runs 200] [--parts ...] [--json OUT]

Two parts.

1. Threshold tables (the tables the defaults of ``DetectionConfig`` were
   chosen from), from the detectors' pure functions on exact null inputs:

   * bias GLR (``detection.glr_update``): residual sequences of the
     steady-state filter generated from its error dynamics
     ``e-_{k+1} = A (e-_k - K r_k) + w_k``, ``r_k = C e-_k + v_k`` (the
     residual does not depend on the control input, so this *is* the closed
     loop's residual), for two plants: the filter's model (``w ~ N(0, Q)``,
     white residuals) and the noise-free single integrator of
     ``team.simulate`` (coloured residuals); detection of a step bias of
     random direction from its onset transient alone, within 2 s;
   * residual CUSUM on ``z`` (the SPEC's type-1 CUSUM) on the same residuals;
   * Bernoulli CUSUM on Bernoulli(mu0) stale indicators.

2. Closed-loop rows (the issue's targets): ``resilient.simulation.batched.simulate``, the
   8-robot single-integrator team with the default switching defence (P0
   consensus running until a flag switches the protocol), random connected
   starts (``scenarios.random_initial_positions``), 2 of 8 robots attacked
   with onsets U(2, 6) s (``scenarios.random_schedule``), each run observed
   for 10 s after the last onset. Detection = the attacked robot's own flag
   naming the attack, up in its window (``resilient.method.metrics.DetectionTally``);
   delay = that flag's step minus onset; wrong type = the first flag in the
   window names another type. False alarms: flag raisings
   (``SimResult.false_alarms``; until 2026-12-17 detector threshold
   crossings) with no attack at all, counted over ``--null-steps``
   steps per run and scaled to alarms per robot per 27,000 steps (the
   testbed's 15-minute maximum). Also: flag up during the attack window
   (the DoA evidence keeps it), honest robots flagged; the hard case (4 of 8
   robots deceived, 0.3 m); no attack with nominal link loss mu0 (the
   Bernoulli CUSUM's null); no attack with unicycles behind the barrier
   certificate (the experiment scripts' plant), the filter fed the applied
   velocity. (The received power passed to ``detect`` and the applied
   velocity were first measured here as changes to team.py; team.py has done
   both since 2026-12-12, and the harnesses that measured them are gone.)

Every number is seeded (run ``b`` of a row uses ``default_rng([row_seed, b])``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import numpy as np

from resilient.method import scenarios, team_step
from resilient.method.attacks import plan as attack_plan
from resilient.method.attacks.schedule import AttackSchedule
from resilient.method.constants import TIME_STEP
from resilient.method.detection import config as detection_config
from resilient.method.detection import detectors as dn
from resilient.method.detection import glr
from resilient.method.metrics import wilson_interval
from resilient.method.model import LTIModel
from resilient.simulation import batched

STEPS_27K = 27000
DT = TIME_STEP
N_ROBOTS = 8


# ---------------------------------------------------------------------------
# Part 1: threshold tables from the pure functions


def _null_residuals(model, rng, runs, steps, process_noise, burn_in=200):
    """Yield the steady-state filter's residuals ``(runs, m)`` step by step (no attack)."""
    st = model.steady_state()
    A, C, K = model.A, model.C, st.K
    Lq = np.linalg.cholesky(model.Q)
    Lr = np.linalg.cholesky(model.R)
    # Start at the filter's own error covariance; the noise-free plant then settles during burn-in.
    e = rng.standard_normal((runs, model.n)) @ np.linalg.cholesky(st.P).T
    for k in range(burn_in + steps):
        r = e @ C.T + rng.standard_normal((runs, model.m)) @ Lr.T
        e = (e - r @ K.T) @ A.T
        if process_noise:
            e = e + rng.standard_normal((runs, model.n)) @ Lq.T
        if k >= burn_in:
            yield r


def glr_table(thresholds, runs, seed=300, biases=(0.2, 0.3, 0.45, 0.6), horizon_s=2.0):
    """False alarms of the bias GLR per 27k steps (two plants) and onset-transient detection per bias."""
    model = LTIModel.robotarium()
    cfg = detection_config.DetectionConfig()
    sig = glr.bias_signature(model, cfg.glr_window)
    h = np.asarray(thresholds, float)[:, None]
    out = {float(t): {"h_glr": float(t)} for t in thresholds}
    for label, pn in (("fa_model_plant", True), ("fa_si_plant", False)):
        rng = np.random.default_rng([seed, int(pn)])
        sums = np.zeros((h.shape[0], runs, sig.window, model.m))
        alarms = np.zeros(h.shape[0], np.int64)
        for r in _null_residuals(model, rng, runs, STEPS_27K, pn):
            sums, _, a = glr.glr_update(sig, sums, np.broadcast_to(r, (h.shape[0],) + r.shape), h)
            alarms += a.sum(axis=1)
        for t, n_a in zip(thresholds, alarms, strict=False):
            out[float(t)][label] = n_a / runs
    horizon = int(round(horizon_s / DT))
    for a_m in biases:
        rng = np.random.default_rng([seed, 2, int(round(a_m * 100))])
        th = rng.uniform(0.0, 2 * math.pi, runs)
        alpha = a_m * np.stack([np.cos(th), np.sin(th)], -1)
        # Residuals of the noise-free plant (as in simulate) plus the bias response G_j alpha.
        response = glr.bias_signature(model, horizon).G  # the bias's residual response beyond W too
        sums = np.zeros((h.shape[0], runs, sig.window, model.m))
        first = np.full((h.shape[0], runs), -1)
        for j, r in enumerate(_null_residuals(model, rng, runs, horizon, False)):
            r = r + alpha @ response[j].T
            sums, _, a = glr.glr_update(sig, sums, np.broadcast_to(r, (h.shape[0],) + r.shape), h)
            first = np.where((first < 0) & a, j, first)
        for i, t in enumerate(thresholds):
            hit = first[i] >= 0
            row = out[float(t)]
            row[f"detect_{a_m}"] = float(hit.mean())
            row[f"delay_median_s_{a_m}"] = float(np.median(first[i][hit]) * DT) if hit.any() else float("nan")
    return list(out.values())


def cusum_table(pairs, runs, seed=200, biases=(0.2, 0.3, 0.45, 0.6), horizon_s=2.0):
    """Residual CUSUM on z: false alarms per 27k steps (noise-free SI plant) and onset-transient detection."""
    model = LTIModel.robotarium()
    st = model.steady_state()
    sig = glr.bias_signature(model, 200)
    b = np.array([p[0] for p in pairs])[:, None]
    tau = np.array([p[1] for p in pairs])[:, None]
    rows = [{"b": float(p[0]), "tau": float(p[1])} for p in pairs]
    for label, pn in (("fa_model_plant", True), ("fa_si_plant", False)):
        rng = np.random.default_rng([seed, int(pn)])
        s = np.zeros((len(pairs), runs))
        alarms = np.zeros(len(pairs), np.int64)
        for r in _null_residuals(model, rng, runs, STEPS_27K, pn):
            s, a = dn.cusum_update(s, dn.normalised_residual(r, st.S_inv)[None] - b, tau)
            alarms += a.sum(axis=1)
        for row, n in zip(rows, alarms, strict=False):
            row[label] = n / runs
    horizon = int(round(horizon_s / DT))
    for a_m in biases:
        rng = np.random.default_rng([seed, 2, int(round(a_m * 100))])
        th = rng.uniform(0.0, 2 * math.pi, runs)
        alpha = a_m * np.stack([np.cos(th), np.sin(th)], -1)
        s = np.zeros((len(pairs), runs))
        hit = np.zeros((len(pairs), runs), bool)
        for j, r in enumerate(_null_residuals(model, rng, runs, horizon, False)):
            r = r + alpha @ sig.G[j].T
            s, a = dn.cusum_update(s, dn.normalised_residual(r, st.S_inv)[None] - b, tau)
            hit |= a
        for row, hh in zip(rows, hit, strict=False):
            row[f"detect_{a_m}"] = float(hh.mean())
    return rows


def bernoulli_table(hs, runs, seed=100):
    """Bernoulli CUSUM: false alarms per 27k steps at mu0 and delays at mu = 0.5, 0.8."""
    rows = []
    for h in hs:
        cfg = detection_config.DetectionConfig(bernoulli_threshold=h)
        rng = np.random.default_rng([seed, int(h * 10)])
        g = np.zeros(runs)
        alarms = 0
        for _ in range(STEPS_27K):
            g, a = dn.cusum_update(g, dn.bernoulli_increments(cfg, rng.random(runs) < cfg.mu0), h)
            alarms += int(a.sum())
        row = {"h": float(h), "fa": alarms / runs}
        for mu in (0.5, 0.8):
            g = np.zeros(runs)
            first = np.full(runs, -1)
            for k in range(600):
                g, a = dn.cusum_update(g, dn.bernoulli_increments(cfg, rng.random(runs) < mu), h)
                first = np.where((first < 0) & a, k, first)
            row[f"delay_median_s_{mu}"] = float(np.median(first) * DT)
            row[f"delay_p90_s_{mu}"] = float(np.percentile(first, 90) * DT)
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------
# Part 2: closed loop on team.simulate


def _batch(row_seed, runs, schedule_fn, link_loss=0.0):
    x0, plans, rngs = [], [], []
    for b in range(runs):
        rng = np.random.default_rng([row_seed, b])
        x0.append(scenarios.random_initial_positions(N_ROBOTS, rng))
        plans.append(schedule_fn(rng).compile(N_ROBOTS, DT, link_loss=link_loss))
        rngs.append(rng)
    return np.array(x0), attack_plan.AttackPlan.stack(plans), rngs


def _config(detection=None):
    # A tolerance no run can meet and no stall rule: every run lasts its full horizon
    # (a fixed observation window; the sums below still count only the steps simulated).
    kw = {} if detection is None else {"detection": detection}
    if "stall_s" in {f.name for f in dataclasses.fields(team_step.TeamConfig)}:
        kw["stall_s"] = 0.0
    return team_step.TeamConfig(consensus_tol_m=1e-9, **kw)


def _simulate_chunks(config, x0, plans, rngs, steps, chunk, traces=False):
    results = []
    for lo in range(0, x0.shape[0], chunk):
        hi = min(lo + chunk, x0.shape[0])
        results.append(batched.simulate(config, x0[lo:hi], plans.take(np.arange(lo, hi)), rngs[lo:hi], steps,
                                     record_traces=traces))
    return results


def null_row(runs, steps, chunk, detection=None, seed=41, dynamics="si", link_loss=0.0):
    x0, plans, rngs = _batch(seed, runs, lambda rng: AttackSchedule(()), link_loss)
    alarms = 0
    robot_steps = 0
    cfg = _config(detection)
    for lo in range(0, runs, chunk):
        hi = min(lo + chunk, runs)
        res = batched.simulate(cfg, x0[lo:hi], plans.take(np.arange(lo, hi)), rngs[lo:hi], steps, dynamics=dynamics)
        alarms += int(res.false_alarms.sum())
        robot_steps += int(res.end_step.sum()) * N_ROBOTS
    rate = alarms / robot_steps * STEPS_27K
    lo, hi = (c * STEPS_27K / robot_steps for c in _poisson_interval(alarms))
    return {
        "dynamics": dynamics,
        "link_loss": link_loss,
        "runs": runs,
        "steps": steps,
        "robot_steps": robot_steps,
        "alarms": alarms,
        "per_robot_27k": rate,
        "ci95": [lo, hi],
    }


def _poisson_interval(n, z=1.96):
    # Wilson-Hilferty style approximation is enough for a table; exact at n = 0 upper bound.
    lo = 0.0 if n == 0 else n * (1 - 1 / (9 * n) - z / (3 * math.sqrt(n))) ** 3
    hi = (n + 1) * (1 - 1 / (9 * (n + 1)) + z / (3 * math.sqrt(n + 1))) ** 3
    return lo, hi


def attack_row(kind, magnitude, runs, chunk, seed, fraction=0.25, detection=None, observe_s=10.0):
    def fn(rng):
        if kind == "deception":
            return scenarios.random_schedule(N_ROBOTS, fraction, "deception", rng, magnitude=(magnitude, magnitude))
        return scenarios.random_schedule(N_ROBOTS, fraction, "dos", rng, mu=magnitude)
    x0, plans, rngs = _batch(seed, runs, fn)
    steps = int(round((6.0 + observe_s) / DT))
    det, wrong, delay, honest_acc, honest_runs_acc = [], [], [], 0, 0
    honest_alarms, honest_steps, up, window = 0, 0, 0, 0
    onset_all = plans.onset_step
    for c, res in enumerate(_simulate_chunks(_config(detection), x0, plans, rngs, steps, chunk, traces=True)):
        att = res.attacked
        onset = onset_all[c * chunk : c * chunk + res.batch]
        k = np.arange(steps)[None, :, None]
        in_win = (k >= onset[:, None, :]) & (k < res.end_step[:, None, None]) & att[:, None, :]
        up += int(((res.traces["flag"] > 0) & in_win).sum())
        window += int(in_win.sum())
        det.append(res.detected[att])
        wrong.append(res.wrong_type[att])
        delay.append(res.detection_delay_s[att])
        fl = res.traces["flag"] > 0
        acc = (fl & ~att[:, None, :]).any(axis=1)  # honest robot flagged at least once
        honest_acc += int(acc.sum())
        honest_runs_acc += int(acc.any(axis=1).sum())
        al = (res.traces["alarm_deception"] | res.traces["alarm_dos"]) & ~att[:, None, :]
        honest_alarms += int(al.sum())
        honest_steps += int(((~att) * res.end_step[:, None]).sum())
    det, wrong, delay = np.concatenate(det), np.concatenate(wrong), np.concatenate(delay)
    n_att = det.size
    d = delay[det]
    lo, hi = wilson_interval(int(det.sum()), n_att)
    n_honest = runs * N_ROBOTS - n_att
    return {
        "attack": kind,
        "magnitude": float(magnitude),
        "runs": runs,
        "attacked_robots": int(n_att),
        "detection_rate": float(det.mean()),
        "detection_ci95": [lo, hi],
        "delay_median_s": float(np.median(d)) if d.size else float("nan"),
        "delay_p90_s": float(np.percentile(d, 90)) if d.size else float("nan"),
        "wrong_type_rate": float(wrong.sum() / max(int(det.sum()), 1)),
        "flag_up_in_window": up / max(window, 1),
        "honest_flagged_rate": honest_acc / n_honest,
        "runs_with_honest_flagged": honest_runs_acc / runs,
        "honest_alarms_per_robot_27k": honest_alarms / honest_steps * STEPS_27K,
    }


# ---------------------------------------------------------------------------


def _print_rows(title, rows):
    print(title)
    for r in rows:
        print("  " + ", ".join(f"{k}={_fmt(v)}" for k, v in r.items()))
    sys.stdout.flush()


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


PARTS = ("tables", "null", "rows", "hard", "loss", "unicycle")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="closed-loop runs per row (>= 1000 for the issue's table)")
    ap.add_argument("--null-steps", type=int, default=2700, help="steps per no-attack run")
    ap.add_argument("--table-runs", type=int, default=200, help="robots x 27,000 steps per threshold-table entry")
    ap.add_argument("--chunk", type=int, default=250, help="runs simulated together")
    ap.add_argument("--unicycle-runs", type=int, default=100, help="no-attack runs behind the barrier certificate")
    ap.add_argument(
        "--parts",
        default=",".join(PARTS),
        help="comma list of: tables (threshold tables), null (no attack), rows (the issue's rows), "
        "hard (4 of 8 deceived), loss (no attack with nominal link loss mu0), "
        "unicycle (no attack behind the certificate)",
    )
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    parts = set(args.parts.split(","))
    unknown = parts - set(PARTS)
    if unknown:
        ap.error(f"--parts: unknown {sorted(unknown)}; choose from {PARTS}")
    out = {}
    t0 = time.time()
    if "tables" in parts:
        out["glr_table"] = glr_table([20.0, 22.0, 24.0, 26.0, 28.0], args.table_runs)
        _print_rows(
            "Bias GLR (W = 40): false alarms per 27k steps; onset-transient detection within 2 s", out["glr_table"]
        )
        out["cusum_table"] = cusum_table([(4.0, 20.0), (6.0, 25.0), (8.0, 30.0)], args.table_runs)
        _print_rows(
            "Residual CUSUM on z: false alarms per 27k steps; onset-transient detection within 2 s", out["cusum_table"]
        )
        out["bernoulli_table"] = bernoulli_table([8.0, 10.0, 12.0], args.table_runs)
        _print_rows("Bernoulli CUSUM (mu0 = 0.05, mu1 = 0.3)", out["bernoulli_table"])
    if "null" in parts:
        null = null_row(args.runs, args.null_steps, args.chunk)
        out["false_alarms_per_robot_run"] = null["per_robot_27k"]
        out["null"] = null
        _print_rows("No attack (alarms per robot per 27,000 steps)", [null])
    if "rows" in parts:
        rows = []
        for i, mag in enumerate((0.2, 0.3, 0.45, 0.6)):
            rows.append(attack_row("deception", mag, args.runs, args.chunk, seed=50 + i))
            _print_rows("", rows[-1:])
        for i, mu in enumerate((0.5, 0.8)):
            rows.append(attack_row("dos", mu, args.runs, args.chunk, seed=60 + i))
            _print_rows("", rows[-1:])
        out["rows"] = rows
    if "hard" in parts:
        hard = attack_row("deception", 0.3, args.runs, args.chunk, seed=70, fraction=0.5)
        out["hard_case_4_of_8"] = hard
        _print_rows("Hard case: 4 of 8 deceived (0.3 m)", [hard])
    if "loss" in parts:
        mu0 = detection_config.DetectionConfig().mu0
        nl = null_row(args.runs, args.null_steps, args.chunk, seed=42, link_loss=mu0)
        out["null_link_loss"] = nl
        _print_rows(f"No attack, nominal link loss {mu0} (stale samples at the Bernoulli CUSUM's mu0)", [nl])
    if "unicycle" in parts:
        uni = null_row(args.unicycle_runs, args.null_steps, args.chunk, dynamics="unicycle", seed=43)
        out["null_unicycle"] = uni
        _print_rows(
            "No attack, unicycles behind the barrier certificate (filter fed what team.simulate feeds it)", [uni]
        )
    out["seconds"] = time.time() - t0
    print(f"total {out['seconds']:.0f} s")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
