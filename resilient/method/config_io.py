"""Frozen configuration dataclasses and their plain-JSON form.

Every configuration of the package (detection thresholds, protocol gains, a
sweep's grid, ...) is a frozen dataclass. This module turns any of them into a
dict of JSON types and back, refusing unknown keys with the key named, so a
configuration saved next to a result can be loaded again exactly.

Numpy arrays become nested lists; tuples stay tuples when read back if the
field's default is a tuple. Nested dataclasses are handled recursively when the
field's type is a dataclass.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
import typing
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any, TypeVar, cast

import numpy as np

__all__ = ["to_dict", "from_dict", "save_json", "load_json", "atomic_write", "atomic_write_text"]

T = TypeVar("T")


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_dict(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.generic,)):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def to_dict(config: Any) -> dict[str, Any]:
    """Return a dataclass instance as a dict of JSON-compatible values.

    The dict carries ``"__type__"`` (the class name) so a reader can tell
    configurations apart; :func:`from_dict` ignores it.
    """
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        raise TypeError(f"config: expected a dataclass instance, got {type(config).__name__}")
    out: dict[str, Any] = {"__type__": type(config).__name__}
    for f in dataclasses.fields(config):
        out[f.name] = _plain(getattr(config, f.name))
    return out


def _field_types(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # forward references that cannot be resolved: fall back to raw annotations
        return {f.name: f.type for f in dataclasses.fields(cls)}


def from_dict(cls: type[T], data: dict[str, Any]) -> T:
    """Build ``cls`` from a dict made by :func:`to_dict` (or written by hand).

    Unknown keys are refused with :class:`ValueError` naming the key; values
    are checked by the dataclass itself (its ``__post_init__``).
    """
    if not isinstance(data, dict):
        raise TypeError(f"data: expected a dict for {cls.__name__}, got {type(data).__name__}")
    names = {f.name: f for f in dataclasses.fields(cast(Any, cls))}
    unknown = sorted(k for k in data if k not in names and k != "__type__")
    if unknown:
        raise ValueError(
            f"{cls.__name__}: unknown key {unknown[0]!r} (known keys: {', '.join(sorted(names))})"
        )
    hints = _field_types(cls)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key == "__type__":
            continue
        f = names[key]
        hint = hints.get(key)
        if isinstance(hint, type) and dataclasses.is_dataclass(hint) and isinstance(value, dict):
            value = from_dict(hint, value)
        elif isinstance(value, list):
            default = f.default if f.default is not dataclasses.MISSING else None
            if isinstance(default, np.ndarray):
                value = np.asarray(value, dtype=default.dtype)
            elif isinstance(default, tuple) or typing.get_origin(hint) is tuple:
                value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        kwargs[key] = value
    return cls(**kwargs)


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[Any]], None], *, binary: bool = False) -> Path:
    """Write a file atomically: ``write(fh)`` fills a temporary file in the same folder, then it is renamed.

    A reader sees either the old file or the new one, never a partial write,
    and a run stopped mid-write leaves no truncated file. Returns the path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        fh: IO[Any]
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are meant to be read by others
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`)."""
    def write(fh: IO[Any]) -> None:
        fh.write(text)

    atomic_write(path, write)


def save_json(config: Any, path: str | os.PathLike[str]) -> None:
    """Save a dataclass (or a dict of dataclasses and plain values) as indented JSON, atomically."""
    data = to_dict(config) if dataclasses.is_dataclass(config) else _plain(config)
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def load_json(cls: type[T], path: str | os.PathLike[str]) -> T:
    """Load a dataclass saved by :func:`save_json`."""
    with open(path, encoding="utf-8") as fh:
        return from_dict(cls, json.load(fh))
