"""``resilient run SCRIPT``: dry-run a Robotarium script on our rps; write summary.json and figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    p = subparsers.add_parser(
        "run",
        help="dry-run a Robotarium script on our rps (headless, faster than real time)",
        description=(
            "Run SCRIPT as `python SCRIPT` would (its folder first on sys.path), with --out DIR as the working "
            "directory, headless and without real-time pacing unless asked. Writes DIR/summary.json (validation, "
            "and consensus/detections when the script saved a resilient log), DIR/stdout.txt and the figures."
        ),
    )
    p.add_argument("script", type=Path, help="the script to run")
    p.add_argument("--out", type=Path, default=None, help="working/output directory (default runs/<stem>-<timestamp>)")
    p.add_argument("--seed", type=int, default=None, help="seed passed to the script as RESILIENT_SEED")
    p.add_argument("--realtime", action="store_true", help="pace steps to TIME_STEP of wall time")
    p.add_argument("--show", action="store_true", help="show the figure window")
    p.add_argument("--video", type=Path, default=None, help="record a video to FILE")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="wall-clock limit of the run (s)")
    p.add_argument("--no-figures", action="store_true", help="do not draw the report figures")
    p.add_argument("--quiet", action="store_true", help="do not echo the script's output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``resilient run``; exit 0 when the script ran and rps found no errors, 1 otherwise, 2 for bad usage."""
    from resilient import runner

    if not args.script.is_file():
        print(f"resilient run: no such script {args.script}", file=sys.stderr)
        return 2
    opts = runner.RunOptions(
        seed=args.seed,
        realtime=args.realtime,
        show=args.show,
        video=str(args.video) if args.video else None,
        timeout_s=args.timeout,
        echo=not args.quiet,
        figures=not args.no_figures,
    )
    out = args.out if args.out is not None else runner.default_out_dir(args.script)
    result = runner.run_script(args.script, out, opts)
    summary = runner.summarize(result, figures=opts.figures)
    path = runner.write_summary(summary, result.out_dir)
    print(_one_line(summary, path))
    # Exit 0 when the script ran through and rps found no collision or boundary error
    # (a script without a Robotarium has no verdict: only its exit status counts).
    ok = result.returncode == 0 and summary.get("verdict") != "errors"
    return 0 if ok else 1


def _one_line(s: dict, path: Path) -> str:
    parts = [f"verdict={s.get('verdict')}", f"steps={s.get('steps')}", f"sim={s.get('sim_time_s')} s", f"wall={s.get('wall_time_s')} s"]
    if s.get("log"):
        parts.append(f"consensus={s.get('consensus')} ({s.get('consensus_criterion')})")
        if s.get("time_to_consensus_s") is not None:
            parts.append(f"t_consensus={s['time_to_consensus_s']} s")
    if s.get("exception"):
        parts.append(f"exception={s['exception']}")
    text = f"resilient run: {', '.join(parts)}\n  summary: {path}"
    if s.get("video"):
        text += f"\n  video: {s['video']}"
    pngs = [f for f in s.get("figures") or [] if f.endswith(".png")]
    if pngs:
        text += "\n  figures: " + ", ".join(str(Path(s["out_dir"]) / f) for f in pngs)
    return text
