"""Compiled kernels a host lends to a script's teams; nothing is lent on the testbed.

A script's :class:`~resilient.method.team.Team` runs the method in numpy,
which is all the testbed has. A host with a compiled kernel that gives the
same numbers, bit for bit, may install it here before the script starts
(``resilient run`` does when numba is installed: the DoA rows of
:mod:`resilient.simulation.doa_numba`, built ahead of time); every team
built afterwards uses it. The script is not edited and its log does not change: the kernel is a
backend chosen by the host, not part of the method.

This module runs on the testbed: standard library only, no state until a
host calls :func:`install_doa_rows`.
"""

from __future__ import annotations

from .detection.doa import DoaRows

__all__ = ["doa_rows", "install_doa_rows"]

_lent: dict[str, DoaRows | None] = {"doa_rows": None}


def install_doa_rows(rows: DoaRows | None) -> None:
    """Lend ``rows`` (the ``rows=`` of :func:`~resilient.method.detection.doa.doa_evidence`) to teams built from now on.

    Parameters
    ----------
    rows : callable or None
        An implementation of :data:`~resilient.method.detection.doa.DoaRows`
        that gives the numpy search's numbers bit for bit; None returns the
        teams built from now on to the numpy search.
    """
    if rows is not None and not callable(rows):
        raise TypeError(f"rows: expected a DoaRows callable or None, got {type(rows).__name__}")
    _lent["doa_rows"] = rows


def doa_rows() -> DoaRows | None:
    """The DoA rows lent by the host, or None (the method's numpy search)."""
    return _lent["doa_rows"]
