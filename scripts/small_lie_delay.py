"""Why a 0.2 m deception is detected later by the isolation DoA check than by the legacy one (issue 20, item 5).

For each detector configuration, ``--runs`` seeded runs of the bench's closed
loop (``bench/detection.py``'s rows: 8 robots, single integrators, our
defence, 2 of 8 robots deceived with a bias of exactly ``--magnitude`` m, onsets
U(2, 6) s, 10 s observed after the last onset), through the per-script loop
(``resilient.simulation.plant.run_model_loop``), whose log holds every
detector's statistic per step. Per deceived robot: the delay of its first
deception flag after the onset, and which detector's statistic crossed its
threshold first (residual CUSUM, bias GLR, DoA CUSUM); per configuration the
DoA check's per-step evidence ``g`` of the liars over their first second (its
CUSUM climbs by ``g - doa_bias`` a step). The detectors' own alarms are read
off each step's ``Detection`` (the team step's detector call, wrapped here:
the log keeps the statistics after their reset, not which one fired).

    python scripts/small_lie_delay.py --runs 100 --magnitude 0.2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics

import numpy as np

import resilient.method.team_step as team_step_module
from resilient.method import scenarios
from resilient.method.attacks.plan import window_step
from resilient.method.attacks.schedule import AttackSchedule, Deception
from resilient.method.detection.config import DetectionConfig
from resilient.method.team_step import TeamConfig
from resilient.simulation.plant import run_model_loop

CONFIGS = {
    "legacy": {"doa_model": "legacy"},
    "isolation, margin 2 (default)": {},
    "isolation, margin 1.75": {"doa_margin": 1.75},
    "isolation, margin 1.5": {"doa_margin": 1.5},
}


class _Recorder:
    """Wraps the team step's detector call and keeps each step's alarms per detector and DoA evidence."""

    def __init__(self) -> None:
        self.steps: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.inner = team_step_module.detect_kernel

    def __call__(self, *args, **kwargs):
        state, det = self.inner(*args, **kwargs)
        self.steps.append((det.alarm_cusum.copy(), det.alarm_glr.copy(), det.alarm_doa.copy(),
                           det.doa_evidence.copy()))
        return state, det


def run_config(name: str, overrides: dict, runs: int, magnitude: float, seed: int = 7) -> dict:
    detection = dataclasses.replace(DetectionConfig(), **overrides)
    config = TeamConfig(detection=detection, consensus_tol_m=1e-9, stall_s=0.0)
    second = int(round(1.0 / config.dt))
    delays, first_by, evidence = [], {"cusum": 0, "glr": 0, "doa": 0, "none": 0}, []
    for b in range(runs):
        rng = np.random.default_rng([seed, b])
        x0 = scenarios.random_initial_positions(8, rng)
        drawn = scenarios.random_schedule(8, 0.25, "deception", rng, magnitude=(magnitude, magnitude))
        schedule = AttackSchedule(tuple(Deception(a.targets, a.start_s, magnitude=(magnitude, magnitude))
                                        for a in drawn.attacks))
        last = max(a.start_s for a in schedule.attacks)
        steps = int(round((last + 10.0) / config.dt))
        recorder = _Recorder()
        team_step_module.detect_kernel = recorder
        try:
            log = run_model_loop(config, x0, schedule, rng, steps)
        finally:
            team_step_module.detect_kernel = recorder.inner
        alarms = {name: np.stack([s[j] for s in recorder.steps]) for j, name in enumerate(("cusum", "glr", "doa"))}
        g = np.stack([s[3] for s in recorder.steps])
        for a in schedule.attacks:
            i, k0 = a.targets[0], window_step(a.start_s, config.dt)
            flagged = np.nonzero(log["flag"][k0:, i] == 1)[0]
            delays.append(float(flagged[0]) * config.dt if flagged.size else float("nan"))
            first = {d: np.nonzero(alarms[d][k0:, i])[0] for d in alarms}
            hits = {d: int(v[0]) for d, v in first.items() if v.size}
            first_by[min(hits, key=hits.get) if hits else "none"] += 1
            evidence.append(float(np.mean(g[k0:k0 + second, i])))
    finite = [d for d in delays if d == d]
    return {
        "config": name,
        "liars": len(delays),
        "detected": len(finite) / len(delays),
        "delay_median_s": statistics.median(finite) if finite else None,
        "delay_p90_s": float(np.percentile(finite, 90)) if finite else None,
        "first_detector": first_by,
        "doa_evidence_first_second_median": statistics.median(evidence),
        "doa_bias": detection.doa_bias,
    }


def _fmt(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--magnitude", type=float, default=0.2)
    args = ap.parse_args(argv)
    print("| DoA check | liars | detected | delay median / p90 (s) | first to cross: CUSUM / GLR / DoA / none "
          "| liars' DoA evidence g over their first second, median (bias) |")
    print("| --- | --- | --- | --- | --- | --- |")
    rows = []
    for name, overrides in CONFIGS.items():
        r = run_config(name, overrides, args.runs, args.magnitude)
        rows.append(r)
        f = r["first_detector"]
        print(f"| {name} | {r['liars']} | {r['detected']:.3f} | {_fmt(r['delay_median_s'])} / "
              f"{_fmt(r['delay_p90_s'])} | {f['cusum']} / {f['glr']} / {f['doa']} / {f['none']} "
              f"| {_fmt(r['doa_evidence_first_second_median'], 2)} ({r['doa_bias']}) |", flush=True)
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
