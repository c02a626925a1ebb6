"""``resilient bundle SCRIPT -o DIR``: one self-contained main file for the testbed."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._errors import FAILURE, USAGE, CommandError, guarded, input_file, output_folder

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``bundle`` subcommand."""
    p = subparsers.add_parser(
        "bundle",
        help="write one self-contained main file (script + the resilient/filterpy code it imports)",
        description=(
            "Write DIR/<script name>: the script unchanged, preceded by the source text of the resilient modules "
            "and companion modules it imports and the parts of filterpy they use, served by a small importer. "
            "It runs with only the testbed's packages and its own rps."
        ),
    )
    p.add_argument("script", type=Path)
    p.add_argument("-o", "--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--name", default=None, help="file name of the bundle (default: the script's)")
    p.add_argument("--check", action="store_true", help="run the static part of `resilient check` on the bundle")
    p.set_defaults(func=run)


@guarded("bundle")
def run(args: argparse.Namespace) -> int:
    """Execute ``resilient bundle``."""
    from resilient.bundle import BundleError, bundle_script

    input_file(args.script, "a Python script to bundle")
    if args.name is not None and (not args.name or Path(args.name).name != args.name):
        raise CommandError(f"--name {args.name!r}: expected a plain file name (no folder), e.g. main.py", USAGE)
    output_folder(args.out, "--out")
    try:
        result = bundle_script(args.script, args.out, name=args.name)
    except BundleError as exc:
        raise CommandError(str(exc), FAILURE) from None
    except SyntaxError as exc:
        raise CommandError(f"{args.script}: line {exc.lineno}: {exc.msg}; expected a Python script", FAILURE) from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise CommandError(f"{args.script}: {exc}; expected a Python script (UTF-8 text)", FAILURE) from None
    print(f"wrote {result.path} ({result.size_bytes / 1024:.0f} KiB, {len(result.modules)} embedded modules)")
    for m in result.modules:
        print(f"  {m.name}")
    for s in result.skipped:
        print(f"  not embedded: {s}")
    if args.check:
        from resilient.check.preflight import check_script

        report = check_script(result.path, dynamic=False)
        print(report.format_text())
        return 0 if report.ready else 1
    return 0
