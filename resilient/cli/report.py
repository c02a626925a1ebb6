"""``resilient report LOG_OR_DIR``: the paper's figures (PNG + PDF) and a summary from experiment logs."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from ._errors import FAILURE, USAGE, CommandError, guarded, int_at_least, output_folder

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
            "(consensus, detections, false alarms). With --video FILE, also a video of the run drawn from the "
            "log: time, arena, each robot's position and estimate, the attacks open on it (ring: red deception, "
            "blue DoS), its own flag (pennant) and its protocol (marker shape), with a legend. "
            "Exit 1 when a file is not a log, 2 for a bad command line."
        ),
    )
    p.add_argument("log", type=Path, metavar="LOG_OR_DIR")
    p.add_argument("-o", "--out", type=Path, default=None, metavar="DIR",
                   help="figure folder (default: beside the log)")
    p.add_argument("--format", dest="formats", action="append", choices=("png", "pdf", "svg"), default=None,
                   help="figure format (repeatable; default png and pdf)")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON")
    p.add_argument("--video", type=Path, default=None, metavar="FILE",
                   help="also draw a video of the run from the log (one log): .gif, or .mp4 when ffmpeg is "
                        "available; the suffix chooses the writer")
    # The defaults are resilient.report.video's (not imported here: building the parser stays numpy-free);
    # tests/cli/test_video.py checks that this help says the same.
    p.add_argument("--fps", type=_fps, default=None, metavar="F",
                   help="with --video: frames per second, in (0, 50] (default 10)")
    p.add_argument("--stride", type=int_at_least(1, "steps per frame"), default=None, metavar="K",
                   help="with --video: control steps of the log per frame (default 6: 6 x 0.033 s of the run per "
                        "frame, about twice real time at 10 fps, so a 60 s log makes a 30 s video; logs over 2 "
                        "minutes get the stride that keeps them within 600 frames)")
    p.add_argument("--no-estimates", action="store_true", help="with --video: do not draw the Kalman estimates")
    p.set_defaults(func=run)


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected frames per second as a number, got {text!r}") from None
    if not 0.0 < value <= 50.0:
        raise argparse.ArgumentTypeError(f"expected frames per second in (0, 50], got {text}")
    return value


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
    _check_video_options(args, src)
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
    video = _write_video(args, results[0][0]) if args.video is not None else None
    if args.json:
        docs = [{"log": str(p), "figures": [str(f) for f in figs], "summary": s} for p, figs, s in results]
        if video is not None:
            docs[0]["video"] = str(video.path)
        print(json.dumps(docs, indent=2))
        return 0
    for p, figs, s in results:
        print(f"{p}: {_in_words(s)}")
        for robot, entries in s["detections"].items():
            for e in entries:
                print(f"  robot {robot}: {e['type']} attack from {e['onset_s']} s, {_found(e)}")
        for f in figs:
            print(f"  {f}")
    if video is not None:
        print(f"  video: {video.path} ({video.frames} frames, {video.duration_s:.1f} s at {video.fps:g} fps, "
              f"{video.size_px[0]} x {video.size_px[1]} px)")
    return 0


def _check_video_options(args: argparse.Namespace, src: Path) -> None:
    """Refuse a --video the command cannot write, or video options without it, before any drawing."""
    from resilient.report.log_reader import find_logs
    from resilient.report.video import check_video_path

    if args.video is None:
        given = [o for o, v in (("--fps", args.fps), ("--stride", args.stride)) if v is not None]
        given += ["--no-estimates"] if args.no_estimates else []
        if given:
            raise CommandError(f"{given[0]}: only means something with --video FILE", USAGE)
        return
    if args.video.is_dir():
        raise CommandError(f"--video {args.video}: is a folder; expected a video file to write (.gif, .mp4)", USAGE)
    try:
        check_video_path(args.video)
    except ValueError as exc:
        reason = str(exc).removeprefix("path: ").removeprefix(f"{args.video}: ")
        raise CommandError(f"--video {args.video}: {reason}", USAGE) from None
    logs = find_logs(src) if src.is_dir() else [src]
    if len(logs) > 1:
        raise CommandError(f"--video {args.video}: {src} holds {len(logs)} logs and a video shows one run; "
                           "expected one log (LOG instead of the folder)", USAGE)
    output_folder(args.video.parent, "--video")


def _write_video(args: argparse.Namespace, log_path: Path) -> Any:
    from resilient.report.log_reader import load_log
    from resilient.report.video import write_video

    options: dict[str, Any] = {"estimates": not args.no_estimates}
    if args.fps is not None:
        options["fps"] = args.fps
    if args.stride is not None:
        options["stride"] = args.stride
    return write_video(load_log(log_path), args.video, **options)


def _found(e: dict) -> str:
    """What the detectors made of one attack window, in words."""
    if e["detected_type"] is None:
        return "never flagged"
    if e["correct"]:
        return f"flagged {e['type']} after {e['delay_s']} s"
    if e["delay_s"] is not None:
        return f"first flagged {e['detected_type']}, then {e['type']} after {e['delay_s']} s"
    return f"flagged {e['detected_type']} only, never {e['type']}"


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
