"""Per-cell comparison of two sweeps on the same seeds, and the targets of issue 13.

    python bench/doa_grid_compare.py NEW/runs.csv [BASE/runs.csv ...] [--published SUMMARY.csv]

Prints one markdown row per cell of NEW: ``before -> after`` where a BASE file
holds the same cell with the same seeds, and which targets NEW misses: false
alarms <= 0.067 per robot-minute, detected >= 99.9 %, wrong type <= 1 %,
median delay <= 0.5 s (deception) / 1 s (DoS, hybrid), consensus among
connected starts not below the lower end of BASE's 95 % Wilson interval.
With ``--published`` (a sweep's summary.csv, e.g. docs/results/sweep-1000-summary.csv,
same root seed and runs), the consensus target is also checked against that
summary's ``switching`` rows and their rate among connected starts is shown.
"""

from __future__ import annotations

import argparse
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


def published(path: str, defence: str = "switching") -> dict[tuple, tuple[int, int, float]]:
    """``(n, fraction, attack) -> (consensus among connected starts k, connected starts n, rate)`` of a summary.csv."""
    out = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["defence"] != defence:
                continue
            ncon = round(float(r["connected_at_start_rate"]) * int(r["runs"]))
            rate = float(r["consensus_rate_connected"])
            out[(int(r["n"]), float(r["fraction"]), r["attack"])] = (round(rate * ncon), ncon, rate)
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("new", help="runs.csv of the sweep to judge")
    ap.add_argument("base", nargs="*", help="runs.csv files of the same cells and seeds (before -> after)")
    ap.add_argument("--published", help="summary.csv of a published sweep (consensus among connected starts)")
    args = ap.parse_args(argv)
    new = cells([args.new])
    base = cells(args.base) if args.base else {}
    pub = published(args.published) if args.published else {}
    extra = " consensus, connected starts (published) |" if pub else ""
    print(
        "| N | compromised | attack | runs | false alarms / robot-min | detected | wrong type | median delay (s) "
        "| consensus | consensus, connected starts |" + extra + " targets |"
    )
    print("| --- " * (12 if pub else 11) + "|")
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
        p = pub.get(k)
        if (y and x["cc"] < wilson(y["kc"], y["ncon"])[0]) or (p and x["cc"] < wilson(p[0], p[1])[0]):
            bad.append("consensus")
        miss += bool(bad)
        verdict = "all met" if not bad else "missed: " + ", ".join(bad)
        print(
            f"| {k[0]} | {k[1] * 100:.0f} % | {k[2]} | {x['runs']} | {f('fa', '{:.3f}')} | {f('det', '{:.4f}')} "
            f"| {f('wt', '{:.4f}')} | {f('delay', '{:.2f}')} | {f('cons', '{:.3f}')} | {f('cc', '{:.3f}')} "
            + (f"| {p[2]:.3f} " if p else ("| - " if pub else ""))
            + f"| {verdict} |"
        )
    print(f"\ncells: {len(new)}, missing a target: {miss}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
