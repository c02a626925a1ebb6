"""Crash-safe files of a sweep directory: the run table, the lock, the config check.

Part of :mod:`resilient.sweep`. One process (the sweep's driver)
writes ``runs.csv``; workers only compute. The guarantees:

* The header is created atomically (temporary file + rename), so
  ``runs.csv`` either does not exist or starts with the full header.
* A batch of finished runs is appended with ``O_APPEND`` writes followed by
  ``fsync`` before the driver counts those runs as done. Rows are only ever
  appended as whole lines, so the only damage a kill (or power loss) can do
  is an unterminated last line; :func:`repair_tail` detects and drops it,
  and readers ignore it.
* An advisory lock (``DIR/.lock``, ``fcntl.flock``) refuses a second sweep
  writing into the same directory; the kernel releases it when the holder
  dies, so a killed sweep never leaves a stale lock behind.
* At the end of a sweep the table is rewritten in canonical order with an
  atomic replace, so the final file does not depend on the order in which
  batches finished (worker count, engine, interruptions).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from resilient.method.config_io import atomic_write_text

try:  # POSIX only; elsewhere the lock degrades to "no lock" (documented in docs/sweep.md)
    import fcntl
except ImportError:  # pragma: no cover - not reached on Linux/macOS
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "DirectoryLock",
    "SweepLockedError",
    "create_table",
    "append_rows",
    "repair_tail",
    "read_table",
    "rewrite_table",
    "format_value",
    "first_difference",
]


class SweepLockedError(RuntimeError):
    """Raised when another live process is writing into the same sweep directory."""


class DirectoryLock:
    """Exclusive advisory lock on ``DIR/.lock`` held for the life of a sweep.

    Parameters
    ----------
    directory : path
        The sweep directory (created if missing).
    """

    def __init__(self, directory: str | os.PathLike[str]):
        self.path = Path(directory) / ".lock"
        self._fd: int | None = None

    def __enter__(self) -> DirectoryLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise SweepLockedError(
                    f"out: {self.path.parent} is in use by another running sweep (lock {self.path}); "
                    "wait for it to finish or choose another directory"
                ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._fd is not None:
            if fcntl is not None:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def format_value(value: Any) -> str:
    """Return the CSV text of one cell: shortest round-trip floats, 1/0 for bools, ``nan`` for missing."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return "1" if value else "0"
    if isinstance(value, float) or type(value).__name__.startswith("float"):
        value = float(value)
        if value != value:
            return "nan"
        return repr(value)
    if hasattr(value, "item"):  # numpy integer scalars
        return str(value.item())
    return str(value)


def _rows_text(columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        writer.writerow([format_value(row[c]) for c in columns])
    return buf.getvalue()


def create_table(path: str | os.PathLike[str], columns: Sequence[str]) -> None:
    """Create ``path`` holding only the header line, atomically."""
    atomic_write_text(path, ",".join(columns) + "\n")


def append_rows(path: str | os.PathLike[str], columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """Append whole rows to ``path`` and ``fsync`` before returning.

    The text of the batch is built first and handed to the kernel in as few
    ``write`` calls as it accepts (normally one), so a kill leaves at most one
    unterminated line at the end, which :func:`repair_tail` drops.
    """
    if not rows:
        return
    data = _rows_text(columns, rows).encode("utf-8")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    try:
        view = memoryview(data)
        while view:
            written = os.write(fd, view)
            view = view[written:]
        os.fsync(fd)
    finally:
        os.close(fd)


def repair_tail(path: str | os.PathLike[str]) -> int:
    """Drop an unterminated last line of ``path`` (left by a kill mid-write).

    Returns
    -------
    int
        Number of bytes dropped (0 when the file ends with a newline).
    """
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        if size == 0:
            return 0
        # Read backwards in chunks to find the last newline without loading the whole file.
        pos, chunk = size, 65536
        while pos > 0:
            start = max(0, pos - chunk)
            fh.seek(start)
            block = fh.read(pos - start)
            if start + len(block) == size and block.endswith(b"\n"):
                return 0
            nl = block.rfind(b"\n")
            if nl >= 0:
                keep = start + nl + 1
                fh.truncate(keep)
                fh.flush()
                os.fsync(fh.fileno())
                return size - keep
            pos = start
        fh.truncate(0)
        return size


def read_table(path: str | os.PathLike[str], columns: Sequence[str] | None = None) -> list[dict[str, str]]:
    """Read a CSV table written here as a list of dicts of strings.

    An unterminated last line (a write cut by a kill) is ignored. With
    ``columns`` the header must match exactly and every row must have one
    field per column; anything else raises :class:`ValueError` naming the line.
    """
    with open(path, "rb") as fh:
        data = fh.read()
    end = data.rfind(b"\n")
    text = data[: end + 1].decode("utf-8") if end >= 0 else ""
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        if columns is not None:
            raise ValueError(f"{path}: expected a header line {','.join(columns)}, got an empty file")
        return []
    header = lines[0]
    if columns is not None and header != list(columns):
        raise ValueError(
            f"{path}: expected the columns {','.join(columns)}, got {','.join(header)} "
            "(written by another version? start a new --out directory)"
        )
    out = []
    for lineno, fields in enumerate(lines[1:], start=2):
        if len(fields) != len(header):
            raise ValueError(f"{path}: line {lineno}: expected {len(header)} fields, got {len(fields)}")
        out.append(dict(zip(header, fields, strict=False)))
    return out


def rewrite_table(path: str | os.PathLike[str], columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Replace ``path`` by the header and ``rows``, atomically."""
    atomic_write_text(path, ",".join(columns) + "\n" + _rows_text(columns, rows))


def first_difference(saved: Any, given: Any, prefix: str = "") -> str | None:
    """Return the dotted key of the first difference between two JSON-like values, or None."""
    if isinstance(saved, dict) and isinstance(given, dict):
        for key in list(saved) + [k for k in given if k not in saved]:
            name = f"{prefix}.{key}" if prefix else str(key)
            if key not in saved or key not in given:
                return name
            diff = first_difference(saved[key], given[key], name)
            if diff is not None:
                return diff
        return None
    if isinstance(saved, (list, tuple)) and isinstance(given, (list, tuple)):
        if len(saved) != len(given):
            return prefix or "<root>"
        for i, (a, b) in enumerate(zip(saved, given, strict=False)):
            diff = first_difference(a, b, f"{prefix}[{i}]")
            if diff is not None:
                return diff
        return None
    return None if saved == given else (prefix or "<root>")
