"""Argument checks of :mod:`rps` that raise :class:`rps.errors.ArgumentError`.

The official simulator checks with ``assert`` (gone under ``python -O``); these
checks are explicit ``raise`` statements, and every message names the
argument, what was expected and what came, e.g.
``poses: expected an ndarray of shape (3, N), got ndarray of shape (2, 4) and dtype float64``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from rps.errors import ArgumentError

__all__ = [
    "describe",
    "check_bool",
    "check_int",
    "check_real",
    "check_array",
    "check_ids",
    "check_obstacles",
    "check_factory_number",
    "check_real_number",
    "check_matrix",
    "wrap_angle",
]


def describe(value: Any) -> str:
    """Short description of ``value`` for error messages (type, and shape/dtype for arrays)."""
    if isinstance(value, np.ndarray):
        return f"ndarray of shape {value.shape} and dtype {value.dtype}"
    text = f"{type(value).__name__} {value!r}"
    return text if len(text) <= 120 else text[:117] + "..."


def check_bool(name: str, value: Any) -> bool:
    """Return ``value`` as a Python bool; accept ``bool`` and ``numpy.bool_`` only (not 0/1)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ArgumentError(f"{name}: expected a bool, got {describe(value)}")
    return bool(value)


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as an int in ``[low, high]``; bools and floats are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ArgumentError(f"{name}: expected an int, got {describe(value)}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        lo = "-inf" if low is None else str(low)
        hi = "inf" if high is None else str(high)
        raise ArgumentError(f"{name}: expected an int in [{lo}, {hi}], got {value}")
    return value


def check_real(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    strict_low: bool = False,
) -> float:
    """Return ``value`` as a finite float in ``[low, high]`` (``(low, high]`` with ``strict_low``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ArgumentError(f"{name}: expected a real number, got {describe(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise ArgumentError(f"{name}: expected a finite real number, got {value}")
    if low is not None and (value < low or (strict_low and value == low)):
        op = ">" if strict_low else ">="
        raise ArgumentError(f"{name}: expected a real number {op} {low}, got {value}")
    if high is not None and value > high:
        raise ArgumentError(f"{name}: expected a real number <= {high}, got {value}")
    return value


def _shape_text(shape: Sequence[int | None], names: Sequence[str]) -> str:
    parts = [str(s) if s is not None else n for s, n in zip(shape, names, strict=False)]
    return "(" + ", ".join(parts) + (",)" if len(parts) == 1 else ")")


def check_array(
    name: str,
    value: Any,
    shape: Sequence[int | None],
    *,
    dim_names: Sequence[str] | None = None,
    finite: bool = True,
    allow_lists: bool = False,
) -> np.ndarray:
    """Return ``value`` as a float64 ndarray of ``shape`` (``None`` matches any length).

    Parameters
    ----------
    name : str
        Argument name used in the message.
    value : Any
        The argument. Must be an ``ndarray`` of a real (bool excluded) dtype,
        or, with ``allow_lists``, a nested list/tuple of numbers.
    shape : sequence of int or None
        Expected shape; ``None`` entries accept any length.
    dim_names : sequence of str, optional
        Names printed for the ``None`` entries (default ``N``, ``M``, ...).
    finite : bool
        Refuse NaN and infinity.

    Returns
    -------
    numpy.ndarray
        A float64 array (a copy when a conversion was needed, else the input).
    """
    # Fast path (every step calls this several times): a real ndarray of the right shape.
    if (
        isinstance(value, np.ndarray)
        and value.dtype.kind in "iuf"
        and value.ndim == len(shape)
        and all(s is None or s == d for s, d in zip(shape, value.shape, strict=False))
    ):
        arr = value if value.dtype == np.float64 else value.astype(np.float64)
        if not finite or np.isfinite(arr).all():
            return arr
    if dim_names is None:
        dim_names = ["N", "M", "K", "L"][: len(shape)]
    expected = f"an ndarray of shape {_shape_text(shape, dim_names)}"
    if not isinstance(value, np.ndarray):
        if allow_lists and isinstance(value, (list, tuple)):
            try:
                value = np.asarray(value)
            except (ValueError, TypeError):
                raise ArgumentError(f"{name}: expected {expected}, got a ragged {type(value).__name__}") from None
        else:
            raise ArgumentError(f"{name}: expected {expected}, got {describe(value)}")
    if value.dtype.kind not in "iuf":
        raise ArgumentError(f"{name}: expected {expected} of real numbers, got {describe(value)}")
    if value.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, value.shape, strict=False)):
        raise ArgumentError(f"{name}: expected {expected}, got {describe(value)}")
    arr = value.astype(np.float64, copy=False)
    if finite and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ArgumentError(
            f"{name}: expected finite values, got {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
        )
    return arr


def check_ids(name: str, value: Any, n_robots: int) -> np.ndarray:
    """Return robot indices as a 1-D int array; each in ``0..n_robots-1``, no repeats.

    Accepts an int, a sequence of ints or an integer ndarray (of any shape
    with one non-trivial axis, e.g. ``np.arange(N)`` or ``[[0, 1, 2]]``).
    """
    if isinstance(value, (bool, np.bool_)):
        raise ArgumentError(f"{name}: expected robot indices (ints), got {describe(value)}")
    if isinstance(value, numbers.Integral):
        arr = np.array([int(value)])
    else:
        if isinstance(value, (list, tuple, range)):
            try:
                arr = np.asarray(value)
            except (ValueError, TypeError):
                raise ArgumentError(f"{name}: expected robot indices (ints), got a ragged sequence") from None
            if arr.size == 0:
                arr = arr.astype(np.int64)
        elif isinstance(value, np.ndarray):
            arr = value
        else:
            raise ArgumentError(f"{name}: expected robot indices (ints), got {describe(value)}")
        if arr.dtype.kind not in "iu":
            raise ArgumentError(f"{name}: expected integer robot indices, got {describe(arr)}")
        if sum(d != 1 for d in arr.shape) > 1:
            raise ArgumentError(f"{name}: expected a 1-D sequence of robot indices, got {describe(arr)}")
        arr = arr.reshape(-1).astype(np.int64)
    if arr.size and (arr.min() < 0 or arr.max() >= n_robots):
        bad = int(arr[(arr < 0) | (arr >= n_robots)][0])
        raise ArgumentError(f"{name}: expected robot indices in 0..{n_robots - 1}, got {bad}")
    if np.unique(arr).size != arr.size:
        raise ArgumentError(f"{name}: expected distinct robot indices, got {arr.tolist()}")
    return arr


def check_obstacles(name: str, value: Any) -> np.ndarray:
    """Return line-segment obstacles as a float64 ``(M, 2, 2)`` array (start ``[k, 0]``, end ``[k, 1]``).

    ``None`` and empty arrays give an ``(0, 2, 2)`` array.
    """
    if value is None:
        return np.zeros((0, 2, 2))
    if isinstance(value, np.ndarray) and value.size == 0 and value.dtype.kind in "iuf":
        return np.zeros((0, 2, 2))
    return check_array(name, value, (None, 2, 2), dim_names=("M",), allow_lists=False).copy()


def check_factory_number(name: str, value: Any, *, strict: bool) -> float:
    """The official factories' test: an ``int`` or ``float`` (bools and ``np.float64`` included) ``> 0`` or ``>= 0``."""
    ok = isinstance(value, (int, float)) and (value > 0 if strict else value >= 0)
    if not ok:
        op = ">" if strict else ">="
        raise ArgumentError(f"{name}: expected an int or float {op} 0, got {describe(value)}")
    return float(value)


def check_real_number(name: str, value: Any) -> float:
    """A real number (inf included: the official uses such parameters in comparisons and products only)."""
    if not isinstance(value, numbers.Real):
        raise ArgumentError(f"{name}: expected a real number, got {describe(value)}")
    return float(value)


def check_matrix(name: str, value: Any, rows: int | None = None, *, min_rows: int | None = None) -> np.ndarray:
    """``value`` as a float64 2-D array with ``rows`` rows (or at least ``min_rows``); any number of columns.

    Like the official (which reads ``.shape`` and indexes), only ndarrays are
    taken; real and bool dtypes are converted, non-finite values pass through.
    """
    if not isinstance(value, np.ndarray) or value.ndim != 2 or value.dtype.kind not in "biuf":
        want = f"({rows}, N)" if rows is not None else f"(>= {min_rows}, N)"
        raise ArgumentError(f"{name}: expected a real ndarray of shape {want}, got {describe(value)}")
    if (rows is not None and value.shape[0] != rows) or (min_rows is not None and value.shape[0] < min_rows):
        want = f"({rows}, N)" if rows is not None else f"(>= {min_rows}, N)"
        raise ArgumentError(f"{name}: expected an ndarray of shape {want}, got {describe(value)}")
    return value if value.dtype == np.float64 else value.astype(np.float64)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi] the official way (``arctan2`` of sine and cosine)."""
    return np.arctan2(np.sin(angle), np.cos(angle))
