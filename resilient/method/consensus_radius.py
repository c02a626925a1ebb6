"""The consensus criterion's radius: how close N robots can come, by criterion.

* ``"pairwise"`` (the paper's form, without collision avoidance): every pair
  of robots within 0.4 m (:data:`~resilient.method.constants.CONSENSUS_TOL_M`).
* ``"centroid"`` (behind the barrier certificate): every robot within a
  radius of the centroid. 16 or more robots kept 0.18 m apart cannot all lie
  within 0.4 m of their centroid, so the radius is what N honest robots
  reach behind the default certificate with boundary: measured by
  ``scripts/reachable_radius.py`` (100 settled runs per N, the 99th
  percentile of the runs that gathered plus 0.05 m, never below 0.4 m,
  non-decreasing in N; docs/results/reachable-radius.md), tabled in
  :data:`CENTROID_RADIUS_M` for N = 4..24. Fewer robots take 0.4 m; more
  than 24 (not measured) scale the 24-robot radius with the square root of
  N (the area a packing of N robots needs grows with N).

This module runs on the testbed: standard library only.
"""

from __future__ import annotations

import math

from .constants import CONSENSUS_TOL_M

__all__ = ["CENTROID_RADIUS_M", "consensus_radius"]

#: Radius of the centroid criterion per team size (m), measured 2026-12-21 (docs/results/reachable-radius.md).
CENTROID_RADIUS_M: dict[int, float] = {
    4: 0.40, 5: 0.40, 6: 0.40, 7: 0.40, 8: 0.40, 9: 0.43, 10: 0.46,
    11: 0.50, 12: 0.52, 13: 0.54, 14: 0.59, 15: 0.60, 16: 0.60, 17: 0.64,
    18: 0.66, 19: 0.66, 20: 0.67, 21: 0.73, 22: 0.73, 23: 0.76, 24: 0.78,
}


def consensus_radius(n_robots: int, criterion: str) -> float:
    """The consensus distance (m) of ``criterion`` for a team of ``n_robots``.

    Parameters
    ----------
    n_robots : int
        Team size N (>= 1).
    criterion : {"pairwise", "centroid"}

    Returns
    -------
    float
        0.4 m for ``"pairwise"``; for ``"centroid"`` the measured reachable radius (m).
    """
    if isinstance(n_robots, bool) or not isinstance(n_robots, int) or n_robots < 1:
        raise ValueError(f"n_robots: expected an int >= 1, got {n_robots!r}")
    if criterion not in ("pairwise", "centroid"):
        raise ValueError(f"criterion: expected 'pairwise' or 'centroid', got {criterion!r}")
    if criterion == "pairwise":
        return CONSENSUS_TOL_M
    if n_robots in CENTROID_RADIUS_M:
        return CENTROID_RADIUS_M[n_robots]
    largest = max(CENTROID_RADIUS_M)
    if n_robots < largest:
        return CONSENSUS_TOL_M
    return round(CENTROID_RADIUS_M[largest] * math.sqrt(n_robots / largest), 2)
