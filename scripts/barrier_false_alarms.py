"""Which detector raises the false alarms of a ``--barrier`` sweep, on whom, and where (issue 20, a finding).

The ``--barrier`` grid of 2026-12-21 (docs/results.md, "Behind the barrier
certificate") has 0.081-0.090 false alarms per robot-minute in its 75 %
deception cells at N = 12, 16 and 24. This reruns every run of the chosen
cells that had a false alarm (from the sweep's ``runs.csv``), alone (a run's
numbers do not depend on its batch), with traces and with the team step's
detector call wrapped, and classifies each false raising (a flag raised on a
robot with no attack window open, :class:`resilient.method.metrics.DetectionTally`):

* the flag's type, and which statistic crossed its threshold at that step
  (residual CUSUM, bias GLR, DoA CUSUM; Bernoulli CUSUM for a DoS flag);
* the robot: honest for the whole run, or compromised with its window not
  open (before its onset);
* the distance to its nearest robot then (m: the certificate's 0.18 m is
  where it pushes), and the time since the run's first attack onset.

    python scripts/barrier_false_alarms.py runs/barrier-grid-100 --cells 12:0.75:deception,16:0.75:deception

Prints a table per cell and writes ``--json`` if asked.
"""

from __future__ import annotations

import argparse
import collections
import csv
import json
from pathlib import Path

import numpy as np

import resilient.method.team_step as team_step_module
from resilient.method.config_io import from_dict
from resilient.method.constants import FLAG_DECEPTION, FLAG_DOS
from resilient.method.metrics import open_kinds
from resilient.method.team_step import TeamConfig
from resilient.sweep import batch
from resilient.sweep.driver import load_config
from resilient.sweep.grid import Cell, Task, run_seed


class _Recorder:
    """The team step's detector call, wrapped: each step's alarms by statistic, ``(N,)`` bool each."""

    def __init__(self) -> None:
        self.inner = team_step_module.detect_kernel
        self.steps: list[dict[str, np.ndarray]] = []

    def __call__(self, *args, **kwargs):
        state, det = self.inner(*args, **kwargs)
        self.steps.append({name: np.array(getattr(det, name)[0]) for name in
                           ("alarm_cusum", "alarm_glr", "alarm_doa", "alarm_dos")})
        return state, det


def classify(directory: Path, n: int, fraction: float, attack: str) -> list[dict]:
    """Every false raising of our defence's runs with a false alarm in the cell ``(n, fraction, attack)``."""
    config, team_doc = load_config(directory)
    base = from_dict(TeamConfig, team_doc)
    cell = Cell(n, fraction, attack, "switching")
    with open(directory / "runs.csv", newline="") as fh:
        runs = [int(r["run"]) for r in csv.DictReader(fh)
                if int(r["n"]) == n and float(r["fraction"]) == fraction and r["attack"] == attack
                and r["defence"] == "switching" and float(r["false_alarms"]) > 0]
    out = []
    for run in runs:
        seed = run_seed(config.seed, n, fraction, attack, run, cell.strength)
        task = Task(config, base, cell, (run,), (seed,))
        recorder = _Recorder()
        team_step_module.detect_kernel = recorder
        try:
            result = batch.simulate_batch(task, record_traces=True)
        finally:
            team_step_module.detect_kernel = recorder.inner
        _, schedule, _ = batch.run_scenario(task, seed)
        plan = schedule.compile(n, base.dt)
        steps = int(result.end_step[0])
        flag = result.traces["flag"][0, :steps]
        x = result.traces["x"][0, :steps]
        kinds = open_kinds(plan, steps)
        compromised = np.asarray(plan.attacked).reshape(n)
        onset = int(np.asarray(plan.onset_step).min()) if compromised.any() else None
        for k in range(1, steps):
            raised = (flag[k] > 0) & (flag[k - 1] <= 0) & (kinds[k] == 0)
            for i in np.flatnonzero(raised):
                d = np.linalg.norm(x[k] - x[k, i], axis=-1)
                d[i] = np.inf
                alarms = recorder.steps[k] if k < len(recorder.steps) else {}
                fired = [name[6:] for name, a in alarms.items() if a[i]]
                out.append({
                    "run": run, "step": k, "robot": int(i),
                    "type": {FLAG_DECEPTION: "deception", FLAG_DOS: "dos"}.get(int(flag[k, i]), str(flag[k, i])),
                    "fired": fired,
                    "compromised": bool(compromised[i]),
                    "nearest_m": float(d.min()),
                    "since_first_onset_s": None if onset is None else round((k - int(onset)) * base.dt, 3),
                })
    return out


def summarize(rows: list[dict]) -> dict:
    """Counts of the false raisings by type, statistic, robot status and nearest distance."""
    near = np.array([r["nearest_m"] for r in rows]) if rows else np.zeros(0)
    since = [r["since_first_onset_s"] for r in rows if r["since_first_onset_s"] is not None]
    return {
        "raisings": len(rows),
        "runs": len({r["run"] for r in rows}),
        "by_type": dict(collections.Counter(r["type"] for r in rows)),
        "by_statistic": dict(collections.Counter("+".join(r["fired"]) or "none this step" for r in rows)),
        "compromised_before_onset": sum(r["compromised"] for r in rows),
        "honest": sum(not r["compromised"] for r in rows),
        "nearest_m_quartiles": [round(float(q), 3) for q in np.quantile(near, [0.25, 0.5, 0.75])] if rows else [],
        "nearest_within_0.25_m": int(np.sum(near < 0.25)),
        "since_first_onset_s_median": float(np.median(since)) if since else None,
        "before_first_onset": sum(s < 0 for s in since),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("directory", type=Path, help="a --barrier sweep's folder (config.json, runs.csv)")
    parser.add_argument("--cells", default="12:0.75:deception,16:0.75:deception,24:0.75:deception",
                        help="N:fraction:attack,... (default: the three cells above the target)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    report = {}
    for spec in args.cells.split(","):
        n, fraction, attack = spec.split(":")
        rows = classify(args.directory, int(n), float(fraction), attack)
        report[spec] = {"summary": summarize(rows), "raisings": rows}
        print(spec, json.dumps(report[spec]["summary"]))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
