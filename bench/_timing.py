"""Shared helpers of the benchmarks in ``bench/``: timing, tables, JSON output.

Benchmarks are scripts, not tests: each times our code and a reference on the
same inputs in the same run, prints a table of medians (with min/max) and
ratios, and with ``--json PATH`` writes the same rows as JSON.

Typical use::

    parser = benchmark_parser("What this benchmark measures.")
    args = parser.parse_args()
    t = time_per_call(fn, inputs)          # one call per input, in order
    rows.append({"N": n, "ours_ms": t.median_ms, ...})
    print_table(rows, [Column("N", "N", "d"), Column("ours_ms", "ours ms", ".3f")])
    if args.json:
        write_json(args.json, rows, meta=environment())
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Timing",
    "time_per_call",
    "time_repeated",
    "Column",
    "format_table",
    "print_table",
    "write_json",
    "environment",
    "benchmark_parser",
]


@dataclass(frozen=True)
class Timing:
    """Statistics of per-call times, in milliseconds.

    Wall time is what a user waits; process CPU time (all threads of this
    process) is what the call costs, and is far less disturbed by other
    processes competing for the cores (on a loaded machine a preempted call
    waits a scheduler slice of about 10 ms of wall time).

    Attributes
    ----------
    median_ms, min_ms, max_ms, mean_ms : float
        Wall time over ``n`` timed calls.
    n : int
        Number of timed calls.
    cpu_median_ms, cpu_min_ms, cpu_max_ms : float
        Process CPU time per call (NaN when not measured).
    """

    median_ms: float
    min_ms: float
    max_ms: float
    mean_ms: float
    n: int
    cpu_median_ms: float = math.nan
    cpu_min_ms: float = math.nan
    cpu_max_ms: float = math.nan

    @classmethod
    def from_seconds(cls, samples: Sequence[float], cpu_samples: Sequence[float] | None = None) -> Timing:
        """Build from per-call wall (and optionally CPU) durations in seconds (at least one)."""
        if len(samples) == 0:
            raise ValueError("samples: expected at least one duration, got none")
        ms = [1e3 * s for s in samples]
        cpu: tuple = (math.nan, math.nan, math.nan)
        if cpu_samples is not None and len(cpu_samples):
            c = [1e3 * s for s in cpu_samples]
            cpu = (statistics.median(c), min(c), max(c))
        return cls(statistics.median(ms), min(ms), max(ms), statistics.fmean(ms), len(ms), *cpu)

    def as_dict(self, prefix: str = "") -> dict[str, float]:
        """``{prefix + "median_ms": ..., ...}`` for table rows and JSON."""
        return {
            f"{prefix}median_ms": self.median_ms,
            f"{prefix}min_ms": self.min_ms,
            f"{prefix}max_ms": self.max_ms,
            f"{prefix}mean_ms": self.mean_ms,
            f"{prefix}cpu_median_ms": self.cpu_median_ms,
        }


def time_per_call(
    fn: Callable[..., Any],
    inputs: Iterable[tuple],
    *,
    warmup: int = 1,
    collect: list | None = None,
) -> Timing:
    """Time ``fn(*args)`` once per ``args`` in ``inputs``, in order.

    Parameters
    ----------
    fn : callable
        The function to time.
    inputs : iterable of tuple
        Positional arguments of each call (a sequence of states replayed in
        order, so warm starts behave as in a run).
    warmup : int
        Untimed calls on the first input before timing (caches, imports).
    collect : list, optional
        If given, each call's return value is appended to it (for checking
        answers without calling twice).

    Returns
    -------
    Timing
        Wall and process CPU time per call.
    """
    inputs = list(inputs)
    if not inputs:
        raise ValueError("inputs: expected at least one argument tuple, got none")
    for _ in range(max(0, warmup)):
        fn(*inputs[0])
    samples, cpu_samples = [], []
    clock, cpu_clock = time.perf_counter, time.process_time
    for args in inputs:
        c0 = cpu_clock()
        t0 = clock()
        out = fn(*args)
        t1 = clock()
        cpu_samples.append(cpu_clock() - c0)
        samples.append(t1 - t0)
        if collect is not None:
            collect.append(out)
    return Timing.from_seconds(samples, cpu_samples)


def time_repeated(fn: Callable[[], Any], *, repeat: int = 20, number: int = 1, warmup: int = 1) -> Timing:
    """Time ``fn()`` ``repeat`` times (each sample the mean of ``number`` calls)."""
    for _ in range(max(0, warmup)):
        fn()
    samples = []
    clock = time.perf_counter
    for _ in range(repeat):
        t0 = clock()
        for _ in range(number):
            fn()
        samples.append((clock() - t0) / number)
    return Timing.from_seconds(samples)


@dataclass(frozen=True)
class Column:
    """A table column: row key, header text and format spec (e.g. ``".3f"``, ``"d"``, ``".1e"``)."""

    key: str
    header: str
    fmt: str = ""


def _cell(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    try:
        return format(value, fmt)
    except (TypeError, ValueError):
        return str(value)


def format_table(rows: Sequence[dict], columns: Sequence[Column], *, markdown: bool = True) -> str:
    """Rows as an aligned (Markdown, by default) table."""
    cells = [[_cell(r.get(c.key), c.fmt) for c in columns] for r in rows]
    heads = [c.header for c in columns]
    widths = [max([len(h)] + [len(row[k]) for row in cells]) for k, h in enumerate(heads)]
    sep = " | " if markdown else "  "
    edge = ("| ", " |") if markdown else ("", "")

    def line(items: Sequence[str]) -> str:
        return edge[0] + sep.join(s.rjust(w) for s, w in zip(items, widths, strict=False)) + edge[1]

    out = [line(heads)]
    if markdown:
        out.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    out.extend(line(row) for row in cells)
    return "\n".join(out)


def print_table(rows: Sequence[dict], columns: Sequence[Column], *, title: str = "", file=None) -> None:
    """Print :func:`format_table` (with an optional title line) to ``file`` (stdout)."""
    file = sys.stdout if file is None else file
    if title:
        print(title, file=file)
    print(format_table(rows, columns), file=file, flush=True)


def environment() -> dict[str, Any]:
    """Machine and library versions to store next to the numbers."""
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
    }
    for mod in ("numpy", "scipy", "cvxpy", "osqp", "clarabel", "cvxopt", "quadprog"):
        try:
            m = __import__(mod)
            info[mod] = getattr(m, "__version__", "?")
        except ImportError:
            info[mod] = None
    return info


def write_json(path: str, rows: Sequence[dict], *, meta: dict | None = None) -> None:
    """Write ``rows`` as JSON to ``path`` (atomically): a list, or ``{"meta": ..., "rows": [...]}`` with ``meta``."""
    from resilient.method.config_io import atomic_write_text

    payload: Any = list(rows) if meta is None else {"meta": meta, "rows": list(rows)}
    atomic_write_text(path, json.dumps(payload, indent=2, allow_nan=False, default=float) + "\n")


def benchmark_parser(description: str) -> argparse.ArgumentParser:
    """An argument parser with the options every benchmark has: ``--json PATH`` and ``--quick``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--json", metavar="PATH", help="also write the rows as JSON to PATH")
    parser.add_argument("--quick", action="store_true", help="fewer samples (a smoke run, numbers are noisier)")
    return parser
