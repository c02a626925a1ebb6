"""The start-up drive, remembered (private): its outcome stored on disk and restored, bit for bit.

The drive of :meth:`rps.robotarium.Robotarium.initialize` is a deterministic
function of its inputs: the robot's state when it starts (charger poses,
goals, sensors, obstacles, counters), both random states, the caps, the
solver switches, cvxopt's options, the warning filters, the class constants,
the rps code and the machine's numeric class. :func:`run` hashes all of them
into a key (:func:`startup_key`); an entry stored under that key holds what
the drive changed on the Robotarium, both random states after it and the
text it printed, and a later construction with the same key restores them
instead of driving (``docs/rps.md``, "Start-up cache").

Entries are ``np.savez`` files (arrays, and JSON text in a string array;
loaded with ``allow_pickle=False``), written to a temporary file in the same
folder and renamed. An entry that cannot be read, or whose schema or key is
not this one, is dropped and recomputed. The folder is kept under
:data:`MAX_CACHE_BYTES` by removing the least recently used entries.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import logging
import os
import random
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "SCHEMA",
    "MAX_CACHE_BYTES",
    "package_version",
    "source_digest",
    "startup_key",
    "entry_path",
    "read_entry",
    "write_entry",
    "evict",
    "run",
]

#: Format marker written into every entry; an entry with another one is never trusted.
SCHEMA = "rps-startup-cache/1"
#: Bound of the entries' total size in the cache folder (bytes); past it the least recently used go.
MAX_CACHE_BYTES = 200 * 1024 * 1024
_PREFIX, _SUFFIX, _TMP_PREFIX, _TMP_SUFFIX = "startup-", ".npz", ".startup-", ".tmp"
_STALE_TMP_S = 3600.0  # s: a temporary file this old is a dead writer's; removed when evicting
_ATTR = "attr."  # npz name prefix of a Robotarium attribute's array
# Attributes that configure drawing, pacing or the environment: the drive does not read them (an on-screen
# figure, which it draws on, is never cached). Any other attribute is part of the key.
_UNKEYED = frozenset({
    "_settings", "_figure", "_requested", "show_figure", "_draw_options", "_sim_in_real_time",
    "_previous_render_time", "show_arena_boundaries", "show_robot_patches", "show_distance_endpoints",
    "show_distance_rays", "show_obstacles",
    "_startup_source", "_startup_drive_s", "_startup_wall_s",  # what :func:`run` itself reports
})
_TIMING = frozenset({"_previous_render_time"})  # changed by the drive's pacing; a restore sets it anew
_log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------- what the key is made of
def package_version() -> str:
    """The installed version of the distribution that ships rps, or ``"unknown"`` (a plain copy)."""
    from rps._environment import installed_version

    try:
        return installed_version("resilient-robotarium") or "unknown"
    except Exception:  # noqa: BLE001 - not installed as a distribution (a source checkout, a copied folder)
        return "unknown"


@functools.cache
def source_digest() -> str:
    """SHA-256 of the rps package's code (every ``.py`` file but the examples'): any edit gives another key."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".so", ".pyd")):
        rel = path.relative_to(root)
        if rel.parts[0] == "examples" or "__pycache__" in rel.parts:
            continue
        data = path.read_bytes()
        h.update(f"{rel.as_posix()}\0{len(data)}\0".encode() + data)
    return h.hexdigest()


def _jsonable(value: Any) -> bool:
    """Whether ``value`` survives a JSON round trip as the same types (no tuples, numpy scalars or objects)."""
    if value is None or type(value) in (bool, int, float, str):
        return True
    if type(value) is list:
        return all(_jsonable(v) for v in value)
    if type(value) is dict:
        return all(type(k) is str and _jsonable(v) for k, v in value.items())
    return False


def _encode(value: Any) -> bytes | None:
    """Exact bytes of an attribute's value for the key (arrays with dtype, shape and layout); None if opaque."""
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            return None
        layout = "C" if value.flags.c_contiguous else "F" if value.flags.f_contiguous else "S"
        head = f"nd|{value.dtype.str}|{value.shape}|{layout}|".encode()
        return head + np.ascontiguousarray(value).tobytes()
    if _jsonable(value):
        return b"js|" + json.dumps(value, sort_keys=True).encode()
    return None


def _environment_part(r: Any) -> dict[str, Any] | None:
    """The inputs of the drive that are not the Robotarium's attributes; None if one cannot be stated."""
    from cvxopt import __version__ as cvxopt_version
    from cvxopt import solvers
    from rps import _environment, _numerics, _startup
    from rps.utilities import barrier_certificates, controllers, misc  # noqa: F401 - the drive's imports

    official, cap = r._startup_limits()
    constants: dict[str, Any] = {}
    for name in dir(type(r)):
        value = getattr(type(r), name)
        if name.isupper() and not callable(value):
            encoded = _encode(value)
            if encoded is None:
                return None
            constants[name] = encoded.hex() if isinstance(value, np.ndarray) else value
    filters = [  # regexes or plain strings (or None) for the message and the module
        [a, getattr(m, "pattern", m), f"{c.__module__}.{getattr(c, '__qualname__', c)}", getattr(mod, "pattern", mod),
         line]
        for a, m, c, mod, line in warnings.filters
    ]
    return {
        "schema": SCHEMA,
        "rps_version": package_version(),
        "source": source_digest(),
        "numeric_class": _numerics.numeric_class(),
        "python": sys.version,
        "numpy": np.__version__,
        "cvxopt": cvxopt_version,
        "machine": [sys.platform, os.uname().machine if hasattr(os, "uname") else "", sys.byteorder],
        "type": f"{type(r).__module__}.{type(r).__qualname__}",
        "official": official,
        "cap": cap,
        "switches": _startup.switches(),
        "qp": _environment.qp_backend(),
        # The extension teams' start-up solves the default certificate, which RPS_CERTIFICATE picks.
        "certificate": None if official else os.environ.get("RPS_CERTIFICATE", "").strip(),
        "cvxopt_options": json.dumps(dict(solvers.options), sort_keys=True, default=repr),
        "warning_filters": filters,
        "constants": constants,
    }


def _random_states() -> tuple[tuple, tuple] | None:
    """``np.random.get_state()`` and ``random.getstate()`` when both are the usual Mersenne Twisters."""
    state = np.random.get_state()
    py = random.getstate()
    if not (isinstance(state, tuple) and state[0] == "MT19937" and py[0] == 3 and len(py[1]) == 625):
        return None
    return state, py


def startup_key(r: Any, goals: np.ndarray) -> str | None:
    """SHA-256 (hex) of every input of the drive of ``r`` to ``goals``, just before it; None if not cacheable.

    The inputs: each attribute of ``r`` except those that only draw or pace
    (arrays with dtype, shape, layout and bytes), the goals, both random
    states, and :func:`_environment_part` (versions, code, numeric class,
    caps, switches, cvxopt's options, warning filters, class constants).
    """
    part = _environment_part(r)
    states = _random_states()
    if part is None or states is None:
        return None
    h = hashlib.sha256()

    def put(name: str, payload: bytes) -> None:
        h.update(f"{name}\0{len(payload)}\0".encode() + payload)

    put("environment", json.dumps(part, sort_keys=True).encode())
    for name, value in sorted(vars(r).items()):
        if name not in _UNKEYED:
            encoded = _encode(value)
            if encoded is None:
                return None
            put(f"attribute {name}", encoded)
    encoded = _encode(np.asarray(goals))
    if encoded is None:
        return None
    put("goals", encoded)
    (_, keys, pos, has_gauss, cached), (version, internal, gauss_next) = states
    put("np.random", np.asarray(keys, dtype=np.uint32).tobytes() + json.dumps([pos, has_gauss, cached]).encode())
    put("random", json.dumps([version, list(internal), gauss_next]).encode())
    return h.hexdigest()


# ----------------------------------------------------------------------------- entries on disk
def entry_path(folder: Path, key: str) -> Path:
    """Where the entry of ``key`` lives in ``folder``."""
    return Path(folder) / f"{_PREFIX}{key}{_SUFFIX}"


def write_entry(folder: Path, key: str, arrays: dict[str, np.ndarray]) -> Path | None:
    """Write ``arrays`` as the entry of ``key`` atomically (temporary file, then rename); None if it cannot.

    A missing folder is created; one that cannot be created or written means
    no entry, and no error. The folder is then trimmed (:func:`evict`).
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=_TMP_PREFIX, suffix=_TMP_SUFFIX, dir=folder)
    except (OSError, ValueError) as exc:
        _log.debug("start-up cache: cannot write in %s (%s)", folder, exc)
        return None
    path = entry_path(folder, key)
    try:
        savez: Any = np.savez  # numpy's stubs take the first keyword for allow_pickle (numpy >= 2.1 only)
        with os.fdopen(fd, "wb") as fh:
            savez(fh, **arrays)
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if not isinstance(exc, Exception):
            raise
        _log.debug("start-up cache: cannot write %s (%s)", path, exc)
        return None
    evict(folder)
    return path


def evict(folder: Path, limit: int | None = None) -> None:
    """Remove the least recently used entries of ``folder`` until they take at most ``limit`` bytes.

    ``limit`` defaults to :data:`MAX_CACHE_BYTES`. Only this cache's files are
    touched (``startup-*.npz``, and temporary files a dead writer left over an
    hour ago), so the folder may be shared.
    """
    from rps._environment import cache_entries

    limit = MAX_CACHE_BYTES if limit is None else limit
    entries = cache_entries(folder, _PREFIX, _SUFFIX, stale_s=_STALE_TMP_S)
    total = sum(size for _, _, size in entries)
    for _, path, size in sorted(entries):
        if total <= limit:
            break
        with contextlib.suppress(OSError):
            os.unlink(path)
        total -= size


class _Entry:
    """A validated entry: the drive's changes to the Robotarium, the random states after it, its output."""

    def __init__(self, meta: dict, arrays: dict[str, np.ndarray], np_key: np.ndarray, py_state: np.ndarray) -> None:
        self.meta, self.arrays = meta, arrays
        npr = meta["np_random"]
        self.np_state = ("MT19937", np_key, npr["pos"], npr["has_gauss"], npr["cached_gaussian"])
        self.py_state = (3, tuple(int(v) for v in py_state), meta["random"]["gauss_next"])

    def apply(self, r: Any) -> None:
        """Put the stored outcome on ``r`` and in the random generators, print the text, warn as the drive did."""
        for name, value in self.arrays.items():
            current = getattr(r, name, None)
            if isinstance(current, np.ndarray) and current.flags.writeable and _layout(current) == _layout(value):
                np.copyto(current, value)  # in place, as the drive's steps update them
            else:
                setattr(r, name, value)
        for name, value in self.meta["attributes"].items():
            setattr(r, name, value)
        if getattr(r, "_sim_in_real_time", False):
            r._previous_render_time = time.perf_counter()
        np.random.set_state(self.np_state)
        random.setstate(self.py_state)
        with warnings.catch_warnings():  # as around a computed drive (see _Recorder)
            if sys.stdout is not None:
                sys.stdout.write(self.meta["stdout"])
            if r._startup_placed:
                from rps import _startup

                message = _startup.straggler_message(r._startup_placed, r._startup_limits()[1])
                warnings.warn(message, RuntimeWarning, stacklevel=_startup.caller_stacklevel())


def _layout(a: np.ndarray) -> str:
    return "C" if a.flags.c_contiguous else "F" if a.flags.f_contiguous else "S"


def read_entry(path: Path, key: str, r: Any) -> _Entry | None:
    """The entry at ``path`` if it is a complete entry of this schema and ``key`` that fits ``r``; else None.

    Nothing raises: a missing file is a miss; a truncated, corrupt or foreign
    file, or one of another schema or key, is logged (``logging``, INFO),
    removed, and a miss.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"][()]))
            if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
                raise ValueError(f"not an entry of {SCHEMA}")
            if meta.get("key") != key:
                raise ValueError("stored under another key")
            arrays = {name: z[_ATTR + name] for name in meta["arrays"]}
            entry = _Entry(meta, arrays, z["np_random.key"], z["random.state"])
        _check(entry, r)
    except FileNotFoundError:
        return None
    except Exception as exc:  # noqa: BLE001 - whatever is wrong with the file, it is not trusted
        _log.info("start-up cache: ignoring %s (%s: %s); the start-up is recomputed", path, type(exc).__name__, exc)
        with contextlib.suppress(OSError):
            os.unlink(path)
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: evicted last
    return entry


def _check(entry: _Entry, r: Any) -> None:
    """Raise ValueError unless every stored value has the type, dtype and shape of the attribute it replaces."""
    meta = entry.meta
    if not (isinstance(meta.get("stdout"), str) and isinstance(meta.get("attributes"), dict)
            and isinstance(meta.get("drive_wall_time_s"), float)):
        raise ValueError("incomplete metadata")
    for name in [*entry.arrays, *meta["attributes"]]:
        if not (isinstance(name, str) and name.isidentifier()) or name.startswith("__") or name in _UNKEYED:
            raise ValueError(f"{name!r}: not an attribute a drive sets")
    for name, value in entry.arrays.items():
        current = getattr(r, name, None)
        if not isinstance(current, np.ndarray) or current.dtype != value.dtype or current.shape != value.shape:
            raise ValueError(f"{name}: stored {value.dtype}{value.shape} does not fit")
    for name, value in meta["attributes"].items():
        if name in vars(r) and type(value) is not type(getattr(r, name)):
            raise ValueError(f"{name}: stored {type(value).__name__} does not fit")
    _, k, pos, has_gauss, cached = entry.np_state
    if k.dtype != np.uint32 or k.shape != (624,) or type(pos) is not int or not 0 <= pos <= 624:
        raise ValueError("np.random state malformed")
    if has_gauss not in (0, 1) or type(cached) is not float:
        raise ValueError("np.random state malformed")
    _, internal, gauss_next = entry.py_state
    if len(internal) != 625 or not all(0 <= v < 2**32 for v in internal) or internal[-1] > 624:
        raise ValueError("random state malformed")
    if gauss_next is not None and type(gauss_next) is not float:
        raise ValueError("random state malformed")


# ----------------------------------------------------------------------------- the computed drive
class _Recorder:
    """Around a computed drive: copy what it prints to stdout, and note the warnings it shows.

    Output and warnings still go where they go without the cache, as they
    happen. The warning filters are kept (``catch_warnings`` saves and
    restores them, and resets the once-only registries, on both paths).
    """

    def __init__(self) -> None:
        self.text: list[str] = []
        self.warnings: list[tuple[type, str]] = []

    @contextlib.contextmanager
    def recording(self) -> Iterator[None]:
        out = sys.stdout
        recorder = self

        class _Tee:
            def write(self, s: str) -> int:
                recorder.text.append(s)
                return len(s) if out is None else out.write(s)  # None: pythonw, where print() prints nothing

            def __getattr__(self, name: str) -> Any:
                return getattr(out, name)

        with warnings.catch_warnings():
            shown = warnings.showwarning

            def showwarning(message: Any, category: type, *args: Any, **kwargs: Any) -> None:
                self.warnings.append((category, str(message)))
                shown(message, category, *args, **kwargs)

            warnings.showwarning = showwarning
            with contextlib.redirect_stdout(_Tee()):
                yield


def _snapshot(r: Any) -> dict[str, Any]:
    """Each attribute of ``r``: its exact bytes, or the object itself where it has none (compared by identity)."""
    return {name: (_encode(value) if name not in _UNKEYED else None, value) for name, value in vars(r).items()}


def _capture(r: Any, before: dict[str, Any], key: str, text: str, drive_s: float) -> dict[str, np.ndarray] | None:
    """The arrays of an entry for the drive that took ``r`` from ``before`` to now; None if not storable."""
    after = vars(r)
    if set(before) - set(after):
        return None
    arrays: dict[str, np.ndarray] = {}
    attributes: dict[str, Any] = {}
    for name, value in after.items():
        if name in _TIMING:
            continue
        old_bytes, old = before.get(name, (None, None))
        if name in _UNKEYED:
            if name not in before or value is not old:
                return None  # the drive changed something it should not have: not cached
            continue
        encoded = _encode(value)
        if encoded is None or _layout_ok(value) is False:
            return None
        if encoded == old_bytes and name in before:
            continue
        if isinstance(value, np.ndarray):
            arrays[name] = value
        else:
            attributes[name] = value
    if _aliased(after, arrays):
        return None
    state: Any = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    meta = {
        "schema": SCHEMA, "key": key, "rps_version": package_version(), "created_unix_s": time.time(),
        "n_robots": getattr(r, "number_of_robots", None), "steps": getattr(r, "_iteration", None),
        "drive_wall_time_s": float(drive_s), "stdout": text, "attributes": attributes, "arrays": sorted(arrays),
        "np_random": {"pos": int(state[2]), "has_gauss": int(state[3]), "cached_gaussian": float(state[4])},
        "random": {"gauss_next": gauss_next},
    }
    out = {_ATTR + name: value for name, value in arrays.items()}
    out["meta"] = np.array(json.dumps(meta))
    out["np_random.key"] = np.asarray(state[1], dtype=np.uint32)
    out["random.state"] = np.array(internal, dtype=np.int64)
    return out


def _layout_ok(value: Any) -> bool | None:
    """False for an array that is neither C- nor F-contiguous (a view: a restore could not rebuild it)."""
    return _layout(value) != "S" if isinstance(value, np.ndarray) else None


def _aliased(attributes: dict[str, Any], changed: dict[str, np.ndarray]) -> bool:
    """Whether a changed array shares memory with another attribute (a restore would not keep the link)."""
    others = [(n, v) for n, v in attributes.items() if isinstance(v, np.ndarray)]
    return any(n != m and np.may_share_memory(a, v) for n, a in changed.items() for m, v in others)


# ----------------------------------------------------------------------------- the entry point
def run(r: Any, goals: np.ndarray, *, cacheable: bool) -> None:
    """The start-up of ``r`` during its construction: restore the stored drive to ``goals``, or drive and store.

    Sets ``r._startup_source`` (``"restored"`` or ``"computed"``),
    ``r._startup_drive_s`` (the drive's wall time, measured when it was
    computed) and ``r._startup_wall_s`` (this start-up's wall time, the
    cache's work included). ``cacheable`` is False for a subclass (its steps
    may differ). The cache is also passed by when it is off
    (``RPS_STARTUP_CACHE=0``), when there is no folder, when the drive is
    drawn on screen, and when an input cannot be hashed.
    """
    t0 = time.perf_counter()
    settings = r._settings
    folder: Path | None = settings.cache_dir if settings.startup_cache else None
    key = None
    if cacheable and folder is not None and (r._figure is None or r._figure.headless):
        key = startup_key(r, goals)
    entry = None if key is None or folder is None else read_entry(entry_path(folder, key), key, r)
    if entry is not None:
        entry.apply(r)
        source, drive_s = "restored", entry.meta["drive_wall_time_s"]
    elif key is None or folder is None:
        t1 = time.perf_counter()
        r.initialize(goals)
        source, drive_s = "computed", time.perf_counter() - t1
    else:
        source, drive_s = "computed", _drive_and_store(r, goals, folder, key)
    r._startup_source, r._startup_drive_s = source, drive_s
    r._startup_wall_s = time.perf_counter() - t0


def _drive_and_store(r: Any, goals: np.ndarray, folder: Path, key: str) -> float:
    """Drive ``r`` to ``goals``, store the outcome under ``key`` in ``folder`` if it can be; the drive's wall time."""
    from rps import _startup

    before = _snapshot(r)
    recorder = _Recorder()
    with recorder.recording():
        t1 = time.perf_counter()
        r.initialize(goals)
        drive_s = time.perf_counter() - t1
    ours = (RuntimeWarning, _startup.straggler_message(r._startup_placed, r._startup_limits()[1]))
    if all(w == ours for w in recorder.warnings):  # another warning shown: not stored (it would not be replayed)
        arrays = _capture(r, before, key, "".join(recorder.text), drive_s)
        if arrays is not None:
            write_entry(folder, key, arrays)
    return drive_s
