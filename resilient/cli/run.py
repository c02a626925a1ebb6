"""``resilient run SCRIPT``: dry-run a Robotarium script on our rps; write summary.json and figures."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from resilient.run.words import run_in_words, script_traceback

from ._errors import (
    INTERRUPTED,
    TERMINATED,
    USAGE,
    CommandError,
    Terminated,
    guarded,
    input_file,
    output_folder,
    say,
    wall_clock_limit,
)

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    p = subparsers.add_parser(
        "run",
        help="dry-run a Robotarium script on our rps (headless, faster than real time)",
        description=(
            "Run SCRIPT as `python SCRIPT` would (its folder first on sys.path), with --out DIR as the working "
            "directory, headless and without real-time pacing unless asked. Writes DIR/summary.json (validation, "
            "and consensus/detections when the script saved a resilient log), DIR/stdout.txt and the figures. "
            "Exit 0 when the script ran through and rps found no error, 1 otherwise, 2 for a bad command line."
        ),
    )
    p.add_argument("script", type=Path, help="the script to run")
    p.add_argument("--out", type=Path, default=None, help="working/output directory (default runs/<stem>-<timestamp>)")
    p.add_argument("--seed", type=int, default=None, help="seed passed to the script as RESILIENT_SEED")
    p.add_argument("--realtime", action="store_true", help="pace steps to TIME_STEP of wall time")
    p.add_argument("--show", action="store_true", help="show the figure window")
    p.add_argument("--video", type=Path, default=None, metavar="FILE",
                   help="record rps's video of the run to FILE (.mp4 or .gif; relative to this folder); without "
                        "--video, the RPS_VIDEO environment variable (as `python SCRIPT` honours it); --video wins "
                        "when both are given")
    p.add_argument(
        "--timeout", type=wall_clock_limit, default=None, metavar="S", help="wall-clock limit of the run (s)"
    )
    p.add_argument("--no-figures", action="store_true", help="do not draw the report figures")
    p.add_argument("--quiet", action="store_true", help="do not echo the script's output")
    p.set_defaults(func=run)


@guarded("run")
def run(args: argparse.Namespace) -> int:
    """Execute ``resilient run``; exit 0 when the script ran and rps found no errors, 1 otherwise, 2 for bad usage."""
    from resilient.run import dry_run as runner

    input_file(args.script, "a Python script to dry-run")
    video = _requested_video(args.video)
    opts = runner.RunOptions(
        seed=args.seed,
        realtime=args.realtime,
        show=args.show,
        video=None if video is None else str(video),
        timeout_s=args.timeout,
        echo=not args.quiet,
        figures=not args.no_figures,
    )
    out = output_folder(args.out if args.out is not None else runner.default_out_dir(args.script), "--out")
    try:
        result = runner.run_script(args.script, out, opts)
    except KeyboardInterrupt as exc:
        how, status = ("terminated (SIGTERM)", TERMINATED) if isinstance(exc, Terminated) else ("interrupted (Ctrl-C)",
                                                                                                 INTERRUPTED)
        return say("run", f"{how}: {args.script} was stopped; its output so far is in {out / runner.STDOUT_FILE}",
                   status)
    summary = runner.summarize(result, figures=opts.figures)
    path = runner.write_summary(summary, result.out_dir)
    ok = result.returncode == 0 and summary.get("verdict") != "errors"
    # The outcome on stdout when all went well; when not, on stderr as the last line before the script's traceback.
    if ok:
        print(f"resilient run: {run_in_words(summary)}")
        print(_files(summary, path))
    else:
        print(_files(summary, path))
        sys.stdout.flush()
        print(f"resilient run: failed: {run_in_words(summary)}", file=sys.stderr)
    if summary.get("exception") and not summary.get("step_limit_hit"):
        tb = script_traceback((result.out_dir / runner.STDOUT_FILE).read_text(encoding="utf-8", errors="replace"))
        if tb:
            print(tb, file=sys.stderr)
    # Exit 0 when the script ran through and rps found no collision or boundary error
    # (a script without a Robotarium has no verdict: only its exit status counts).
    return 0 if ok else 1


#: The rps variable that asks for a video (``rps`` reads it in ``python SCRIPT`` too).
_VIDEO_ENV = "RPS_VIDEO"
_VIDEO_SUFFIXES = (".mp4", ".gif")


def _requested_video(option: Path | None) -> Path | None:
    """The video to record: ``--video``, else the caller's ``RPS_VIDEO``, else None; checked, naming its source.

    Either is relative to the caller's working directory (the runner resolves it before the
    script starts in its output folder).
    """
    if option is not None:
        path, name, source = option, "--video", f"--video {option}"
    else:
        value = os.environ.get(_VIDEO_ENV, "").strip()
        if not value:
            return None
        path, name, source = Path(value), _VIDEO_ENV, f"{_VIDEO_ENV}={value}"
    if path.is_dir():
        raise CommandError(f"{source}: is a folder; expected a video file to write (.mp4, .gif)", USAGE)
    if path.suffix.lower() not in _VIDEO_SUFFIXES:
        got = repr(path.suffix) if path.suffix else "no suffix"
        raise CommandError(f"{source}: expected a video file name ending in .mp4 or .gif, got {got}", USAGE)
    output_folder(path.parent, name)
    return path


def _files(s: dict, path: Path) -> str:
    text = f"  summary: {path}"
    if s.get("video"):
        text += f"\n  video: {s['video']}"
    pngs = [f for f in s.get("figures") or [] if f.endswith(".png")]
    if pngs:
        text += "\n  figures: " + ", ".join(str(Path(s["out_dir"]) / f) for f in pngs)
    return text
