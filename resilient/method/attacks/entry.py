"""What every schedule entry has: its target robots and its window (checked once, for every kind of attack).

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..validation import check_int, check_real

__all__ = ["check_targets", "check_window"]


def check_targets(value: Any) -> tuple[int, ...]:
    """Return ``value`` as a tuple of distinct 0-based robot indices (an int is one target).

    Raises
    ------
    TypeError, ValueError
        Naming ``targets``.
    """
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        value = (value,)
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(f"targets: expected a sequence of 0-based robot indices, got {type(value).__name__} {value!r}")
    out = tuple(check_int(f"targets[{i}]", t, low=0) for i, t in enumerate(value))
    if len(set(out)) != len(out):
        raise ValueError(f"targets: expected distinct robot indices, got {out}")
    return out


def check_window(start_s: Any, end_s: Any) -> tuple[float, float | None]:
    """Return the window ``(start_s, end_s)`` in s, ``end_s`` None for an open end, checked.

    Raises
    ------
    TypeError, ValueError
        Naming ``start_s`` or ``end_s``.
    """
    start = check_real("start_s", start_s, low=0.0)
    if end_s is None:
        return start, None
    end = check_real("end_s", end_s, low=0.0)
    if end <= start:
        raise ValueError(f"end_s: expected a time after start_s = {start} s (or None), got {end}")
    return start, end
