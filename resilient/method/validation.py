"""Argument checks shared by every public function of :mod:`resilient`.

Each check raises :class:`TypeError` or :class:`ValueError` with a message that
names the argument, says what was expected and what came. Nothing is coerced
silently: integer arrays are accepted where floats are expected (that is a
widening, not a loss), but strings, objects, NaN and wrong shapes are refused.

This module runs on the testbed, so it uses only the standard library and numpy.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "as_float_array",
    "check_bool",
    "check_int",
    "check_real",
    "check_probability",
    "check_generator",
    "check_choice",
    "check_interval",
]


def _describe(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"ndarray of shape {value.shape} and dtype {value.dtype}"
    return f"{type(value).__name__} {value!r}"[:200]


def as_float_array(
    name: str,
    value: Any,
    *,
    shape: Sequence[int | None] | None = None,
    ndim: int | None = None,
    min_ndim: int | None = None,
    trailing: Sequence[int | None] | None = None,
    finite: bool = True,
) -> np.ndarray:
    """Return ``value`` as a float64 array after checking it.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : array_like
        A real numeric array (bool, int or float dtype); lists are accepted.
    shape : sequence of int or None, optional
        Exact shape; ``None`` entries match any length.
    ndim, min_ndim : int, optional
        Exact or minimum number of dimensions.
    trailing : sequence of int or None, optional
        Required trailing dimensions (for arrays with optional leading batch
        axes, e.g. ``(None, 2)`` for ``(..., N, 2)``).
    finite : bool
        Refuse NaN and infinities.

    Raises
    ------
    TypeError
        If ``value`` is not numeric.
    ValueError
        If the shape is wrong or values are not finite.
    """
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name}: expected a real numeric array, got {_describe(value)}")
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected a real numeric array, got {_describe(value)}")
    arr = arr.astype(np.float64, copy=False)
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name}: expected {ndim} dimensions, got shape {arr.shape}")
    if min_ndim is not None and arr.ndim < min_ndim:
        raise ValueError(f"{name}: expected at least {min_ndim} dimensions, got shape {arr.shape}")
    if shape is not None and arr.shape != tuple(shape):  # the exact match first: the per-step call's case
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=False)):
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if trailing is not None:
        t = len(trailing)
        if arr.ndim < t or any(s is not None and s != a for s, a in zip(trailing, arr.shape[-t:], strict=False)):
            want = "(..., " + ", ".join("any" if s is None else str(s) for s in trailing) + ")"
            raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if finite and not np.isfinite(arr).all():  # the method: np.all's dispatch costs more than the test
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: expected finite values, got {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}")
    return arr


def check_bool(name: str, value: Any) -> bool:
    """Return ``value`` if it is a bool (numpy bools included), else raise TypeError."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise TypeError(f"{name}: expected a bool, got {_describe(value)}")


def check_int(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as int if it is an integer in ``[low, high]`` (bools refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected an int, got {_describe(value)}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name}: expected an int in [{low}, {high}], got {value}")
    return value


def check_real(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as float if it is a finite real number inside the given bounds."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a real number, got {_describe(value)}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name}: expected a finite number, got {value}")
    lo_bad = low is not None and (value <= low if low_open else value < low)
    hi_bad = high is not None and (value >= high if high_open else value > high)
    if lo_bad or hi_bad:
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ValueError(f"{name}: expected a number in {lb}{low}, {high}{hb}, got {value}")
    return value


def check_probability(name: str, value: Any) -> float:
    """Return ``value`` as float if it is a probability in [0, 1]."""
    return check_real(name, value, low=0.0, high=1.0)


def check_generator(name: str, value: Any) -> np.random.Generator:
    """Return ``value`` if it is a :class:`numpy.random.Generator` (no seeds, no legacy RandomState)."""
    if not isinstance(value, np.random.Generator):
        raise TypeError(
            f"{name}: expected a numpy.random.Generator (np.random.default_rng(seed)), got {_describe(value)}"
        )
    return value


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of the strings in ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {_describe(value)}")
    return value


def check_interval(name: str, value: Any, check: Callable[[str, Any], Any], expected: str) -> tuple[Any, Any]:
    """Return ``(low, high)`` from a pair ``value``, each end checked by ``check(name[i], end)``, ``low <= high``.

    ``expected`` says what was expected in the TypeError for anything but a pair.
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) or len(value) != 2:
        raise TypeError(f"{name}: expected {expected}, got {value!r}")
    low, high = check(f"{name}[0]", value[0]), check(f"{name}[1]", value[1])
    if high < low:
        raise ValueError(f"{name}: expected low <= high, got ({low}, {high})")
    return low, high
