"""Entry point of the ``resilient`` command.

Each subcommand lives in its own module of this package, which defines
``register(subparsers)``: it adds its parser and sets ``func`` to a callable
``func(args) -> int`` (the exit code). Modules are imported only when the
command line is built, so ``import resilient`` stays light.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

__all__ = ["main", "build_parser", "SUBCOMMAND_MODULES"]

#: Subcommand modules, in the order ``resilient --help`` lists them.
SUBCOMMAND_MODULES = ("run", "check", "bundle", "report", "sweep", "kernels")


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every available subcommand registered."""
    from resilient import __version__

    from ._errors import OneLineParser

    parser: argparse.ArgumentParser = OneLineParser(
        prog="resilient",
        description=(
            "Attack-resilient multi-robot consensus on the Robotarium: dry-run, check, bundle, report, sweep, kernels."
        ),
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    # Subparsers are made of the parent's class: their errors are one line too.
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        module = importlib.import_module(f"resilient.cli.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:  # Ctrl-C outside a subcommand's own handling (e.g. while importing)
        print(f"resilient {args.command}: error: interrupted (Ctrl-C)", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``resilient run ... | head``): the work is done and its
        # files are written; drop the rest of the output quietly, as a killed pipe would.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + 13  # the shell's status for SIGPIPE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
