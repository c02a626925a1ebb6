"""Reading ``runs.csv`` and summarising it per cell (``summary.csv``, Wilson intervals).

Part of :mod:`resilient.sweep`.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .grid import RUN_COLUMNS, SUMMARY_COLUMNS, SweepConfig, cells, parse_key
from .io import read_table, rewrite_table

__all__ = ["read_runs", "summarise", "write_summary", "strength_table"]

# --------------------------------------------------------------------------- reading and summarising


def read_runs(out: str | Path) -> list[dict[str, str]]:
    """Return the rows of ``DIR/runs.csv`` (strings), ignoring an unfinished last line."""
    return read_table(Path(out) / "runs.csv", RUN_COLUMNS)


def _float(text: str) -> float:
    return float(text) if text not in ("", "nan") else math.nan


def _median(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


def summarise(rows: Sequence[Mapping[str, Any]], config: SweepConfig, team: Any = None) -> list[dict[str, Any]]:
    """One summary row per cell of ``config`` that has runs in ``rows``.

    The cell (and its ``strength`` level) is read from each row's run key.
    ``consensus_radius_m`` is the distance the cell's consensus was judged by:
    ``team.consensus_distance_m(n, criterion)`` of the sweep's team
    configuration where it has one, else the criterion's own (0.4 m
    pairwise, the reachable radius of :mod:`resilient.method.consensus_radius`
    centroid).

    Columns (:data:`SUMMARY_COLUMNS`): ``consensus_rate`` with its 95 %
    Wilson interval (``resilient.method.metrics.wilson_interval``); the median time
    to consensus over the runs that reached it; the median detection delay
    over every detected compromised robot of the cell; false alarms per
    robot-minute pooled over the cell (total alarms / total robot-minutes);
    the fraction of runs whose disk graph was connected at t = 0, and the
    consensus rate among those runs (a disconnected start cannot reach
    consensus with a 0.8 m range under any defence).
    """
    from resilient.method.consensus_radius import consensus_radius
    from resilient.method.metrics import wilson_interval

    distance = getattr(team, "consensus_distance_m", consensus_radius)
    by_cell: dict[tuple, list[Mapping[str, Any]]] = {}
    for row in rows:
        cell, _ = parse_key(str(row["key"]))
        by_cell.setdefault((cell.n, float(cell.fraction), cell.attack, cell.strength, cell.defence), []).append(row)
    out = []
    for cell in cells(config):
        group = by_cell.get((cell.n, float(cell.fraction), cell.attack, cell.strength, cell.defence))
        if not group:
            continue
        k = sum(int(r["consensus"]) for r in group)
        n = len(group)
        low, high = wilson_interval(k, n, confidence=0.95)
        ttc = [_float(str(r["time_to_consensus_s"])) for r in group if int(r["consensus"])]
        delays = [_float(d) for r in group for d in str(r["detection_delays_s"]).split()]
        alarms = sum(_float(str(r["false_alarms"])) for r in group)
        exposure = sum(_float(str(r["observed_robot_min"])) for r in group)
        connected = [r for r in group if int(r["connected_at_start"])]
        out.append(
            {
                "n": cell.n,
                "fraction": float(cell.fraction),
                "attack": cell.attack,
                "strength": cell.strength,
                "defence": cell.defence,
                "criterion": config.criterion,
                "consensus_radius_m": distance(cell.n, config.criterion),
                "runs": n,
                "consensus_rate": k / n,
                "ci_low": float(low),
                "ci_high": float(high),
                "time_to_consensus_median_s": _median(ttc),
                "detection_delay_median_s": _median(delays),
                "false_alarms_per_robot_min": alarms / exposure if exposure > 0 else math.nan,
                "connected_at_start_rate": len(connected) / n,
                "consensus_rate_connected": (
                    sum(int(r["consensus"]) for r in connected) / len(connected) if connected else math.nan
                ),
            }
        )
    return out


def write_summary(summary: Sequence[Mapping[str, Any]], path: str | Path) -> None:
    """Write summary rows as CSV (:data:`SUMMARY_COLUMNS`), atomically."""
    rewrite_table(path, SUMMARY_COLUMNS, summary)


def strength_table(
    summary: Sequence[Mapping[str, Any]], defences: Sequence[str] = ("none", "wmsr", "switching")
) -> str:
    """Markdown table of consensus rates by cell and strength level, the defences side by side.

    One line per (N, fraction, attack, strength) in the order of ``summary``:
    each defence's rate with its 95 % Wilson interval; the defences' rates
    over the runs whose disk graph was connected at t = 0, with the share of
    such runs; the last defence's median time to consensus (s).
    """
    names = {"none": "none", "wmsr": "W-MSR", "switching": "ours"}
    label = [names.get(d, d) for d in defences]
    head = ["N", "compromised", "attack", "strength", *label]
    head += [f"connected starts: {' / '.join(label)} (share)", f"{label[-1]}: median time to consensus (s)"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    by_key: dict[tuple, dict[str, Mapping[str, Any]]] = {}
    for r in summary:
        key = (int(r["n"]), float(r["fraction"]), str(r["attack"]), str(r.get("strength", "default")))
        by_key.setdefault(key, {})[str(r["defence"])] = r
    for (n, fraction, attack, strength), rows in by_key.items():
        rates, connected = [], []
        for d in defences:
            cell = rows.get(d)
            if cell is None:
                rates.append("-")
                connected.append("-")
                continue
            rates.append(
                f"{float(cell['consensus_rate']):.2f} [{float(cell['ci_low']):.2f}, {float(cell['ci_high']):.2f}]"
            )
            connected.append(_fixed(cell["consensus_rate_connected"], ".2f"))
        last = rows.get(defences[-1])
        share = "-" if last is None else _fixed(last["connected_at_start_rate"], ".2f")
        t = "-" if last is None else _fixed(last["time_to_consensus_median_s"], ".1f")
        extra = [f"{' / '.join(connected)} ({share})", t]
        lines.append(f"| {n} | {round(100 * fraction)} % | {attack} | {strength} | " + " | ".join(rates + extra) + " |")
    return "\n".join(lines) + "\n"


def _fixed(value: Any, fmt: str) -> str:
    number = _float(str(value))
    return "-" if math.isnan(number) else format(number, fmt)
