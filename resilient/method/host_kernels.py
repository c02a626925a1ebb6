"""Kernels a host lends to a script's teams; nothing is lent on the testbed.

A script's :class:`~resilient.method.team.Team` runs the method in numpy
(and scipy, for the steady-state filter), which is all the testbed has. A
host with a faster kernel that gives the same numbers, bit for bit, may
install it here before the script starts; every team built afterwards uses
it. ``resilient run`` lends two:

* the DoA rows of :mod:`resilient.simulation.doa_numba`, built ahead of time
  (when numba is installed);
* the filter's Riccati equation solved by scipy and remembered on disk
  (:mod:`resilient.simulation.dare_memo`), so that a run whose model was
  solved before does not import ``scipy.linalg`` (about 0.2-0.3 s).

The script is not edited and its log does not change: a kernel is a backend
chosen by the host, not part of the method.

This module runs on the testbed: standard library only, no state until a
host installs something.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .detection.doa import DoaRows

__all__ = ["DareSolver", "doa_rows", "install_doa_rows", "dare_solver", "install_dare_solver"]

#: ``solve(a, b, q, r) -> x``: the stabilising solution of the discrete algebraic Riccati equation, the
#: numbers of ``scipy.linalg.solve_discrete_are(a, b, q, r)`` bit for bit (all arrays float64).
DareSolver = Callable[[Any, Any, Any, Any], Any]

_lent: dict[str, Any] = {"doa_rows": None, "dare": None}


def _install(name: str, what: str, kernel: Any) -> None:
    if kernel is not None and not callable(kernel):
        raise TypeError(f"{name}: expected a {what} callable or None, got {type(kernel).__name__}")


def install_doa_rows(rows: DoaRows | None) -> None:
    """Lend ``rows`` (the ``rows=`` of :func:`~resilient.method.detection.doa.doa_evidence`) to teams built from now on.

    Parameters
    ----------
    rows : callable or None
        An implementation of :data:`~resilient.method.detection.doa.DoaRows`
        that gives the numpy search's numbers bit for bit; None returns the
        teams built from now on to the numpy search.
    """
    _install("rows", "DoaRows", rows)
    _lent["doa_rows"] = rows


def doa_rows() -> DoaRows | None:
    """The DoA rows lent by the host, or None (the method's numpy search)."""
    return _lent["doa_rows"]


def install_dare_solver(solve: DareSolver | None) -> None:
    """Lend ``solve`` (a :data:`DareSolver`) to the steady-state filters computed from now on.

    Parameters
    ----------
    solve : callable or None
        Gives ``scipy.linalg.solve_discrete_are``'s numbers bit for bit (a
        memo of them); None returns to scipy.

    Notes
    -----
    :meth:`resilient.method.model.LTIModel.steady_state` is cached per model
    in a process: a model solved before the call keeps its solution (the
    same numbers either way).
    """
    _install("solve", "DareSolver", solve)
    _lent["dare"] = solve


def dare_solver() -> DareSolver | None:
    """The Riccati solver lent by the host, or None (scipy's)."""
    return _lent["dare"]
