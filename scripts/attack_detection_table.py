"""Detection of each attack in a sweep's runs: detected, wrong type, delay, false alarms, per attack and level.

Reads ``DIR/runs.csv`` of one or more sweeps and prints, for our defence
(``switching``) by default, one markdown row per (attack, strength): the
attacked robots flagged with any type (``n_detected / n_attacked``), the
share flagged with the wrong type first, the median and 90th percentile of
the detection delay over the detected robots, and false alarms per
robot-minute pooled over the rows (definitions: docs/method.md, "Reported
numbers").

    python scripts/attack_detection_table.py runs/strength-new [--defence switching]
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from resilient.sweep import grid
from resilient.sweep import table as sweep_table


def rows_by_level(directories: list[Path], defence: str) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for directory in directories:
        for row in sweep_table.read_runs(directory):
            cell, _ = grid.parse_key(str(row["key"]))
            if cell.defence == defence:
                out[(cell.attack, cell.strength)].append(row)
    return out


def level_row(attack: str, strength: str, rows: list[dict]) -> dict:
    attacked = sum(int(r["n_attacked"]) for r in rows)
    detected = sum(int(r["n_detected"]) for r in rows)
    wrong = sum(int(r["wrong_type"]) for r in rows)
    delays = [float(d) for r in rows for d in str(r["detection_delays_s"]).split() if d != "nan"]
    alarms = sum(float(r["false_alarms"]) for r in rows)
    exposure = sum(float(r["observed_robot_min"]) for r in rows)
    return {
        "attack": attack, "strength": strength, "runs": len(rows), "attacked": attacked,
        "detected": detected / attacked if attacked else math.nan,
        "wrong_type": wrong / attacked if attacked else math.nan,
        "delay_median_s": float(np.median(delays)) if delays else math.nan,
        "delay_p90_s": float(np.percentile(delays, 90)) if delays else math.nan,
        "false_alarms_per_robot_min": alarms / exposure if exposure else math.nan,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directories", type=Path, nargs="+")
    ap.add_argument("--defence", default="switching")
    args = ap.parse_args(argv)
    print("| attack | strength | runs | attacked robots | detected | wrong type | delay median / p90 (s) "
          "| false alarms / robot-min |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for (attack, strength), rows in rows_by_level(args.directories, args.defence).items():
        r = level_row(attack, strength, rows)
        print(f"| {attack} | {strength} | {r['runs']} | {r['attacked']} | {r['detected']:.4f} | {r['wrong_type']:.4f} "
              f"| {r['delay_median_s']:.2f} / {r['delay_p90_s']:.2f} | {r['false_alarms_per_robot_min']:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
