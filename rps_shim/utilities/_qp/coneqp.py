"""``cvxopt.solvers.qp`` for the certificate's problem class, without cvxopt's generic cone machinery.

The problem class is the one the official barrier certificates state::

    minimize    (1/2) x' P x + q' x
    subject to  G x <= h            (the nonnegative orthant only)

with ``P`` a cvxopt ``matrix`` or ``spmatrix``, ``G`` a dense cvxopt
``matrix`` and no equality constraints. cvxopt's ``coneqp`` solves it with a
primal-dual interior-point method (Vandenberghe, "The CVXOPT linear and
quadratic cone program solvers", 2010): Nesterov-Todd scaling, which on the
orthant is the diagonal ``W = diag(sqrt(s ./ z))``; an affine predictor and a
Mehrotra-corrected combined step with ``sigma = (1 - alpha + ...)^3``; step
``min(1, 0.99 / t)`` to the boundary; the KKT systems reduced to
``(P + G' W^-2 G) dx = r`` and solved by Cholesky (its ``'chol2'`` solver).

:func:`qp` runs that method for this one cone, in this module's own order of
work, with every floating-point operation the one cvxopt performs: the
reductions (dot products, ``gemv``, ``syrk``, the Cholesky factor and the
triangular solves) go through cvxopt's own BLAS and LAPACK, on cvxopt
matrices, and the elementwise work (``sqrt``, products, quotients, sums,
all correctly rounded in IEEE arithmetic) through numpy views of the same
buffers. The answer, the status and the iteration count are then cvxopt's
bit for bit, at about a fifth of its time (the Python around cvxopt's BLAS
calls is most of its cost on problems of this size).

Where the method here is not known to retrace cvxopt's, :func:`qp` calls
``cvxopt.solvers.qp`` itself: options it does not model (``show_progress``,
``debug``, ``kktreg``, unknown keys, values cvxopt would reject), equality
constraints, a sparse ``G``, a custom solver or starting point, a singular
factorisation, a non-finite number, and every status other than
``'optimal'`` (cvxopt's ``'unknown'`` after ``maxiters``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["MODELLED_OPTIONS", "qp", "solve", "modelled_settings"]

#: ``cvxopt.solvers.options`` keys this module reads (others send the problem to cvxopt).
MODELLED_OPTIONS = frozenset(
    {"show_progress", "maxiters", "abstol", "reltol", "feastol", "refinement", "use_correction", "debug", "kktreg"}
)

# cvxopt's coneqp constants: the step to the boundary and the exponent of sigma.
_STEP = 0.99
_EXPON = 3


def _real(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def modelled_settings(options: Mapping[str, Any]) -> tuple[int, float, float, float, int, bool] | None:
    """``(maxiters, abstol, reltol, feastol, refinement, correction)`` read from cvxopt ``options``.

    None when :func:`solve` cannot retrace cvxopt under these options: a key
    it does not model, ``show_progress`` / ``debug`` true, ``kktreg`` set, or
    a value cvxopt would reject (cvxopt then raises its own error).
    Defaults are cvxopt's (``maxiters`` 100, ``abstol`` 1e-7, ``reltol``
    1e-6, ``feastol`` 1e-7, no refinement on the orthant, correction on).
    """
    if any(k not in MODELLED_OPTIONS for k in options):
        return None
    if options.get("show_progress", True) or options.get("debug", False):
        return None
    if options.get("kktreg", None) is not None:
        return None
    maxiters = options.get("maxiters", 100)
    abstol = options.get("abstol", 1e-7)
    reltol = options.get("reltol", 1e-6)
    feastol = options.get("feastol", 1e-7)
    refinement = options.get("refinement", 0)
    correction = options.get("use_correction", True)
    if not (isinstance(maxiters, int) and not isinstance(maxiters, bool) and maxiters >= 1):
        return None
    if not (_real(abstol) and _real(reltol) and _real(feastol)) or feastol <= 0 or (reltol <= 0 and abstol <= 0):
        return None
    if not (isinstance(refinement, int) and not isinstance(refinement, bool) and refinement >= 0):
        return None
    if not isinstance(correction, bool):
        return None
    return maxiters, float(abstol), float(reltol), float(feastol), refinement, correction


def qp(P: Any, q: Any, G: Any = None, h: Any = None, A: Any = None, b: Any = None, **kwargs: Any) -> dict:
    """Drop-in for ``cvxopt.solvers.qp(P, q, G, h, A, b, ...)``: :func:`solve` where it applies, else cvxopt.

    Parameters
    ----------
    P, q, G, h, A, b
        As for ``cvxopt.solvers.qp``. The fast path needs ``A`` and ``b``
        None, dense ``G`` and no other keyword than ``options``.
    **kwargs
        Passed to cvxopt unchanged (``solver``, ``kktsolver``, ``initvals``,
        ``options``); any of them but ``options`` sends the call to cvxopt.

    Returns
    -------
    dict
        cvxopt's result dictionary: ``'x'``, ``'s'``, ``'z'``, ``'y'`` (cvxopt
        matrices), ``'status'``, ``'iterations'`` and the gap, cost,
        infeasibility and slack statistics.
    """
    from cvxopt import solvers

    if A is None and b is None and set(kwargs) <= {"options"}:
        options = kwargs.get("options", solvers.options)
        sol = solve(P, q, G, h, options)
        if sol is not None:
            return sol
    return solvers.qp(P, q, G, h, A, b, **kwargs)


def _vec(m: Any) -> np.ndarray:
    """A writable 1-D numpy view of a one-column cvxopt matrix (no copy)."""
    return np.asarray(m).reshape(-1)


def _shapes_ok(P: Any, q: Any, G: Any, h: Any) -> bool:
    from cvxopt import matrix, spmatrix

    if type(q) is not matrix or q.typecode != "d" or q.size[1] != 1 or q.size[0] < 1:
        return False
    n = q.size[0]
    if type(P) not in (matrix, spmatrix) or P.typecode != "d" or P.size != (n, n):
        return False
    if type(G) is not matrix or G.typecode != "d" or G.size[1] != n:
        return False
    return type(h) is matrix and h.typecode == "d" and h.size == (G.size[0], 1) and h.size[0] >= 1


def solve(P: Any, q: Any, G: Any, h: Any, options: Mapping[str, Any]) -> dict | None:
    """cvxopt's ``coneqp`` on ``min (1/2) x'Px + q'x  s.t.  Gx <= h``, or None where it may not retrace it.

    Parameters
    ----------
    P : cvxopt.matrix or cvxopt.spmatrix, shape (n, n)
        Symmetric (only its lower triangle is read, as by cvxopt).
    q : cvxopt.matrix, shape (n, 1)
    G : cvxopt.matrix, shape (m, n)
        Dense, ``m >= 1`` rows.
    h : cvxopt.matrix, shape (m, 1)
    options : mapping
        cvxopt's options (usually ``cvxopt.solvers.options``), see
        :func:`modelled_settings`.

    Returns
    -------
    dict or None
        The dictionary ``cvxopt.solvers.qp`` returns, when the status is
        ``'optimal'`` and every number is finite; None otherwise (inputs,
        options or a factorisation this module does not model, a non-finite
        value, ``maxiters`` reached): the caller then runs cvxopt.
    """
    settings = modelled_settings(options)
    if settings is None or not _shapes_ok(P, q, G, h):
        return None
    if not (np.isfinite(np.asarray(G)).all() and np.isfinite(_vec(q)).all() and np.isfinite(_vec(h)).all()):
        return None
    if type(P).__name__ == "matrix" and not np.isfinite(np.asarray(P)).all():
        return None
    try:
        sol = _interior_point(P, q, G, h, *settings)
    except ArithmeticError:  # a factorisation that is not positive definite: cvxopt's own branches
        return None
    if sol is None:
        return None
    for key in ("x", "s", "z"):
        if not np.isfinite(_vec(sol[key])).all():
            return None
    return sol


class _Kkt:
    """The reduced KKT system of one scaling: ``S = P + G' W^-2 G`` factored, and its solve.

    ``solve(x, z)`` overwrites ``x`` with ``dx`` and ``z`` with ``W dz`` for
    the system ``P dx + G' dz = x``, ``G dx - W^2 dz = z`` (cvxopt's f3).
    """

    def __init__(self, P: Any, G: Any) -> None:
        from cvxopt import matrix

        m, n = G.size
        self.P, self.G = P, G
        self.Gs = matrix(0.0, (m, n))
        self.S = matrix(0.0, (n, n))
        self.vG = np.asarray(G)
        self.vGs = np.asarray(self.Gs)

    def factor(self, di: np.ndarray) -> None:
        """Scale the rows of ``G`` by ``di`` (= ``1 / d``), form ``S`` and factor it (ArithmeticError if singular)."""
        from cvxopt import base, lapack

        np.multiply(di[:, None], self.vG, out=self.vGs)
        base.syrk(self.Gs, self.S, trans="T")
        self.S += self.P
        lapack.potrf(self.S)
        self.di = di

    def solve(self, x: Any, z: Any, vz: np.ndarray) -> None:
        from cvxopt import base, blas

        vz *= self.di
        base.gemv(self.Gs, z, x, trans="T", beta=1.0)
        blas.trsv(self.S, x)
        blas.trsv(self.S, x, trans="T")
        base.gemv(self.Gs, x, z, beta=-1.0)


def _interior_point(P: Any, q: Any, G: Any, h: Any, maxiters: int, abstol: float, reltol: float, feastol: float,
                    refinement: int, correction: bool) -> dict | None:
    """The method itself (inputs checked by :func:`solve`); None where cvxopt would not return ``'optimal'``."""
    from cvxopt import base, blas, matrix

    m, n = G.size
    dot, axpy, gemv = blas.dot, blas.axpy, base.gemv

    def new(size: int) -> tuple[Any, np.ndarray]:
        c = matrix(0.0, (size, 1))
        return c, _vec(c)

    resx0 = max(1.0, math.sqrt(dot(q, q)))
    resz0 = max(1.0, math.sqrt(dot(h, h)))

    kkt = _Kkt(P, G)
    kkt.factor(np.ones(m))

    # Starting point: the least-squares x of the identity scaling, s and z shifted into the orthant.
    x, vx = new(n)
    vx[:] = _vec(q)
    vx *= -1.0
    z, vz = new(m)
    vz[:] = _vec(h)
    kkt.solve(x, z, vz)
    s, vs = new(m)
    np.negative(vz, out=vs)
    for c, v in ((s, vs), (z, vz)):
        norm = math.sqrt(dot(c, c))
        t = -float(v.min())
        if t >= -1e-8 * max(norm, 1.0):
            v += 1.0 + t

    rx, vrx = new(n)
    rz, vrz = new(m)
    dx, vdx = new(n)
    dz, vdz = new(m)
    ds, vds = new(m)
    lmbda, vl = new(m)
    vlsq = np.empty(m)
    w3 = np.empty(m)  # ds o dz of the predictor (Mehrotra's correction)
    d: Any = None
    di: Any = None
    vd = np.empty(m)
    # Refinement: the right-hand sides kept before a solve, and the residual / correction vectors.
    kept = (np.empty(n), np.empty(m), np.empty(m))
    corr = (new(n), new(m), new(m))
    gap = dot(s, z)

    for iters in range(maxiters + 1):
        vrx[:] = _vec(q)
        base.symv(P, x, rx, beta=1.0)
        f0 = 0.5 * (dot(x, rx) + dot(x, q))
        gemv(G, z, rx, trans="T", beta=1.0)
        resx = math.sqrt(dot(rx, rx))
        vrz[:] = vs
        vrz -= _vec(h)
        gemv(G, x, rz, beta=1.0)
        resz = math.sqrt(dot(rz, rz))
        pcost = f0
        dcost = f0 + 0.0 + dot(z, rz) - gap
        if pcost < 0.0:
            relgap: float | None = gap / -pcost
        elif dcost > 0.0:
            relgap = gap / dcost
        else:
            relgap = None
        pres = max(0.0, resz / resz0)
        dres = resx / resx0
        if iters == maxiters:
            return None  # cvxopt's 'unknown', converged or not: the caller reruns cvxopt for it
        if pres <= feastol and dres <= feastol and (gap <= abstol or (relgap is not None and relgap <= reltol)):
            return _result(x, s, z, gap, relgap, pcost, dcost, pres, dres, iters)

        if iters == 0:
            # Nesterov-Todd scaling of the orthant: d = sqrt(s / z), lambda = sqrt(s z).
            d = matrix(np.sqrt(vs / vz))
            vd = _vec(d)
            di = d ** -1  # cvxopt's own elementwise power (libm pow), not 1 / d
            np.sqrt(vs * vz, out=vl)
        np.multiply(vl, vl, out=vlsq)
        vdi = _vec(di)
        kkt.factor(vdi)

        mu = gap / m
        sigma = eta = 0.0
        step = 1.0
        for i in (0, 1):
            # Complementarity right-hand side: -lambda o lambda (- predictor's ds o dz) + sigma mu.
            if correction and i == 1:
                np.negative(w3, out=vds)
                vds -= vlsq
            else:
                np.negative(vlsq, out=vds)
            vds += sigma * mu
            np.multiply(vrx, -1.0 + eta, out=vdx)
            np.multiply(vrz, -1.0 + eta, out=vdz)
            if refinement:
                for keep, v in zip(kept, (vdx, vdz, vds)):
                    keep[:] = v
            _newton(kkt, vl, vd, dx, vdx, dz, vdz, vds)
            for _ in range(refinement):
                (cx, vcx), (cz, vcz), (_, vcs) = corr
                vcx[:] = kept[0]
                vcz[:] = kept[1]
                vcs[:] = kept[2]
                _residual(P, G, dx, vdz, vds, vl, vd, vdi, cx, cz, vcz, vcs)
                _newton(kkt, vl, vd, cx, vcx, cz, vcz, vcs)
                vdx += vcx
                vdz += vcz
                vds += vcs
            dsdz = dot(ds, dz)
            if correction and i == 0:
                np.multiply(vds, vdz, out=w3)
            vds /= vl
            vdz /= vl
            t = max([0.0, -float(vds.min()), -float(vdz.min())])
            if t == 0:
                step = 1.0
            elif i == 0:
                step = min(1.0, 1.0 / t)
            else:
                step = min(1.0, _STEP / t)
            if i == 0:
                sigma = min(1.0, max(0.0, 1.0 - step + dsdz / gap * step**2)) ** _EXPON
                eta = 0.0

        axpy(dx, x, alpha=step)
        # The new iterates in the current scaling, then the scaling updated to them.
        vds *= step
        vdz *= step
        vds += 1.0
        vdz += 1.0
        vds *= vl
        vdz *= vl
        np.sqrt(vds, out=vds)
        np.sqrt(vdz, out=vdz)
        vd *= vds
        vd /= vdz
        di = d ** -1
        np.multiply(vds, vdz, out=vl)
        np.multiply(vd, vl, out=vs)
        np.multiply(_vec(di), vl, out=vz)
        gap = dot(lmbda, lmbda)
    return None  # not reached: the loop returns at iters == maxiters


def _newton(kkt: _Kkt, vl: np.ndarray, vd: np.ndarray, x: Any, vx: np.ndarray, z: Any, vz: np.ndarray,
            vs: np.ndarray) -> None:
    """One Newton solve without refinement (cvxopt's f4_no_ir), in place on ``(x, z, s)``.

    Solves ``P ux + G' W^-1 uz = bx``, ``G ux + W' us = bz``,
    ``lambda o (uz + us) = bs``: ``us = bs ./ lambda`` first, then the
    reduced system, then ``us -= uz``.
    """
    vs /= vl
    vz -= vd * vs
    kkt.solve(x, z, vz)
    vs -= vz


def _residual(P: Any, G: Any, ux: Any, vuz: np.ndarray, vus: np.ndarray, vl: np.ndarray, vd: np.ndarray,
              vdi: np.ndarray, rx: Any, rz: Any, vrz: np.ndarray, vrs: np.ndarray) -> None:
    """Subtract the Newton operator at ``(ux, uz, us)`` from the right-hand sides ``(rx, rz, rs)`` (refinement)."""
    from cvxopt import base, matrix

    base.symv(P, ux, rx, alpha=-1.0, beta=1.0)
    base.gemv(G, matrix(vuz * vdi), rx, alpha=-1.0, beta=1.0, trans="T")
    base.gemv(G, ux, rz, alpha=-1.0, beta=1.0)
    vrz -= vus * vd
    vrs -= vl * (vus + vuz)


def _result(x: Any, s: Any, z: Any, gap: float, relgap: float | None, pcost: float, dcost: float, pres: float,
            dres: float, iters: int) -> dict:
    """cvxopt's result dictionary of an optimal solve."""
    from cvxopt import matrix

    return {
        "x": x, "y": matrix(0.0, (0, 1)), "s": s, "z": z, "status": "optimal",
        "gap": gap, "relative gap": relgap, "primal objective": pcost, "dual objective": dcost,
        "primal infeasibility": pres, "dual infeasibility": dres,
        "primal slack": float(_vec(s).min()), "dual slack": float(_vec(z).min()), "iterations": iters,
    }
