"""numpy's default quantile of sorted wall times, without numpy's quantile functions.

Our addition, not in the official rps. ``np.median`` and ``np.percentile`` import ``numpy.ma`` for their NaN check
(14 ms); :meth:`rps.robotarium.Robotarium.validation_report` computes its step
statistics once at the end of every run, so it uses this instead.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["linear_quantile"]


def linear_quantile(ordered: np.ndarray, q: float) -> float:
    """``np.quantile(ordered, q)`` (the default 'linear' method) of a sorted 1-D array, the same number.

    ``ordered`` holds no NaN (wall times), so numpy's NaN check is not needed.
    """
    n = ordered.size
    virtual = (n - 1) * q
    lo = min(int(math.floor(virtual)), n - 1)
    hi = min(lo + 1, n - 1)
    a, b = float(ordered[lo]), float(ordered[hi])
    t = virtual - lo
    d = b - a
    return b - d * (1.0 - t) if t >= 0.5 else a + d * t
