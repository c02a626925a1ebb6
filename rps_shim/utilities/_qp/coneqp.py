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
bit for bit, in about half of its time (the Python around cvxopt's BLAS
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
from cvxopt import base as _base
from cvxopt import blas as _blas
from cvxopt import lapack as _lapack
from cvxopt import matrix as _matrix
from cvxopt import solvers as _solvers
from cvxopt import spmatrix as _spmatrix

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
    if A is None and b is None and set(kwargs) <= {"options"}:
        options = kwargs.get("options", _solvers.options)
        sol = solve(P, q, G, h, options)
        if sol is not None:
            return sol
    return _solvers.qp(P, q, G, h, A, b, **kwargs)


def _vec(m: Any) -> np.ndarray:
    """A writable 1-D numpy view of a one-column cvxopt matrix (no copy)."""
    return np.asarray(m).reshape(-1)


def _shapes_ok(P: Any, q: Any, G: Any, h: Any) -> bool:
    matrix, spmatrix = _matrix, _spmatrix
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
    if type(P) is _matrix and not np.isfinite(np.asarray(P)).all():
        return None
    try:
        with np.errstate(all="ignore"):  # a non-finite value sends the problem to cvxopt (checked below)
            sol = _interior_point(P, q, G, h, *settings)
    except (ArithmeticError, ValueError):  # not positive definite, or pow's domain error: cvxopt's own branches
        return None
    if sol is None:
        return None
    for key in ("x", "s", "z"):
        if not np.isfinite(_vec(sol[key])).all():
            return None
    return sol


class _Kkt:
    """The reduced KKT system of one scaling: ``S = P + G' W^-2 G`` factored, and its solve.

    :meth:`solve` works in a stacked vector ``[x; z; ...]`` (a cvxopt
    matrix, ``x`` first): it overwrites ``x`` with ``dx`` and ``z`` with
    ``W dz`` for ``P dx + G' dz = x``, ``G dx - W^2 dz = z`` (cvxopt's f3).
    """

    def __init__(self, P: Any, G: Any) -> None:
        m, n = G.size
        self.n = n
        self.P, self.G = P, G
        self.Gs = _matrix(0.0, (m, n))
        self.S = _matrix(0.0, (n, n))
        self.vGT = np.asarray(G).T  # C-ordered (n, m) views: the row scaling broadcasts along the last axis
        self.vGsT = np.asarray(self.Gs).T
        self.vdi = np.ones(m)

    def factor(self, vdi: np.ndarray) -> None:
        """Scale the rows of ``G`` by ``vdi`` (= ``1 / d``), form ``S`` and factor it (ArithmeticError if singular)."""
        np.multiply(self.vGT, vdi, self.vGsT)
        _base.syrk(self.Gs, self.S, "L", "T")
        self.S += self.P
        _lapack.potrf(self.S)
        self.vdi = vdi

    def solve(self, u: Any, vz: np.ndarray) -> None:
        """Solve in place on ``u = [x; z; ...]``; ``vz`` is the numpy view of its ``z`` part."""
        np.multiply(vz, self.vdi, vz)
        m, n = self.Gs.size
        _base.gemv(self.Gs, u, u, "T", 1.0, 1.0, m, n, 1, 1, 0, n, 0)
        _blas.trsv(self.S, u)
        _blas.trsv(self.S, u, "L", "T")
        _base.gemv(self.Gs, u, u, "N", 1.0, -1.0, m, n, 1, 1, 0, 0, n)


class _Stack:
    """A cvxopt vector ``[x (n); z (m); s (m)]`` with numpy views of its parts (Newton directions, corrections)."""

    def __init__(self, n: int, m: int) -> None:
        self.c = _matrix(0.0, (n + 2 * m, 1))
        v = _vec(self.c)
        self.v, self.x, self.z, self.s = v, v[:n], v[n:n + m], v[n + m:]
        self.xz, self.zs = v[:n + m], v[n:]


# Long: cvxopt's coneqp iteration, operation by operation in cvxopt's order (that is what makes it
# bit-identical); split, its two dozen working vectors would pass through every piece.
def _interior_point(P: Any, q: Any, G: Any, h: Any, maxiters: int, abstol: float, reltol: float, feastol: float,
                    refinement: int, correction: bool) -> dict | None:
    """The method itself (inputs checked by :func:`solve`); None where cvxopt would not return ``'optimal'``."""
    m, n = G.size
    dot, axpy, gemv, symv, copy = _blas.dot, _blas.axpy, _base.gemv, _base.symv, _blas.copy
    neg, mul, sqrt, amin = np.negative, np.multiply, np.sqrt, np.minimum.reduce
    add, sub, div = np.add, np.subtract, np.divide
    vq, vh = _vec(q), _vec(h)

    resx0 = max(1.0, math.sqrt(dot(q, q)))
    resz0 = max(1.0, math.sqrt(dot(h, h)))

    kkt = _Kkt(P, G)
    kkt.factor(np.ones(m))

    u = _Stack(n, m)
    x, s, z = _start(kkt, u, vq, vh)
    vs, vz = _vec(s), _vec(z)

    r = _matrix(0.0, (n + m, 1))  # residuals [rx; rz]
    vr = _vec(r)
    vrx, vrz = vr[:n], vr[n:]
    lam = _matrix(0.0, (2 * m, 1))  # [lambda; lambda]: the scaled point, twice for the stacked [dz; ds]
    vl2 = _vec(lam)
    vl = vl2[:m]
    vlsq = np.empty(m)
    w3 = np.empty(m)  # ds o dz of the predictor (Mehrotra's correction)
    tmp = np.empty(m)
    d = _matrix(0.0, (m, 1))
    di = _matrix(0.0, (m, 1))
    vd, vdi = _vec(d), _vec(di)
    kept = np.empty(n + 2 * m)  # refinement: the right-hand side before the solve
    corr = _Stack(n, m) if refinement else u
    gap = dot(s, z)
    vdz, vds, vdzs, vdxz, uc = u.z, u.s, u.zs, u.xz, u.c
    Gs, trsv = kkt.Gs, _blas.trsv

    for iters in range(maxiters + 1):
        vrx[:] = vq
        symv(P, x, r, "L", 1.0, 1.0)
        f0 = 0.5 * (dot(x, r, n) + dot(x, q))
        gemv(G, z, r, "T", 1.0, 1.0)
        resx = math.sqrt(dot(r, r, n))
        np.subtract(vs, vh, vrz)
        gemv(G, x, r, "N", 1.0, 1.0, m, n, 1, 1, 0, 0, n)
        resz = math.sqrt(dot(r, r, m, 1, 1, n, n))
        pcost = f0
        dcost = f0 + 0.0 + dot(z, r, m, 1, 1, 0, n) - gap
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
            sqrt(vs / vz, vd)
            copy(d ** -1, di)  # cvxopt's own elementwise power (libm pow), not 1 / d
            sqrt(vs * vz, vl)
            vl2[m:] = vl
        mul(vl, vl, vlsq)
        kkt.factor(vdi)
        S = kkt.S

        mu = gap / m
        sigma = eta = 0.0
        step = 1.0
        for i in (0, 1):
            # Complementarity right-hand side: -lambda o lambda (- predictor's ds o dz) + sigma mu.
            if correction and i == 1:
                neg(w3, vds)
                sub(vds, vlsq, vds)
            else:
                neg(vlsq, vds)
            add(vds, sigma * mu, vds)
            mul(vr, -1.0 + eta, vdxz)
            if refinement:
                kept[:] = u.v
                _newton(kkt, vl, vd, u)
                for _ in range(refinement):
                    corr.v[:] = kept
                    _residual(P, G, u, corr, vl, vd, vdi)
                    _newton(kkt, vl, vd, corr)
                    u.v += corr.v
            else:  # _newton inlined: this is the hot loop
                div(vds, vl, vds)
                sub(vdz, mul(vd, vds, tmp), vdz)
                mul(vdz, vdi, vdz)
                gemv(Gs, uc, uc, "T", 1.0, 1.0, m, n, 1, 1, 0, n, 0)
                trsv(S, uc)
                trsv(S, uc, "L", "T")
                gemv(Gs, uc, uc, "N", 1.0, -1.0, m, n, 1, 1, 0, 0, n)
                sub(vds, vdz, vds)
            dsdz = dot(uc, uc, m, 1, 1, n + m, n)
            if correction and i == 0:
                mul(vds, vdz, w3)
            div(vdzs, vl2, vdzs)
            t = max(0.0, -float(amin(vdzs)))
            step = 1.0 if t == 0 else min(1.0, (1.0 if i == 0 else _STEP) / t)
            if i == 0:
                sigma = min(1.0, max(0.0, 1.0 - step + dsdz / gap * step**2)) ** _EXPON
                eta = 0.0

        axpy(uc, x, step, n)
        # The new iterates in the current scaling, then the scaling updated to them.
        mul(vdzs, step, vdzs)
        add(vdzs, 1.0, vdzs)
        mul(vdzs, vl2, vdzs)
        if not amin(vdzs) > 0.0:
            return None  # cvxopt's sqrt raises (domain error) or divides by zero next: its own branches
        sqrt(vdzs, vdzs)
        mul(vd, vds, vd)
        div(vd, vdz, vd)
        copy(d ** -1, di)
        mul(vds, vdz, vl)
        vl2[m:] = vl
        mul(vd, vl, vs)
        mul(vdi, vl, vz)
        gap = dot(lam, lam, m)
    return None  # not reached: the loop returns at iters == maxiters


def _start(kkt: _Kkt, u: _Stack, vq: np.ndarray, vh: np.ndarray) -> tuple[Any, Any, Any]:
    """cvxopt's starting point: ``(x, z)`` of the identity scaling, ``s = -z``, both shifted into the orthant."""
    np.negative(vq, out=u.x)
    u.z[:] = vh
    kkt.solve(u.c, u.z)
    x = _matrix(u.x)
    s = _matrix(-u.z)
    z = _matrix(u.z)
    for c in (s, z):
        v = _vec(c)
        norm = math.sqrt(_blas.dot(c, c))
        t = -float(np.minimum.reduce(v))
        if t >= -1e-8 * max(norm, 1.0):
            v += 1.0 + t
    return x, s, z


def _newton(kkt: _Kkt, vl: np.ndarray, vd: np.ndarray, u: _Stack) -> None:
    """One Newton solve without refinement (cvxopt's f4_no_ir), in place on ``u = [x; z; s]``.

    Solves ``P ux + G' W^-1 uz = bx``, ``G ux + W' us = bz``,
    ``lambda o (uz + us) = bs``: ``us = bs ./ lambda`` first, then the
    reduced system, then ``us -= uz``.
    """
    u.s /= vl
    u.z -= vd * u.s
    kkt.solve(u.c, u.z)
    u.s -= u.z


def _residual(P: Any, G: Any, u: _Stack, r: _Stack, vl: np.ndarray, vd: np.ndarray, vdi: np.ndarray) -> None:
    """Subtract the Newton operator at ``u = [ux; uz; us]`` from the right-hand side ``r`` (refinement)."""
    n = u.x.shape[0]
    _base.symv(P, u.c, r.c, "L", -1.0, 1.0)
    _base.gemv(G, _matrix(u.z * vdi), r.c, "T", -1.0, 1.0)
    _base.gemv(G, u.c, r.c, "N", -1.0, 1.0, G.size[0], n, 1, 1, 0, 0, n)
    r.z -= u.s * vd
    r.s -= vl * (u.s + u.z)


def _result(x: Any, s: Any, z: Any, gap: float, relgap: float | None, pcost: float, dcost: float, pres: float,
            dres: float, iters: int) -> dict:
    """cvxopt's result dictionary of an optimal solve."""
    return {
        "x": x, "y": _matrix(0.0, (0, 1)), "s": s, "z": z, "status": "optimal",
        "gap": gap, "relative gap": relgap, "primal objective": pcost, "dual objective": dcost,
        "primal infeasibility": pres, "dual infeasibility": dres,
        "primal slack": float(_vec(s).min()), "dual slack": float(_vec(z).min()), "iterations": iters,
    }
