"""User-defined attacks in a sweep: import ``module:Name`` or ``path/to/file.py:Name`` and check the protocol.

Part of :mod:`resilient.sweep`. ``Name`` is a subclass of
:class:`resilient.method.attacks.custom.LinkAttack` (a dataclass; the sweep
makes it with ``Name()``, so every field needs a default) or an instance of
one. ``module`` is imported from ``sys.path``; a path is loaded as a module of
its own (a relative path from the working directory). Each process resolves a
spec once (:func:`load_user_attack` caches it), so worker processes and Dask
workers import it themselves: only the spec travels with a task.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

from resilient.method.attacks.custom import LinkAttack, check_link_attack

from .grid import is_user_spec

__all__ = ["UserAttackError", "load_user_attack"]


class UserAttackError(ValueError):
    """A user-defined attack's spec cannot be imported or does not follow the protocol (the spec named)."""


def _module_from_path(path: Path, spec: str) -> Any:
    if not path.is_file():
        raise UserAttackError(f"{spec!r}: no such file {path}")
    digest = hashlib.sha256(str(path.resolve()).encode("utf-8")).hexdigest()[:12]
    name = f"resilient_user_attack_{path.stem}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    loader_spec = importlib.util.spec_from_file_location(name, path)
    if loader_spec is None or loader_spec.loader is None:  # pragma: no cover - a .py file always has one
        raise UserAttackError(f"{spec!r}: cannot load {path} as a Python module")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[name] = module  # dataclasses and pickling look the module up by name
    try:
        loader_spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise UserAttackError(f"{spec!r}: importing {path} failed: {type(exc).__name__}: {exc}") from exc
    return module


@functools.cache
def load_user_attack(spec: str) -> LinkAttack:
    """The attack a spec names: ``Name()`` for a class, the object itself for an instance.

    Raises
    ------
    UserAttackError
        The spec is malformed, its module cannot be imported, ``Name`` is missing, cannot be made
        with ``Name()``, or does not follow the protocol of
        :class:`resilient.method.attacks.custom.LinkAttack`; the message names the spec.
    """
    if not is_user_spec(spec):
        raise UserAttackError(f"{spec!r}: expected 'module:Name' or 'path/to/file.py:Name'")
    where, name = spec.rsplit(":", 1)
    if where.endswith(".py"):
        module = _module_from_path(Path(where), spec)
    else:
        try:
            module = importlib.import_module(where)
        except Exception as exc:
            raise UserAttackError(
                f"{spec!r}: cannot import the module {where!r} from sys.path ({type(exc).__name__}: {exc}); "
                "put its folder on PYTHONPATH or give the file's path, path/to/file.py:Name"
            ) from exc
    if not hasattr(module, name):
        raise UserAttackError(f"{spec!r}: the module {where!r} has no attribute {name!r}")
    obj = getattr(module, name)
    if isinstance(obj, type):
        if not issubclass(obj, LinkAttack):
            raise UserAttackError(
                f"{spec!r}: {name} is not a subclass of resilient.method.attacks.custom.LinkAttack (the protocol)"
            )
        try:
            obj = obj()
        except TypeError as exc:
            raise UserAttackError(f"{spec!r}: the sweep makes it with {name}(), which failed: {exc}") from exc
    try:
        return check_link_attack(spec, obj)
    except (TypeError, ValueError) as exc:
        raise UserAttackError(str(exc)) from exc
