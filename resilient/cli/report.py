"""``resilient report LOG_OR_DIR``: the paper's figures (PNG + PDF) and a summary from experiment logs."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from ._errors import FAILURE, USAGE, CommandError, guarded, output_folder

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report",
        help="draw the paper's figures from an experiment log (dry run or testbed)",
        description=(
            "For each resilient log (.npz) given or found in the folder: trajectories with attack onsets (a), "
            "the alarms and detector statistics against their thresholds per robot over time (b), "
            "phi per robot with the 0.4 m line (c), protocol per robot (d), as PNG and PDF, and a summary "
            "(consensus, detections, false alarms). Exit 1 when a file is not a log, 2 for a bad command line."
        ),
    )
    p.add_argument("log", type=Path, metavar="LOG_OR_DIR")
    p.add_argument("-o", "--out", type=Path, default=None, metavar="DIR",
                   help="figure folder (default: beside the log)")
    p.add_argument("--format", dest="formats", action="append", choices=("png", "pdf", "svg"), default=None,
                   help="figure format (repeatable; default png and pdf)")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON")
    p.set_defaults(func=run)


@guarded("report")
def run(args: argparse.Namespace) -> int:
    """Execute ``resilient report``."""
    from resilient.method.log_writer import LogFormatError
    from resilient.report.figures import report
    from resilient.report.log_reader import LOG_DESCRIPTION, find_logs

    src: Path = args.log
    if not src.exists():
        raise CommandError(f"{src}: no such file or folder; expected {LOG_DESCRIPTION}, or a folder of them", USAGE)
    if src.is_dir() and not find_logs(src):
        raise CommandError(f"{src}: no resilient log in this folder; expected {LOG_DESCRIPTION}", FAILURE)
    out = args.out
    if out is not None:
        output_folder(out, "--out")
    else:
        folder = src if src.is_dir() else src.parent
        if not os.access(folder, os.W_OK | os.X_OK):
            raise CommandError(f"{folder}: the log's folder is not writable; expected -o DIR for the figures", USAGE)
    try:
        results = report(src, out, formats=tuple(args.formats or ("png", "pdf")))
    except LogFormatError as exc:
        raise CommandError(str(exc), FAILURE) from None
    if args.json:
        docs = [{"log": str(p), "figures": [str(f) for f in figs], "summary": s} for p, figs, s in results]
        print(json.dumps(docs, indent=2))
        return 0
    for p, figs, s in results:
        print(f"{p}: {_in_words(s)}")
        for robot, entries in s["detections"].items():
            for e in entries:
                if e["detected_type"] is None:
                    found = "never flagged"
                elif e["correct"]:
                    found = f"flagged {e['type']} after {e['delay_s']} s"
                elif e["delay_s"] is not None:
                    found = f"first flagged {e['detected_type']}, then {e['type']} after {e['delay_s']} s"
                else:
                    found = f"flagged {e['detected_type']} only, never {e['type']}"
                print(f"  robot {robot}: {e['type']} attack from {e['onset_s']} s, {found}")
        for f in figs:
            print(f"  {f}")
    return 0


def _in_words(s: dict) -> str:
    crit = s.get("consensus_criterion")
    if s.get("consensus"):
        ttc = s.get("time_to_consensus_s")
        at = f" at {ttc} s" if ttc is not None else ""
        text = f"consensus reached{at} ({crit} criterion)"
    else:
        text = f"no consensus ({crit} criterion)"
    n = s.get("false_alarms")
    return text + f", {n} false alarm{'s' if n != 1 else ''}"
