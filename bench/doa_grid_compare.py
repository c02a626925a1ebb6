"""Per-cell comparison of two sweeps on the same seeds, and the targets of issue 13.

    python bench/doa_grid_compare.py NEW/runs.csv [BASE/runs.csv ...]

Prints one markdown row per cell of NEW: ``before -> after`` where a BASE file
holds the same cell with the same seeds, and which targets NEW misses: false
alarms <= 0.067 per robot-minute, detected >= 99.9 %, wrong type <= 1 %,
median delay <= 0.5 s (deception) / 1 s (DoS, hybrid), consensus among
connected starts not below the lower end of BASE's 95 % Wilson interval.
"""

from __future__ import annotations

import csv
import math
import statistics
import sys
from collections import defaultdict

__all__ = ["cells", "wilson", "main"]


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson interval of k successes in n trials."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def cells(paths: list[str]) -> dict[tuple, dict]:
    """Per-cell statistics of the runs.csv files ``paths`` (pooled)."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for path in paths:
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                groups[(int(r["n"]), float(r["fraction"]), r["attack"])].append(r)
    out = {}
    for k, g in groups.items():
        att = sum(int(r["n_attacked"]) for r in g)
        det = sum(int(r["n_detected"]) for r in g)
        wt = sum(int(r["wrong_type"]) for r in g)
        fa = sum(float(r["false_alarms"]) for r in g)
        ex = sum(float(r["observed_robot_min"]) for r in g)
        dl = [float(x) for r in g for x in r["detection_delays_s"].split() if x != "nan"]
        con = [r for r in g if int(r["connected_at_start"])]
        kc = sum(int(r["consensus"]) for r in con)
        out[k] = {
            "runs": len(g), "cons": sum(int(r["consensus"]) for r in g) / len(g), "kc": kc, "ncon": len(con),
            "cc": kc / max(1, len(con)), "fa": fa / ex if ex else math.nan, "det": det / att if att else math.nan,
            "wt": wt / max(1, det), "delay": statistics.median(dl) if dl else math.nan,
            "seeds": {r["seed"] for r in g},
        }
    return out


def main(argv: list[str]) -> int:
    new = cells(argv[:1])
    base = cells(argv[1:]) if len(argv) > 1 else {}
    print(
        "| N | compromised | attack | runs | false alarms / robot-min | detected | wrong type | median delay (s) "
        "| consensus | consensus, connected starts | targets |"
    )
    print("| --- " * 11 + "|")
    miss = 0
    for k in sorted(new):
        x, y = new[k], base.get(k)
        if y and y["seeds"] != x["seeds"]:
            y = None  # not the same seeds: no before/after

        def f(key: str, fmt: str, x: dict = x, y: dict | None = y) -> str:
            return f"{fmt.format(y[key])} -> {fmt.format(x[key])}" if y else fmt.format(x[key])

        bad = []
        if not x["fa"] <= 0.067:
            bad.append("FA")
        if not x["det"] >= 0.999:
            bad.append("detected")
        if not x["wt"] <= 0.01:
            bad.append("wrong type")
        if not x["delay"] <= (0.5 if k[2] == "deception" else 1.0):
            bad.append("delay")
        if y and x["cc"] < wilson(y["kc"], y["ncon"])[0]:
            bad.append("consensus")
        miss += bool(bad)
        verdict = "all met" if not bad else "missed: " + ", ".join(bad)
        print(
            f"| {k[0]} | {k[1] * 100:.0f} % | {k[2]} | {x['runs']} | {f('fa', '{:.3f}')} | {f('det', '{:.4f}')} "
            f"| {f('wt', '{:.4f}')} | {f('delay', '{:.2f}')} | {f('cons', '{:.3f}')} | {f('cc', '{:.3f}')} "
            f"| {verdict} |"
        )
    print(f"\ncells: {len(new)}, missing a target: {miss}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
