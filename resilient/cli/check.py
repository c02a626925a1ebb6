"""``resilient check SCRIPT``: the pre-flight for the Robotarium testbed."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ._errors import guarded, input_file, wall_clock_limit

__all__ = ["register", "run"]



def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``check`` subcommand."""
    p = subparsers.add_parser(
        "check",
        help="pre-flight check of a script for the testbed (static + dry run)",
        description=(
            "Static: imports the testbed lacks, V1 names, missing debug(), robot count outside 1-20. "
            "Dynamic (a dry run on our rps): collisions, boundary exits, actuator warnings, duration over 900 s, "
            "a loop that does not end, per-step compute time against the 0.5 s stop limit. "
            "Exit 0 when ready, 1 with each finding named and located, 2 for a bad command line."
        ),
    )
    p.add_argument("script", type=Path)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--static-only", action="store_true", help="skip the dry run")
    p.add_argument("--strict", action="store_true", help="treat warnings as errors (exit 1)")
    p.add_argument("--seed", type=int, default=None, help="seed passed to the script as RESILIENT_SEED")
    p.add_argument("--with", dest="travelling", action="append", default=[], metavar="MODULE",
                   help="a module uploaded with the script (repeatable; sibling files are found automatically)")
    p.add_argument(
        "--timeout", type=wall_clock_limit, default=600.0, metavar="S", help="wall-clock limit of the dry run (s)"
    )
    p.set_defaults(func=run)


@guarded("check")
def run(args: argparse.Namespace) -> int:
    """Execute ``resilient check``."""
    from resilient.check.preflight import check_script

    input_file(args.script, "a Python script to check")
    report = check_script(
        args.script, dynamic=not args.static_only, seed=args.seed, timeout_s=args.timeout, travelling=args.travelling
    )
    if args.json:
        print(json.dumps(report.to_dict(), indent=2, default=str))
    else:
        print(report.format_text())
    failed = not report.ready or (args.strict and any(f.severity == "warning" for f in report.findings))
    return 1 if failed else 0
