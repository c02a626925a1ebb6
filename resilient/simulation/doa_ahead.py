"""The compiled DoA rows built ahead of time, so that a dry run gets them without loading numba.

:mod:`resilient.simulation.doa_numba`'s rows, compiled once per machine by
numba's ahead-of-time compiler (``numba.pycc``) into an extension module in
the per-user cache folder, then imported like any extension: about 10 ms,
where numba's just-in-time load costs about a second a process (its import
and its typing registries), which is what the rows save in a 60 s dry run
(docs/speed.md). ``resilient run`` lends them to a script's teams
(:func:`resilient.simulation.kernels.lend_to_teams`); the testbed never sees
them.

The same numbers as numpy's search: the module is the same code through the
same compiler (no fast-math, no contraction into fused multiply-adds), for the
architecture's baseline CPU, so it runs on any machine of the architecture;
tests compare it with numpy bit for bit, and :func:`load` runs a self-check
against numpy before it returns the rows, so a build that differed on some
machine would never be used.

The cache (:func:`resilient.simulation.host_cache.cache_dir`):

* ``doa-rows-<key>.so`` (the platform's extension suffix) and its record
  ``doa-rows-<key>.json``; the key hashes the kernel's source, the export
  signature, the numba, llvmlite and numpy versions, the Python ABI and the
  platform, so an edit or an upgrade builds anew;
* the record holds the module's SHA-256: a truncated, corrupt, foreign or
  half-written module is never imported (it is removed and rebuilt); writers
  build in a temporary folder and rename, the module before its record;
* a build that failed leaves a record saying so, and ``auto`` does not retry
  it on every run (:func:`build` does, when called);
* a missing or read-only folder means no module (numpy), never an error;
* at most :data:`MAX_BUILDS` builds stay (other versions met by the same
  user: about 0.8 MB each); a build removes the oldest beyond them.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import logging
import os
import platform
import shutil
import sys
import sysconfig
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .host_cache import ENV_CACHE_DIR, cache_dir

__all__ = [
    "SCHEMA", "MAX_BUILDS", "build_key", "module_path", "status", "load", "build",
    "clear", "evict",
]

#: Format marker of the records; a record with another one is never trusted.
SCHEMA = "resilient-doa-rows-ahead/1"
#: The extension's module name (its ``PyInit_`` symbol); the file name carries the key.
_MODULE = "resilient_doa_rows_ahead"
_A2 = "f8[:, ::1]"
#: The export: ``doa_numba.doa_rows_compiled`` on C-contiguous arrays (what ``kernels`` passes).
_SIGNATURE = (
    f"Tuple((f8[::1], f8[:, ::1]))({_A2}, {_A2}, {_A2}, {_A2}, b1[:, ::1], b1, {_A2}, b1, {_A2}, f8, f8, b1, "
    f"f8[::1], {_A2}, f8, f8, f8, f8, i8, f8)"
)
_LOCK_STALE_S = 600.0  # s: a build lock this old is a dead builder's
#: Builds kept in the cache folder (one per numba / numpy / source version met); the oldest go first.
MAX_BUILDS = 8
_log = logging.getLogger(__name__)


@functools.cache  # a process's versions and sources do not change
def build_key() -> str | None:
    """SHA-256 (hex) of everything the module's code depends on; None without numba (nothing to build with)."""
    from rps._environment import installed_version

    tools = {name: installed_version(name) for name in ("numba", "llvmlite")}
    if None in tools.values():
        return None
    source = Path(__file__).with_name("doa_numba.py").read_bytes()
    parts = {
        "schema": SCHEMA,
        "source": hashlib.sha256(source).hexdigest(),
        "signature": _SIGNATURE,
        "numpy": np.__version__,
        "python": sys.implementation.cache_tag,
        "suffix": sysconfig.get_config_var("EXT_SUFFIX"),
        "machine": platform.machine(),
        "platform": sys.platform,
        **tools,
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def module_path(folder: Path, key: str) -> Path:
    """Where the module of ``key`` lives in ``folder`` (its record: the same name, ``.json``)."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or importlib.machinery.EXTENSION_SUFFIXES[0]
    return Path(folder) / f"doa-rows-{key[:32]}{suffix}"


def _record_path(folder: Path, key: str) -> Path:
    return Path(folder) / f"doa-rows-{key[:32]}.json"


def _read_record(folder: Path, key: str) -> dict[str, Any] | None:
    try:
        record = json.loads(_record_path(folder, key).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("schema") != SCHEMA or record.get("key") != key:
        return None
    return record


def status(folder: Path | None = None) -> dict[str, Any]:
    """What the cache holds for this machine: a dict with ``state``, ``folder``, ``module`` (path).

    ``state``: ``built``, ``missing``, ``failed`` (with ``reason``), ``no-numba``
    (nothing to build with) or ``no-cache`` (no folder).
    """
    folder = cache_dir() if folder is None else Path(folder)
    key = build_key()
    if key is None:
        return {"state": "no-numba", "folder": None if folder is None else str(folder), "module": None}
    if folder is None:
        return {"state": "no-cache", "folder": None, "module": None}
    path = module_path(folder, key)
    record = _read_record(folder, key)
    out: dict[str, Any] = {"folder": str(folder), "module": str(path)}
    if record is None:
        return {"state": "missing", **out}
    if "failed" in record:
        return {"state": "failed", "reason": str(record["failed"]), **out}
    return {"state": "built" if path.is_file() else "missing", **out}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _drop(folder: Path, key: str) -> None:
    for p in (_record_path(folder, key), module_path(folder, key)):
        with contextlib.suppress(OSError):
            p.unlink()


def load(folder: Path | None = None) -> Callable[..., Any] | None:
    """The built rows function of this machine if there is a sound one, else None (nothing raises).

    Sound: a record of this schema and key, a module with the recorded SHA-256
    that imports, and the same numbers as numpy's search on the self-check's
    rows. A damaged module, or one that does not import, is removed (the next
    dry run builds it again); one that fails the self-check is recorded as a
    failed build (used by no dry run; an explicit :func:`build` tries again).
    """
    folder = cache_dir() if folder is None else Path(folder)
    key = build_key()
    if folder is None or key is None:
        return None
    record = _read_record(folder, key)
    if record is None or "failed" in record:
        return None
    path = module_path(folder, key)
    try:
        intact = path.is_file() and _sha256(path) == record.get("sha256")
    except OSError:
        intact = False
    if not intact:
        _log.warning("compiled DoA rows at %s: not the recorded module (truncated or replaced); removed", path)
        _drop(folder, key)
        return None
    try:
        spec = importlib.util.spec_from_file_location(_MODULE, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"no loader for {path}")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        rows = module.doa_rows
    except (ImportError, OSError, AttributeError) as exc:
        _log.warning("compiled DoA rows at %s do not import (%s); removed", path, exc)
        _drop(folder, key)
        return None
    if not self_check(rows):
        # Recorded as a failed build: no dry run uses or rebuilds it; `resilient kernels --build` tries again.
        _log.warning("compiled DoA rows at %s differ from numpy's on the self-check; not used", path)
        with contextlib.suppress(OSError):
            _write_record(folder, key, {"failed": "the built rows differ from numpy's search on the self-check"})
        return None
    return rows


def self_check(rows: Callable[..., Any]) -> bool:
    """Whether ``rows`` (``doa_numba.doa_rows_compiled``'s signature) gives numpy's numbers on a fixed hard case.

    Eight robots, three of them lying by 0.3 m, ranges on most pairs, previous
    shifts on some rows, the isolation and the legacy model: the full search
    with its starts, trims and exits. Bit for bit, evidence and shifts.
    """
    from resilient.method.detection import config as detection_config
    from resilient.method.detection import doa

    from .compiled_rows import rows_of

    lent = rows_of(rows)
    rng = np.random.default_rng(20261221)
    n = 8
    x = rng.uniform(-0.6, 0.6, (n, 2))
    d = x[None, :, :] - x[:, None, :]
    bearings = np.arctan2(d[..., 1], d[..., 0]) + rng.normal(0.0, 0.05, (n, n))
    var = rng.uniform(1e-4, 4e-4, n)
    claimed = x + rng.normal(0.0, 1.0, x.shape) * np.sqrt(var)[:, None]
    claimed[:3] += rng.normal(0.0, 0.3, (3, 2))
    adj = ~np.eye(n, dtype=bool)
    ranges = np.where(rng.random((n, n)) < 0.8, np.linalg.norm(d, axis=-1) * np.exp(rng.normal(0.0, 0.2, (n, n))), 0.0)
    prev = np.where(rng.random((n, 1)) < 0.5, rng.normal(0.0, 0.2, (n, 2)), 0.0)
    base = detection_config.DetectionConfig()
    for model in ("isolation", "legacy"):
        cfg = base if model == base.doa_model else detection_config.DetectionConfig(doa_model=model)
        for shift in (None, prev):
            want = doa.doa_evidence(cfg, bearings, claimed, adj, shift, ranges=ranges, claim_var=var)
            got = doa.doa_evidence(cfg, bearings, claimed, adj, shift, ranges=ranges, claim_var=var, rows=lent)
            if not (np.array_equal(want[0], got[0]) and np.array_equal(want[1], got[1])):
                return False
    return True


@contextlib.contextmanager
def _build_lock(folder: Path, key: str):
    """Hold the build lock of ``key``; yields False when another build holds it (fresh), True otherwise."""
    lock = Path(folder) / f".doa-rows-{key[:32]}.lock"
    with contextlib.suppress(OSError):
        if time.time() - lock.stat().st_mtime > _LOCK_STALE_S:
            lock.unlink()
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        yield False
        return
    try:
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        yield True
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()


def build(folder: Path | None = None) -> Path | None:
    """Build this machine's module into the cache and return its path; None if another process is building it.

    Takes 5-10 s. Raises RuntimeError (after recording the failure, so that
    ``auto`` does not retry it on every run) if the build fails, and OSError
    if the folder cannot be written.
    """
    folder = cache_dir() if folder is None else Path(folder)
    key = build_key()
    if key is None:
        raise RuntimeError("the ahead-of-time DoA rows need numba (pip install 'resilient-robotarium[fast]')")
    if folder is None:
        raise OSError(f"no cache folder for the compiled DoA rows (set {ENV_CACHE_DIR})")
    folder.mkdir(parents=True, exist_ok=True)
    with _build_lock(folder, key) as mine:
        if not mine:
            return None
        tmp = Path(tempfile.mkdtemp(prefix=".doa-rows-build-", dir=folder))
        try:
            name = module_path(folder, key).name
            try:
                _compile(tmp, name)
            except Exception as exc:  # noqa: BLE001 - any failure of the compiler toolchain is recorded, not raised raw
                reason = f"{type(exc).__name__}: {exc}"
                _write_record(folder, key, {"failed": reason})
                raise RuntimeError(f"building the compiled DoA rows failed: {reason}") from exc
            built = tmp / name
            record = {"sha256": _sha256(built), "built_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
            os.replace(built, module_path(folder, key))  # the module first: a record always has its module
            _write_record(folder, key, record)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        evict(folder, keep=key)
    return module_path(folder, key)


def evict(folder: Path, keep: str | None = None, most: int | None = None) -> None:
    """Keep the ``most`` newest builds in ``folder`` (other versions of numba, numpy or the source); remove the rest.

    ``keep``: a key never removed (the build just made). Also removes what a
    killed build left (temporary folders and files over an hour old).
    Nothing raises: a file that cannot be removed stays.
    """
    most = MAX_BUILDS if most is None else most
    folder = Path(folder)
    try:
        entries = list(folder.iterdir())
    except OSError:
        return
    now = time.time()
    builds = []
    for p in entries:
        with contextlib.suppress(OSError):
            if p.name.startswith(".doa-rows-") and not p.name.endswith(".lock") and now - p.stat().st_mtime > 3600:
                if p.is_dir():  # a dead writer's leftovers
                    shutil.rmtree(p)
                else:
                    p.unlink()
            elif p.name.startswith("doa-rows-") and p.suffix == ".json":
                builds.append((p.stat().st_mtime, p))
    builds.sort(reverse=True)  # newest first
    mine = None if keep is None else f"doa-rows-{keep[:32]}.json"
    others = [record for _, record in builds if record.name != mine]
    room = max(0, most - (mine is not None))
    for record in others[room:]:
        for p in folder.glob(record.name[: -len(".json")] + ".*"):
            with contextlib.suppress(OSError):
                p.unlink()


def clear(folder: Path | None = None) -> None:
    """Remove this machine's module and record from the cache (the next dry run builds them again)."""
    folder = cache_dir() if folder is None else Path(folder)
    key = build_key()
    if folder is not None and key is not None:
        _drop(folder, key)


def _write_record(folder: Path, key: str, fields: dict[str, Any]) -> None:
    fd, tmp = tempfile.mkstemp(prefix=".doa-rows-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump({"schema": SCHEMA, "key": key, **fields}, f)
        os.replace(tmp, _record_path(folder, key))
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _compile(out_dir: Path, file_name: str) -> None:
    """numba.pycc: ``doa_rows_compiled`` exported as ``doa_rows`` into ``out_dir / file_name``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending-deprecation notice: the build's outcome is what counts
        from numba.pycc import CC

        from . import doa_numba

        cc = CC(_MODULE)
        cc.output_dir = str(out_dir)
        cc.output_file = file_name
        cc.verbose = False
        cc.export("doa_rows", _SIGNATURE)(doa_numba.doa_rows_compiled.py_func)
        cc.compile()

