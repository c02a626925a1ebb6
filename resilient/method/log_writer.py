"""The ``.npz`` log of an experiment: schema, validation, recording, saving.

An experiment script writes one log in its working directory (on the testbed
the file comes back as one of the experiment's data files); ``resilient run``,
``resilient report`` and :mod:`resilient.report` read it back
(:mod:`resilient.report.log_reader`). The log is a
plain ``numpy.savez`` archive of numeric/bool arrays and JSON strings, so it
loads with ``allow_pickle=False`` and with no part of :mod:`resilient` at all
(``np.load(path)`` then ``json.loads(str(f["meta"]))``).

Schema ``resilient-log`` version 1 (``K`` steps, ``N`` robots, ``k = 0`` the
first control step, robots 0-based on axis -2 as everywhere in the package):

=====================  ==============  =======  =================================================
key                    shape           dtype    meaning
=====================  ==============  =======  =================================================
``meta``               ``()``          str      JSON object: ``schema``, ``version``, ``scenario``,
                                                ``n_robots``, ``dt`` (s), ``seed``, ``defence``,
                                                ``created_utc``, free extra entries
``config``             ``()``          str      JSON of the team configuration (``config.to_dict``)
``schedule``           ``()``          str      JSON of the attack schedule (``config.to_dict``)
``t``                  ``(K,)``        float    time of step k, ``k * dt`` (s)
``poses``              ``(K, N, 3)``   float    true poses ``[x, y, theta]`` read from the robotarium (m, rad)
``x``                  ``(K, N, 2)``   float    true single-integrator points, the model state (m)
``y``                  ``(K, N, 2)``   float    measurement the team received, after the attack layer (m)
``x_hat``              ``(K, N, 2)``   float    Kalman estimates (a posteriori) (m)
``residual``           ``(K, N, 2)``   float    innovation ``r_k = y_k - C x_hat_k^-`` (m)
``u``                  ``(K, N, 2)``   float    team velocity command before the actuator attack (m/s)
``stale``              ``(K, N)``      bool     the sample of step k was stale (DoS)
``cusum``              ``(K, N)``      float    CUSUM statistic ``S_k`` on ``z = r' S^-1 r``
``bernoulli``          ``(K, N)``      float    Bernoulli CUSUM statistic ``G_k``
``doa``                ``(K, N)``      float    direction-of-arrival consistency statistic
``threshold_cusum``    ``()`` / (K,N)  float    alarm threshold of ``cusum`` (``tau``)
``threshold_bernoulli`` ``()`` / (K,N) float    alarm threshold of ``bernoulli`` (``h``)
``threshold_doa``      ``()`` / (K,N)  float    alarm threshold of ``doa``
``glr``                ``(K, N)``      float    optional: bias GLR statistic ``max_k0 2 ln Lambda``
``threshold_glr``      ``()`` / (K,N)  float    optional: alarm threshold of ``glr`` (``h_glr``)
``alarm_deception``    ``(K, N)``      bool     deception threshold crossing at step k
``alarm_dos``          ``(K, N)``      bool     DoS threshold crossing at step k
``flag``               ``(K, N)``      int8     own flag: 0 none, 1 deception, 2 DoS
``mode``               ``(K, N)``      int8     protocol: 0 P0, 1 P1, 2 P2 leader, 3 P2 follower, 4 W-MSR
``phi``                ``(K, N)``      float    ``||x_hat - x|| + ||centroid(x) - x||`` (m)
``attack_windows``     ``(M, 4)``      float    one row per (robot, attack): robot, kind (1 deception,
                                                2 DoS), start (s), end (s, ``inf`` if open)
=====================  ==============  =======  =================================================

``glr`` and ``threshold_glr`` are optional (logs written before the bias GLR
have neither; ``Team.log()`` writes both): when one is present, so must be
the other, with the shapes above. Further keys may be stored under the prefix ``extra_`` (any numeric/bool
shape); unknown keys without it are refused, so a misspelt key fails loudly.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .config_io import atomic_write
from .constants import KIND_DECEPTION, KIND_DOS
from .validation import check_int, check_real

__all__ = [
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "STEP_KEYS",
    "LogFormatError",
    "LogRecorder",
    "validate_arrays",
    "save_log",
    "attack_windows_array",
    "run_log_arrays",
]

SCHEMA_NAME = "resilient-log"
SCHEMA_VERSION = 1


# key -> (dtype kinds accepted, trailing shape after (K,) with "N" for the robot count)
_PER_STEP: dict[str, tuple[str, tuple[Any, ...]]] = {
    "poses": ("f", ("N", 3)),
    "x": ("f", ("N", 2)),
    "y": ("f", ("N", 2)),
    "x_hat": ("f", ("N", 2)),
    "residual": ("f", ("N", 2)),
    "u": ("f", ("N", 2)),
    "stale": ("b", ("N",)),
    "cusum": ("f", ("N",)),
    "bernoulli": ("f", ("N",)),
    "doa": ("f", ("N",)),
    "alarm_deception": ("b", ("N",)),
    "alarm_dos": ("b", ("N",)),
    "flag": ("iu", ("N",)),
    "mode": ("iu", ("N",)),
    "phi": ("f", ("N",)),
}
_THRESHOLDS = ("threshold_cusum", "threshold_bernoulli", "threshold_doa")
# Optional statistics with their thresholds: (per-step key, spec, threshold key).
_OPTIONAL_PER_STEP: dict[str, tuple[str, tuple[Any, ...]]] = {"glr": ("f", ("N",))}
_OPTIONAL_THRESHOLDS = {"glr": "threshold_glr"}
_JSON_KEYS = ("meta", "config", "schedule")
#: Keys holding one entry per step (leading axis K).
STEP_KEYS: tuple[str, ...] = ("t", *_PER_STEP)
_REQUIRED = (*_JSON_KEYS, *STEP_KEYS, *_THRESHOLDS, "attack_windows")
_DTYPES = {"f": np.float64, "b": np.bool_, "iu": np.int8}


class LogFormatError(ValueError):
    """A log does not follow the schema; the message names the key and what was expected."""


def attack_windows_array(windows: Any) -> np.ndarray:
    """Return attack windows as the ``(M, 4)`` float array of the log.

    Parameters
    ----------
    windows : iterable of (robot, kind, start_s, end_s)
        ``robot`` 0-based, ``kind`` 1 (deception) or 2 (DoS), times in s,
        ``end_s`` ``None`` or ``inf`` for an attack that lasts to the end.
    """
    rows = []
    for i, w in enumerate(windows):
        if len(w) != 4:
            raise ValueError(f"windows[{i}]: expected (robot, kind, start_s, end_s), got {w!r}")
        robot, kind, start, end = w
        check_int(f"windows[{i}] robot", robot, low=0)
        check_int(f"windows[{i}] kind", kind, low=KIND_DECEPTION, high=KIND_DOS)
        start = check_real(f"windows[{i}] start_s", start, low=0.0)
        end = np.inf if end is None or end == np.inf else check_real(f"windows[{i}] end_s", end, low=start)
        rows.append((float(robot), float(kind), start, end))
    return np.asarray(rows, dtype=np.float64).reshape(-1, 4)


def run_log_arrays(
    team_log: Mapping[str, np.ndarray],
    poses: np.ndarray,
    schedule: Any,
    team_config: Any,
    meta: Mapping[str, Any],
) -> dict[str, Any]:
    """Assemble the arrays of a run's log (the one place a log is put together).

    Parameters
    ----------
    team_log : mapping
        ``Team.log()`` (per-step keys of the schema and the thresholds).
    poses : array_like, shape (K, N, 3)
        True poses per step (m, rad).
    schedule : resilient.method.attacks.schedule.AttackSchedule
        Gives ``attack_windows`` (:meth:`AttackSchedule.windows`) and the ``schedule`` JSON.
    team_config : resilient.method.team_step.TeamConfig
        Stored as ``config``.
    meta : mapping
        Entries of ``meta`` (``scenario``, ``seed``, ``defence`` ...); ``n_robots`` (from ``poses``)
        and ``dt`` (``team_config.dt``) are filled in unless given.

    Returns
    -------
    dict
        Ready for :func:`save_log`.
    """
    from .config_io import to_dict

    arrays: dict[str, Any] = dict(team_log)
    arrays["poses"] = np.asarray(poses, dtype=np.float64)
    arrays["attack_windows"] = attack_windows_array(schedule.windows())
    arrays["meta"] = {"n_robots": int(arrays["poses"].shape[1]), "dt": float(team_config.dt), **dict(meta)}
    arrays["config"] = to_dict(team_config)
    arrays["schedule"] = to_dict(schedule)
    return arrays


def _meta_of(arrays: Mapping[str, Any]) -> dict[str, Any]:
    raw = arrays["meta"]
    try:
        meta = json.loads(str(np.asarray(raw)[()]))
    except (TypeError, ValueError) as exc:
        raise LogFormatError(f"meta: expected a JSON object string, got {str(raw)[:80]!r} ({exc})") from None
    if not isinstance(meta, dict):
        raise LogFormatError(f"meta: expected a JSON object, got {type(meta).__name__}")
    return meta


# One check per rule of the schema table, in its order: split, the rules would scatter.
def validate_arrays(arrays: Mapping[str, Any]) -> dict[str, Any]:  # noqa: C901
    """Check a mapping of log arrays against the schema; return its parsed ``meta``.

    Raises
    ------
    LogFormatError
        Naming the first key that is missing, unknown, of the wrong dtype or
        shape, or not finite; or a schema name/version this reader does not know.
    """
    missing = [k for k in _REQUIRED if k not in arrays]
    if missing:
        raise LogFormatError(
            f"{missing[0]}: required key missing from the log (schema {SCHEMA_NAME} v{SCHEMA_VERSION})"
        )
    optional = (*_OPTIONAL_PER_STEP, *_OPTIONAL_THRESHOLDS.values())
    unknown = sorted(k for k in arrays if k not in _REQUIRED and k not in optional and not k.startswith("extra_"))
    if unknown:
        raise LogFormatError(f"{unknown[0]}: unknown key (put extra arrays under the prefix 'extra_')")
    meta = _meta_of(arrays)
    if meta.get("schema") != SCHEMA_NAME:
        raise LogFormatError(f"meta: expected schema {SCHEMA_NAME!r}, got {meta.get('schema')!r}")
    version = meta.get("version")
    if not isinstance(version, int) or version < 1:
        raise LogFormatError(f"meta: expected an int version >= 1, got {version!r}")
    if version > SCHEMA_VERSION:
        raise LogFormatError(
            f"meta: log schema version {version} is newer than this reader ({SCHEMA_VERSION}); upgrade resilient"
        )
    for key in ("config", "schedule"):
        try:
            json.loads(str(np.asarray(arrays[key])[()]))
        except (TypeError, ValueError) as exc:
            raise LogFormatError(f"{key}: expected a JSON string ({exc})") from None
    n = meta.get("n_robots")
    if not isinstance(n, int) or n < 1:
        raise LogFormatError(f"meta: expected n_robots an int >= 1, got {n!r}")
    dt = meta.get("dt")
    if not isinstance(dt, (int, float)) or not dt > 0:
        raise LogFormatError(f"meta: expected dt a number > 0 (s), got {dt!r}")
    t = np.asarray(arrays["t"])
    if t.ndim != 1 or t.dtype.kind != "f":
        raise LogFormatError(f"t: expected a float array of shape (K,), got {t.dtype} {t.shape}")
    k = t.shape[0]
    for stat, thr in _OPTIONAL_THRESHOLDS.items():
        if (stat in arrays) != (thr in arrays):
            have, lack = (stat, thr) if stat in arrays else (thr, stat)
            raise LogFormatError(f"{lack}: required with {have!r} (an optional statistic comes with its threshold)")
    per_step = {**_PER_STEP, **{k: v for k, v in _OPTIONAL_PER_STEP.items() if k in arrays}}
    for key, (kinds, trailing) in per_step.items():
        a = np.asarray(arrays[key])
        want = (k, *(n if s == "N" else s for s in trailing))
        if a.shape != want:
            raise LogFormatError(f"{key}: expected shape {want} (K={k} steps, N={n} robots), got {a.shape}")
        if a.dtype.kind not in kinds:
            raise LogFormatError(f"{key}: expected dtype {_DTYPES[kinds].__name__}, got {a.dtype}")
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
            raise LogFormatError(f"{key}: expected finite values, got {a[bad]} at index {bad} (step {bad[0]})")
    for key in (*_THRESHOLDS, *(t for t in _OPTIONAL_THRESHOLDS.values() if t in arrays)):
        a = np.asarray(arrays[key])
        if a.dtype.kind not in "fiu" or a.shape not in ((), (k, n), (n,)):
            raise LogFormatError(f"{key}: expected a float of shape (), (N,) or (K, N), got {a.dtype} {a.shape}")
    w = np.asarray(arrays["attack_windows"])
    if w.ndim != 2 or w.shape[1] != 4 or w.dtype.kind != "f":
        raise LogFormatError(f"attack_windows: expected a float array of shape (M, 4), got {w.dtype} {w.shape}")
    if w.size and (np.any(w[:, 0] < 0) or np.any(w[:, 0] >= n) or not np.all(np.isin(w[:, 1], (1, 2)))):
        raise LogFormatError("attack_windows: expected rows (robot in [0, N), kind 1|2, start_s, end_s)")
    for key in arrays:
        if key.startswith("extra_") and np.asarray(arrays[key]).dtype.kind not in "biufU":
            raise LogFormatError(f"{key}: expected a numeric, bool or str array, got {np.asarray(arrays[key]).dtype}")
    return meta


def _as_saved(key: str, value: Any) -> np.ndarray:
    if key in _JSON_KEYS:
        if isinstance(value, (dict, list)):
            value = json.dumps(value, sort_keys=False)
        elif isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind == "U":
            value = str(value)  # as read back from a log
        if not isinstance(value, str):
            raise LogFormatError(f"{key}: expected a dict or a JSON string, got {type(value).__name__}")
        return np.asarray(value)
    a = np.asarray(value)
    spec = _PER_STEP.get(key) or _OPTIONAL_PER_STEP.get(key)
    if spec is not None:
        kinds = spec[0]
        if kinds == "b" and a.dtype.kind != "b":
            raise LogFormatError(f"{key}: expected a bool array, got {a.dtype}")
        return a.astype(_DTYPES[kinds], copy=False) if a.dtype.kind in "biuf" else a
    if key == "t" or key in _THRESHOLDS or key in _OPTIONAL_THRESHOLDS.values() or key == "attack_windows":
        return a.astype(np.float64, copy=False) if a.dtype.kind in "biuf" else a
    return a


def save_log(path: str | os.PathLike[str], arrays: Mapping[str, Any]) -> Path:
    """Validate ``arrays`` and write them with ``numpy.savez`` to ``path`` (atomically).

    Parameters
    ----------
    path : path-like
        Target file; ``.npz`` is appended by numpy conventions if missing.
    arrays : mapping
        Every key of the schema; ``meta``, ``config`` and ``schedule`` may be
        dicts (they are stored as JSON strings). ``meta`` gets ``schema`` and
        ``version`` filled in if absent.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    data = dict(arrays)
    if isinstance(data.get("meta"), np.ndarray) and data["meta"].shape == ():
        try:
            data["meta"] = json.loads(str(data["meta"]))
        except ValueError:
            pass  # left as is: validation names the key
    if "meta" in data and isinstance(data["meta"], dict):
        meta = dict(data["meta"])
        meta.setdefault("schema", SCHEMA_NAME)
        meta.setdefault("version", SCHEMA_VERSION)
        meta.setdefault("created_utc", _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
        data["meta"] = meta
    data = {k: _as_saved(k, v) for k, v in data.items()}
    validate_arrays(data)
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    # Atomic: a run stopped mid-write leaves no truncated log.
    atomic_write(path, lambda fh: np.savez(fh, **data), binary=True)
    return path


class LogRecorder:
    """Collects per-step arrays during a run and saves them as one log.

    Parameters
    ----------
    n_robots : int
        Number of robots N.
    dt : float
        Control period (s).

    Examples
    --------
    >>> rec = LogRecorder(8, 0.033)                       # doctest: +SKIP
    >>> rec.record(poses=p, x=x, y=y, ...)                # once per step   # doctest: +SKIP
    >>> rec.save("deception_log.npz", meta=..., config=..., schedule=...,
    ...          thresholds=..., attack_windows=...)  # doctest: +SKIP
    """

    def __init__(self, n_robots: int, dt: float):
        self.n_robots = check_int("n_robots", n_robots, low=1)
        self.dt = check_real("dt", dt, low=0.0, low_open=True)
        self._rows: dict[str, list[np.ndarray]] = {}
        self._steps = 0

    @property
    def n_steps(self) -> int:
        """Steps recorded so far."""
        return self._steps

    def record(self, **values: Any) -> None:
        """Append one step. Every call must give the same keys (per-step keys of the schema, or ``extra_*``)."""
        if self._rows and set(values) != set(self._rows):
            diff = sorted(set(values) ^ set(self._rows))
            raise ValueError(f"values: every step must give the same keys; {diff[0]!r} differs from the first step")
        for key, value in values.items():
            if key not in _PER_STEP and key not in _OPTIONAL_PER_STEP and not key.startswith("extra_"):
                known = ", ".join((*_PER_STEP, *_OPTIONAL_PER_STEP))
                raise ValueError(f"{key}: not a per-step key of the log schema (known: {known})")
            self._rows.setdefault(key, []).append(np.array(value, copy=True))
        self._steps += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """Return the recorded steps stacked on a leading axis, with ``t``."""
        out = {k: np.stack(v) for k, v in self._rows.items()}
        out["t"] = np.arange(self._steps, dtype=np.float64) * self.dt
        return out

    def save(
        self,
        path: str | os.PathLike[str],
        *,
        meta: Mapping[str, Any],
        config: Mapping[str, Any] | str,
        schedule: Mapping[str, Any] | str,
        thresholds: Mapping[str, Any],
        attack_windows: Any,
    ) -> Path:
        """Save the recorded run as a log (see :func:`save_log`).

        Parameters
        ----------
        meta : mapping
            Extra ``meta`` entries (``scenario``, ``seed``, ``defence`` ...);
            ``n_robots`` and ``dt`` are filled in.
        config, schedule : mapping or str
            JSON-able dicts (``resilient.method.config_io.to_dict``) or JSON strings.
        thresholds : mapping
            ``{"cusum": tau, "bernoulli": h, "doa": threshold}`` and optionally
            ``"glr": h_glr`` (with a recorded ``glr``), scalars, ``(N,)`` or
            ``(K, N)`` arrays.
        attack_windows : iterable or ndarray
            ``(robot, kind, start_s, end_s)`` rows, see :func:`attack_windows_array`.
        """
        data: dict[str, Any] = self.arrays()
        full_meta = {"schema": SCHEMA_NAME, "version": SCHEMA_VERSION, **dict(meta)}
        full_meta["n_robots"] = self.n_robots
        full_meta["dt"] = self.dt
        data["meta"] = full_meta
        data["config"] = dict(config) if isinstance(config, Mapping) else config
        data["schedule"] = dict(schedule) if isinstance(schedule, Mapping) else schedule
        for name in ("cusum", "bernoulli", "doa"):
            if name not in thresholds:
                raise ValueError(f"thresholds: missing {name!r} (expected keys cusum, bernoulli, doa)")
            data[f"threshold_{name}"] = np.asarray(thresholds[name], dtype=np.float64)
        for name, key in _OPTIONAL_THRESHOLDS.items():
            if name in thresholds:
                data[key] = np.asarray(thresholds[name], dtype=np.float64)
        w = (
            np.asarray(attack_windows, dtype=np.float64)
            if isinstance(attack_windows, np.ndarray)
            else attack_windows_array(attack_windows)
        )
        data["attack_windows"] = w.reshape(-1, 4)
        return save_log(path, data)
