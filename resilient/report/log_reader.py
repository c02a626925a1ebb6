"""Reading an experiment's ``.npz`` log back: :class:`Log`, :func:`load_log`, :func:`find_logs`.

The schema, its validation and the writing are in :mod:`resilient.method.log_writer`
(they run on the testbed, inside the script); this side runs here only, on a log
from a dry run or one brought back from the testbed. Nothing is unpickled.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from resilient.method.log_writer import SCHEMA_NAME, LogFormatError, validate_arrays

__all__ = ["Log", "LOG_DESCRIPTION", "load_log", "is_log", "find_logs", "differing_entries"]


@dataclasses.dataclass(frozen=True)
class Log:
    """A loaded log.

    Attributes
    ----------
    path : pathlib.Path or None
        Where it was loaded from.
    arrays : dict of str to ndarray
        Every array of the file (JSON strings as 0-d str arrays).
    meta, config, schedule : dict
        The parsed JSON entries.
    """

    path: Path | None
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]
    config: dict[str, Any]
    schedule: dict[str, Any]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    @property
    def n_robots(self) -> int:
        """Number of robots N."""
        return int(self.meta["n_robots"])

    @property
    def n_steps(self) -> int:
        """Number of logged control steps K."""
        return int(self.arrays["t"].shape[0])

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return float(self.meta["dt"])

    @property
    def t(self) -> np.ndarray:
        """Times of the steps, shape ``(K,)`` (s)."""
        return self.arrays["t"]

    @property
    def attacked(self) -> np.ndarray:
        """Robots with at least one attack window, sorted 0-based ids, shape ``(M',)`` int."""
        w = self.arrays["attack_windows"]
        return np.unique(w[:, 0].astype(np.int64)) if w.size else np.zeros(0, dtype=np.int64)

    def windows_of(self, robot: int) -> np.ndarray:
        """Attack windows ``(kind, start_s, end_s)`` of one robot, shape ``(m, 3)``."""
        w = self.arrays["attack_windows"]
        return w[w[:, 0] == robot, 1:]

    def threshold(self, name: str) -> np.ndarray:
        """Threshold ``name`` ("cusum", "bernoulli", "doa"; "glr" when the log has it) broadcast to ``(K, N)``."""
        key = f"threshold_{name}"
        if key not in self.arrays:
            raise KeyError(f"name: this log has no {key!r} (logs before the bias GLR do not)")
        a = np.asarray(self.arrays[key], dtype=np.float64)
        return np.broadcast_to(a, (self.n_steps, self.n_robots))


#: What a log of this package is, for messages about files that are not one.
LOG_DESCRIPTION = (
    f"a resilient experiment log: the .npz archive (schema {SCHEMA_NAME!r}) an experiment script writes "
    "with Team.log() or resilient.method.log_writer.save_log"
)


def load_log(path: str | os.PathLike[str]) -> Log:
    """Load and validate a log written by :func:`save_log` (never unpickles anything).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    LogFormatError
        If the file cannot be read as a log (a folder, an empty, truncated or
        foreign file) or does not follow the schema; the message starts with
        the file's path and says what a log is.
    """
    path = Path(path)
    if path.is_dir():
        raise LogFormatError(f"{path}: is a folder; expected {LOG_DESCRIPTION}")
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file; expected {LOG_DESCRIPTION}") from None
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot be read ({exc.strerror}); expected {LOG_DESCRIPTION}") from None
    if size == 0:
        raise LogFormatError(f"{path}: is empty (0 bytes); expected {LOG_DESCRIPTION}")
    try:
        f = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile):
        # numpy's own words (its allow_pickle hint, "No data left") would mislead: say what we expected.
        raise LogFormatError(
            f"{path}: not an npz archive ({size} bytes: truncated, or another kind of file); expected {LOG_DESCRIPTION}"
        ) from None
    if not isinstance(f, np.lib.npyio.NpzFile):  # a bare .npy array
        raise LogFormatError(f"{path}: a single numpy array, not an npz archive; expected {LOG_DESCRIPTION}")
    try:
        with f:
            arrays = {k: f[k] for k in f.files}
    except ValueError as exc:
        if "allow_pickle" in str(exc):
            raise LogFormatError(
                f"{path}: holds pickled Python objects, which a log never does; expected {LOG_DESCRIPTION}"
            ) from None
        raise LogFormatError(f"{path}: a damaged npz archive ({exc}); expected {LOG_DESCRIPTION}") from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise LogFormatError(
            f"{path}: a damaged npz archive (truncated or corrupt: {exc}); expected {LOG_DESCRIPTION}"
        ) from None
    if "meta" not in arrays:
        keys = ", ".join(sorted(arrays)[:6]) or "none"
        raise LogFormatError(
            f"{path}: an npz archive of other data (keys: {keys}), not a log; expected {LOG_DESCRIPTION}"
        )
    try:
        meta = validate_arrays(arrays)
    except LogFormatError as exc:
        raise LogFormatError(f"{path}: {exc}") from None
    return Log(
        path=path,
        arrays=arrays,
        meta=meta,
        config=json.loads(str(arrays["config"][()])),
        schedule=json.loads(str(arrays["schedule"][()])),
    )


def is_log(path: str | os.PathLike[str]) -> bool:
    """Return True if ``path`` is an npz file whose ``meta`` names this schema (not fully validated)."""
    try:
        with np.load(path, allow_pickle=False) as f:
            if "meta" not in f.files:
                return False
            meta = json.loads(str(f["meta"][()]))
    except (OSError, ValueError, EOFError, AttributeError, zipfile.BadZipFile, zlib.error):  # unreadable: not a log
        return False
    return isinstance(meta, dict) and meta.get("schema") == SCHEMA_NAME


def find_logs(folder: str | os.PathLike[str]) -> list[Path]:
    """Return the logs of this schema directly inside ``folder``, sorted by name."""
    folder = Path(folder)
    return sorted(p for p in folder.glob("*.npz") if is_log(p))


def differing_entries(a: Log, b: Log) -> list[str]:
    """The entries in which two logs differ, byte for byte; ``meta`` compared without its creation time.

    Empty when the two runs logged the same thing (the same arrays, dtypes, shapes and bits, the same
    metadata), whenever they were made. An entry only one of them has counts as differing.
    """
    out = []
    for key in sorted(set(a.arrays) | set(b.arrays)):
        if key == "meta":
            continue
        x, y = a.arrays.get(key), b.arrays.get(key)
        if x is None or y is None or x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
            out.append(key)
    def timeless(meta: dict[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in meta.items() if k != "created_utc"}

    if timeless(a.meta) != timeless(b.meta):
        out.append("meta")
    return out
