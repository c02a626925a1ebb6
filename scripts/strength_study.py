"""The strength study's files from one or more sweep directories: merged summary, table and figures.

The study (docs/sweep.md, "Where each defence matters") is run as sweeps
that differ only in their team sizes (so each can finish on its own); this
merges their ``summary`` rows, writes the markdown table
(:func:`resilient.sweep.table.strength_table`) and draws consensus rate
against strength (:func:`resilient.sweep.plot.plot_consensus_vs_strength`).

Usage::

    python scripts/strength_study.py runs/strength-small runs/strength-large --out runs/strength-merged

Writes ``OUT/summary.csv``, ``OUT/table.md`` and
``OUT/consensus_vs_strength_f<fraction>.png|pdf``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from resilient import sweep
from resilient.sweep import driver, grid
from resilient.sweep import table as sweep_table
from resilient.sweep.plot import plot_consensus_vs_strength

__all__ = ["merge", "main"]


def merge(directories: list[Path]) -> tuple[Any, list[dict[str, Any]]]:
    """The grid of all ``directories`` (their sizes joined) and their summary rows in canonical order.

    Raises
    ------
    ValueError
        If the sweeps differ in anything but their team sizes.
    """
    configs, summary = [], []
    for directory in directories:
        config, _ = driver.load_config(directory)
        configs.append(config)
        summary += sweep_table.summarise(sweep_table.read_runs(directory), config)
    sizes = tuple(sorted({n for c in configs for n in c.sizes}))
    base = dataclasses.replace(configs[0], sizes=sizes)
    for directory, config in zip(directories, configs, strict=True):
        if dataclasses.replace(config, sizes=sizes) != base:
            raise ValueError(f"directories: {directory} differs from {directories[0]} in more than its sizes")
    order = {(c.n, c.fraction, c.attack, c.strength, c.defence): i for i, c in enumerate(grid.cells(base))}
    summary.sort(key=lambda r: order[(r["n"], r["fraction"], r["attack"], r["strength"], r["defence"])])
    return base, summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("directories", type=Path, nargs="+", help="sweep folders of the study")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    args = parser.parse_args(argv)
    config, summary = merge(args.directories)
    args.out.mkdir(parents=True, exist_ok=True)
    sweep_table.write_summary(summary, args.out / "summary.csv")
    table = sweep.table.strength_table(summary, config.defences)
    (args.out / "table.md").write_text(table, encoding="utf-8")
    sys.stdout.write(table)
    for path in plot_consensus_vs_strength(summary, config, args.out):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
