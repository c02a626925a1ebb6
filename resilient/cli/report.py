"""``resilient report LOG_OR_DIR``: the paper's figures (PNG + PDF) and a summary from experiment logs."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report",
        help="draw the paper's figures from an experiment log (dry run or testbed)",
        description=(
            "For each resilient log (.npz) given or found in the folder: trajectories with attack onsets (a), "
            "detector statistics with thresholds and alarms (b), phi per robot with the 0.4 m line (c), "
            "protocol per robot (d), as PNG and PDF, and a JSON summary (consensus, detections, false alarms)."
        ),
    )
    p.add_argument("log", type=Path, metavar="LOG_OR_DIR")
    p.add_argument("-o", "--out", type=Path, default=None, metavar="DIR", help="figure folder (default: beside the log)")
    p.add_argument("--format", dest="formats", action="append", choices=("png", "pdf", "svg"), default=None,
                   help="figure format (repeatable; default png and pdf)")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``resilient report``."""
    from resilient.logs import LogFormatError
    from resilient.report import report

    try:
        results = report(args.log, args.out, formats=tuple(args.formats or ("png", "pdf")))
    except (FileNotFoundError, LogFormatError) as exc:
        print(f"resilient report: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps([{"log": str(p), "figures": [str(f) for f in figs], "summary": s} for p, figs, s in results], indent=2))
        return 0
    for p, figs, s in results:
        print(f"{p}: consensus={s['consensus']} ({s['consensus_criterion']}), time_to_consensus_s={s['time_to_consensus_s']}, "
              f"false_alarms={s['false_alarms']}")
        for robot, entries in s["detections"].items():
            for e in entries:
                print(f"  robot {robot}: {e['type']} from {e['onset_s']} s -> detected {e['detected_type']} after {e['delay_s']} s")
        for f in figs:
            print(f"  {f}")
    return 0
