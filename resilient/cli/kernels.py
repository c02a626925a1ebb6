"""``resilient kernels``: the compiled DoA rows a dry run lends its teams, on this machine."""

from __future__ import annotations

import argparse
import json

from ._errors import FAILURE, CommandError, guarded

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``kernels`` subcommand."""
    p = subparsers.add_parser(
        "kernels",
        help="show, build or remove the compiled DoA rows of dry runs (the fast extra)",
        description=(
            "With numba installed, `resilient run` lends a script's teams the DoA rows compiled ahead of time "
            "(the same numbers as numpy's), built once per machine into the cache folder (RESILIENT_CACHE_DIR). "
            "Without options: where they are and whether they are built. Exit 0, or 1 if a build fails."
        ),
    )
    what = p.add_mutually_exclusive_group()
    what.add_argument("--build", action="store_true", help="build them now (again, after a failed build)")
    what.add_argument("--clear", action="store_true", help="remove this machine's build (rebuilt on the next run)")
    p.add_argument("--json", action="store_true", help="print the state as JSON")
    p.set_defaults(func=run)


@guarded("kernels")
def run(args: argparse.Namespace) -> int:
    """Execute ``resilient kernels``."""
    from resilient.simulation import doa_ahead

    if args.build:
        try:
            if doa_ahead.build() is None:
                raise CommandError("another process is building the compiled DoA rows; try again in a minute", FAILURE)
        except RuntimeError as exc:
            raise CommandError(str(exc), FAILURE) from exc
    elif args.clear:
        doa_ahead.clear()
    state = doa_ahead.status()
    if args.json:
        print(json.dumps(state, indent=2))
        return 0
    words = {
        "built": "built: dry runs lend them to their teams",
        "missing": "not built: the next dry run builds them (5-10 s), or `resilient kernels --build`",
        "failed": f"the last build failed ({state.get('reason')}): dry runs search on numpy; "
                  "`resilient kernels --build` tries again",
        "no-numba": "numba is not installed: dry runs search on numpy (pip install 'resilient-robotarium[fast]')",
        "no-cache": "no cache folder: dry runs search on numpy (set RESILIENT_CACHE_DIR)",
    }
    print(f"compiled DoA rows: {words[state['state']]}")
    if state.get("module"):
        print(f"  module: {state['module']}")
    return 0
