"""The steady-state filter's Riccati equation, solved by scipy once per machine and remembered.

A script's team solves the discrete algebraic Riccati equation of its model
(:meth:`resilient.method.model.LTIModel.steady_state`) with
``scipy.linalg.solve_discrete_are``; importing ``scipy.linalg`` costs
0.2-0.3 s, a tenth of a warm 60 s dry run, for a solve of about a
millisecond. :class:`DareMemo` is the same solver with a memory: it returns
the solution scipy gave for the same arguments on this machine before, read
from the host's cache folder (:func:`resilient.simulation.host_cache.cache_dir`),
and on a miss solves with scipy and stores the answer. ``resilient run`` lends
it to a script's teams (:func:`lend_to_teams`,
:mod:`resilient.method.host_kernels`); the testbed always solves with scipy.

The numbers are scipy's, bit for bit: an entry holds what scipy returned, and
its key hashes everything that answer depends on: the arguments (bytes, shape,
dtype and memory layout), the scipy and numpy versions, the machine's numeric
class (which BLAS kernels and SIMD paths run: ``rps._numerics``), the Python
ABI and the platform.

The cache's rules (as for the other caches of the folder):

* ``dare-<key>.npz`` files, written to a temporary file in the same folder and
  renamed; read with ``allow_pickle=False``;
* an entry that cannot be read, holds another key, or holds anything but a
  finite float64 ``(n, n)`` solution is removed and solved again, with no
  traceback (logged, INFO);
* a missing or read-only folder means solving with scipy, never an error;
* at most :data:`MAX_ENTRIES` entries stay (the least recently used go first;
  an entry is about 0.5 KB).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import logging
import os
import platform
import sys
from pathlib import Path
from typing import IO, Any

import numpy as np

from resilient.method import host_kernels
from resilient.method.config_io import atomic_write

from . import host_cache

__all__ = ["SCHEMA", "MAX_ENTRIES", "DareMemo", "memo_key", "entry_path", "lend_to_teams"]

#: Format marker of the entries (in their key); an entry of another one is never trusted.
SCHEMA = "resilient-dare-memo/1"
#: Entries kept in the folder; the least recently used beyond them are removed on a write.
MAX_ENTRIES = 64
_PREFIX, _SUFFIX = "dare-", ".npz"
_STALE_TMP_S = 3600.0  # s: a temporary file this old is a dead writer's
_log = logging.getLogger(__name__)


@functools.cache  # a process's versions do not change
def _environment() -> dict[str, Any] | None:
    """What a solution depends on besides its arguments; None when scipy is not installed."""
    from rps._environment import installed_version
    from rps._numerics import numeric_class

    scipy_version = installed_version("scipy")
    if scipy_version is None:
        return None
    return {
        "schema": SCHEMA,
        "scipy": scipy_version,
        "numpy": np.__version__,
        "numeric_class": numeric_class(),
        "python": sys.implementation.cache_tag,
        "machine": platform.machine(),
        "platform": sys.platform,
    }


def _layout(a: np.ndarray) -> str:
    return "C" if a.flags.c_contiguous else "F" if a.flags.f_contiguous else "S"


def memo_key(a: Any, b: Any, q: Any, r: Any) -> str | None:
    """SHA-256 (hex) of the arguments of ``solve_discrete_are(a, b, q, r)`` and what else the answer depends on.

    None without scipy (nothing to key on: the solve fails in any case).
    """
    env = _environment()
    if env is None:
        return None
    h = hashlib.sha256(json.dumps(env, sort_keys=True).encode())
    for name, value in zip("abqr", (a, b, q, r), strict=True):
        arr = np.asarray(value)
        h.update(f"|{name}:{arr.dtype.str}:{arr.shape}:{_layout(arr)}|".encode())
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def entry_path(folder: Path, key: str) -> Path:
    """Where the entry of ``key`` lives in ``folder``."""
    return Path(folder) / f"{_PREFIX}{key[:40]}{_SUFFIX}"


class DareMemo:
    """``scipy.linalg.solve_discrete_are`` with its answers remembered in ``folder``.

    A :data:`~resilient.method.host_kernels.DareSolver`.

    Parameters
    ----------
    folder : path-like
        The cache folder (created on the first write).

    Attributes
    ----------
    restored, solved : int
        Calls answered from the folder, and by scipy (misses and calls that
        could not be keyed).
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.restored = 0
        self.solved = 0

    def __call__(self, a: Any, b: Any, q: Any, r: Any) -> np.ndarray:
        """The solution ``x`` ``(n, n)`` of the DARE of ``(a, b, q, r)``, as scipy gives it."""
        key = memo_key(a, b, q, r)
        n = np.shape(a)[0] if np.ndim(a) == 2 else None
        if key is not None and n is not None:
            x = self._read(key, n)
            if x is not None:
                self.restored += 1
                return x
        from scipy.linalg import solve_discrete_are

        x = solve_discrete_are(a, b, q, r)  # the arguments as given: scipy's answer may depend on their layout
        self.solved += 1
        if key is not None and n is not None:
            self._write(key, np.asarray(x))
        return x

    def _read(self, key: str, n: int) -> np.ndarray | None:
        path = entry_path(self.folder, key)
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["key"][()]) != key:
                    raise ValueError("stored under another key")
                x = z["x"]
            if x.dtype != np.float64 or x.shape != (n, n) or not np.isfinite(x).all():
                raise ValueError(f"not a finite float64 ({n}, {n}) solution: {x.dtype} {x.shape}")
        except FileNotFoundError:
            return None
        except Exception as exc:  # noqa: BLE001 - whatever is wrong with the file, it is not trusted
            _log.info("DARE memo: ignoring %s (%s: %s); solved again", path, type(exc).__name__, exc)
            with contextlib.suppress(OSError):
                os.unlink(path)
            return None
        with contextlib.suppress(OSError):
            os.utime(path)  # recently used: evicted last
        return x

    def _write(self, key: str, x: np.ndarray) -> None:
        def write(fh: IO[Any]) -> None:
            np.savez(fh, key=np.array(key), x=x)

        try:
            atomic_write(entry_path(self.folder, key), write, binary=True)
        except OSError as exc:
            _log.debug("DARE memo: cannot write in %s (%s)", self.folder, exc)
            return
        evict(self.folder)


def evict(folder: Path, most: int | None = None) -> None:
    """Keep the ``most`` (default :data:`MAX_ENTRIES`) most recently used entries of ``folder``; clear dead writes.

    Only this cache's files are touched (``dare-*.npz``, and the temporary
    files of a writer that died over an hour ago), so the folder is shared.
    """
    from rps._environment import cache_entries

    most = MAX_ENTRIES if most is None else most
    for _, path, _ in sorted(cache_entries(folder, _PREFIX, _SUFFIX, stale_s=_STALE_TMP_S), reverse=True)[most:]:
        with contextlib.suppress(OSError):
            os.unlink(path)


def lend_to_teams() -> DareMemo | None:
    """Lend a :class:`DareMemo` of the host's cache folder to the steady-state filters computed from now on.

    What ``resilient run`` does before it starts a script. Returns the memo
    (its ``restored`` / ``solved`` counts say what happened), or None where
    there is no cache folder (scipy solves, as always).
    """
    folder = host_cache.cache_dir()
    if folder is None:
        return None
    memo = DareMemo(folder)
    host_kernels.install_dare_solver(memo)
    return memo
