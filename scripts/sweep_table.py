"""The Monte Carlo table of docs/results.md from a sweep's ``summary.csv``: the three defences side by side.

One row per cell (N, compromised fraction, attack): the consensus rate of
each defence with its 95 % Wilson interval, ours in bold; ours over the runs
whose disk graph was connected at t = 0 (and the share of such runs); ours'
median detection delay and false alarms per robot-minute.

Usage::

    python scripts/sweep_table.py runs/full-grid [--out docs/results/sweep-1000-table.md]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

from resilient.method.constants import DEFENCES

__all__ = ["read_summary", "markdown_table", "main"]

HEADER = (
    "| N | compromised | attack | none | W-MSR | ours | ours, connected starts only (share connected) "
    "| ours: median detection delay (s) | ours: false alarms per robot-min |\n"
    "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
)


def read_summary(directory: str | Path) -> dict[tuple[int, float, str, str], dict[str, str]]:
    """Rows of ``DIR/summary.csv`` keyed by ``(n, fraction, attack, defence)``."""
    path = Path(directory) / "summary.csv"
    if not path.is_file():
        raise FileNotFoundError(f"directory: no summary.csv in {directory} (run or finish `resilient sweep` first)")
    with open(path, newline="", encoding="utf-8") as fh:
        return {(int(r["n"]), float(r["fraction"]), r["attack"], r["defence"]): r for r in csv.DictReader(fh)}


def _rate(row: dict[str, str] | None, bold: bool = False) -> str:
    if row is None:
        return "-"
    text = f"{float(row['consensus_rate']):.2f} [{float(row['ci_low']):.2f}, {float(row['ci_high']):.2f}]"
    return f"**{text}**" if bold else text


def _number(text: str, fmt: str) -> str:
    value = float(text)
    return "-" if math.isnan(value) else format(value, fmt)


def markdown_table(summary: dict[tuple[int, float, str, str], dict[str, str]]) -> str:
    """The table (markdown), cells in the order N, fraction, attack."""
    cells = sorted({key[:3] for key in summary})
    lines = [HEADER]
    for n, fraction, attack in cells:
        ours = summary.get((n, fraction, attack, "switching"))
        rates = [_rate(summary.get((n, fraction, attack, d)), bold=d == "switching") for d in DEFENCES]
        if ours is None:
            extra = ["-", "-", "-"]
        else:
            extra = [
                f"{_number(ours['consensus_rate_connected'], '.2f')} "
                f"({_number(ours['connected_at_start_rate'], '.2f')})",
                _number(ours["detection_delay_median_s"], ".2f"),
                _number(ours["false_alarms_per_robot_min"], ".2f"),
            ]
        lines.append(f"| {n} | {round(100 * fraction)} % | {attack} | " + " | ".join(rates + extra) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("directory", type=Path, help="a sweep's output folder (holding summary.csv)")
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this file")
    args = parser.parse_args(argv)
    table = markdown_table(read_summary(args.directory))
    sys.stdout.write(table)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
