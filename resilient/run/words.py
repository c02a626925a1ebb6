"""A dry run's summary (``summary.json``, :func:`resilient.run.dry_run.summarize`) told in words.

``None`` never reaches the reader: a script without a Robotarium, one that
never stepped, one that crashed before ``debug()`` or was stopped each get a
sentence that says so.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["run_in_words", "outcome_in_words", "startup_in_words", "script_traceback"]


def _num(value: Any, digits: int = 1) -> str:
    return f"{float(value):.{digits}f}"


def _after(s: Mapping[str, Any]) -> str:
    steps = s.get("steps")
    if not isinstance(steps, int) or steps == 0:
        return "before its first step"
    return f"after {_steps(s)}"


def _steps(s: Mapping[str, Any]) -> str:
    steps = s.get("steps")
    if not isinstance(steps, int):
        return "no step"
    sim = s.get("sim_time_s")
    text = "1 step" if steps == 1 else f"{steps} steps"
    if isinstance(sim, (int, float)):
        text += f" ({_num(sim)} s simulated)"
    return text


def outcome_in_words(s: Mapping[str, Any]) -> str:
    """How the script ended and what rps saw, in one sentence (no ``None``), e.g. for ``resilient check``."""
    name = Path(str(s.get("script") or "the script")).name
    robotarium = s.get("n_robots") is not None or s.get("verdict") is not None
    steps = s.get("steps")
    stepped = isinstance(steps, int) and steps > 0
    if s.get("timed_out"):
        end = f"{name} was stopped at the wall-clock timeout {_after(s)}"
    elif s.get("step_limit_hit"):
        end = f"{name} was stopped at the simulated-time limit {_after(s)}"
    elif s.get("exception"):
        where = f" at line {s['exception_line']}" if s.get("exception_line") else ""
        end = f"{name} raised {s['exception']}{where} {_after(s)}"
    elif s.get("returncode") not in (0, None):
        end = f"{name} exited with status {s['returncode']} {_after(s)}"
    elif not robotarium:
        end = f"{name} ran to its end without creating a Robotarium: nothing was simulated or validated"
    elif not stepped:
        end = f"{name} created a Robotarium but never called step(): nothing was simulated"
    else:
        end = f"{name} ran {_steps(s)}"
    if robotarium and stepped:
        verdict = s.get("verdict")
        if verdict is None:
            end += "; rps gave no verdict"
        else:
            end += f"; rps verdict: {verdict}"
            errors = {k: v for k, v in (s.get("errors") or {}).items() if v}
            if errors:
                end += " (" + ", ".join(f"{k.replace('_', ' ')}: {v}" for k, v in errors.items()) + ")"
        if s.get("debug_called") is False:
            end += "; debug() was never called (the testbed needs it at the end)"
    return end


def startup_in_words(s: Mapping[str, Any]) -> str:
    """How the first Robotarium started: its start-up drive computed, restored from rps's cache, or skipped; or ''."""
    startup = s.get("startup")
    if not isinstance(startup, Mapping) or startup.get("source") not in ("computed", "restored", "skipped"):
        return ""
    if startup["source"] == "skipped":
        return "no start-up drive (skip_initialization)"
    steps, wall = startup.get("steps"), startup.get("wall_time_s")
    how = "computed" if startup["source"] == "computed" else "restored from the start-up cache"
    details = [f"{steps} steps"] if isinstance(steps, int) else []
    if isinstance(wall, (int, float)):
        details.append(f"{_num(wall)} s")
    return f"start-up drive {how}" + (f" ({', '.join(details)})" if details else "")


def run_in_words(s: Mapping[str, Any]) -> str:
    """The one-line summary of ``resilient run``: outcome, wall time, start-up and, with a log, consensus."""
    text = outcome_in_words(s)
    wall = s.get("wall_time_s")
    if isinstance(wall, (int, float)):
        text += f"; {_num(wall)} s wall"
    startup = startup_in_words(s)
    if startup:
        text += f"; {startup}"
    if s.get("log"):
        if s.get("log_error"):
            text += f"; its log {s['log']} is unreadable ({s['log_error']})"
        elif s.get("consensus") is not None:
            crit = s.get("consensus_criterion")
            if s.get("consensus"):
                ttc = s.get("time_to_consensus_s")
                at = f" at {_num(ttc)} s" if isinstance(ttc, (int, float)) else ""
                text += f"; consensus reached{at} ({crit} criterion)"
            else:
                text += f"; no consensus ({crit} criterion)"
    return text


def script_traceback(stdout_text: str) -> str:
    """The last Python traceback in a script's output (from its ``Traceback`` line to the exception line), or ''."""
    lines = stdout_text.splitlines()
    starts = [i for i, line in enumerate(lines) if line.startswith("Traceback (most recent call last):")]
    if not starts:
        return ""
    block = lines[starts[-1]:]
    # The block ends at the first unindented line after the header: the exception itself.
    for j in range(1, len(block)):
        if block[j] and not block[j].startswith((" ", "\t")):
            block = block[: j + 1]
            break
    return "\n".join(_without_launcher_frames(block))


def _without_launcher_frames(block: list[str]) -> list[str]:
    """Drop the frames of our launcher (``resilient/run/dry_run.py``, runpy): the traceback is the script's own."""
    out = block[:1]
    skipping = False
    for line in block[1:]:
        if line.startswith("  File "):
            skipping = any(m in line for m in _LAUNCHER_FRAMES)
        elif not line.startswith("    "):
            skipping = False  # the exception line
        if not skipping:
            out.append(line)
    return out


_LAUNCHER_FRAMES = (os.sep.join(("resilient", "run", "dry_run.py")), "<frozen runpy>", f"{os.sep}runpy.py")
