"""The unicycle barrier certificate with boundary for a batch of runs (the sweep's ``--barrier`` plant).

:class:`BatchBarrier` certifies every run of a batch in one call: the unicycle
maps as elementwise numpy over the batch, then one QP per run solved by the
scalar kernel of :mod:`resilient.simulation.barrier_kernel`, in the
interpreter or compiled (:mod:`resilient.simulation.barrier_numba`; the
``fast`` extra, ``RESILIENT_KERNEL``). The QP is the one rps's
``create_uni_barrier_certificate_with_boundary()`` states (same rows, same
parameters, obstacles excepted) and the answer its exact optimum, certified
as rps certifies it; its last bits are the kernel's own, not rps's LAPACK's.

Equality rule: a run's answer is a function of its own inputs and its own
previous active set, never of the batch around it or of the path taken. The
maps are elementwise (each element's operations do not depend on its place
in the array), the kernel solves run by run, and the interpreted and the
compiled kernel perform the same IEEE operations (a self-check at first use
compares them on fixed problems; the interpreted kernel runs if they ever
differ). A failed QP behaves as rps's certificate: the checked cvxpy fallback
of :class:`rps.utilities._qp.BarrierQP` for that run, else the official
warning and zero velocity.

Host only: a script's certificate (scripts, the testbed) is rps's own.
"""

from __future__ import annotations

import functools
import logging
import warnings
from collections.abc import Callable

import numpy as np
from rps.errors import BarrierCertificateWarning
from rps.utilities._qp import BarrierQP, BarrierSpec, polygon_max_speed
from rps.utilities._qp.geometry import POLYGON_NORMALS

from . import barrier_kernel, kernels

__all__ = ["FAILED_MESSAGE", "BatchBarrier", "kernel_solver"]

#: The official warning of a failed QP (``create_uni_barrier_certificate_with_boundary``).
FAILED_MESSAGE = "create_uni_barrier_certificate_with_boundary: Safety QP failed. Commanding zero velocities."
_log = logging.getLogger(__name__)
_Solver = Callable[..., np.ndarray]


class BatchBarrier:
    """``create_uni_barrier_certificate_with_boundary()`` (rps's defaults) for ``B`` runs of ``n`` robots.

    Each run keeps its own warm start (the previous call's active rows), as
    one rps certificate per run does; :meth:`take` follows the batch's
    compactions.

    Parameters
    ----------
    batch : int
        Runs ``B``.
    n : int
        Robots per run.
    kernel : {"numpy", "numba", "auto"}, optional
        The QP kernel: interpreted (``numpy``) or compiled (``numba``); the
        same answers. Default: ``RESILIENT_KERNEL``, else ``auto``.
    safety_radius, barrier_gain, projection_distance, velocity_magnitude_limit : float
        As rps's factory: m, 1/(m^4 s), m, m/s.
    boundary_points : tuple of 4 float
        ``(x_min, x_max, y_min, y_max)``, m.
    """

    def __init__(self, batch: int, n: int, *, kernel: str | None = None, safety_radius: float = 0.12,
                 barrier_gain: float = 150.0, projection_distance: float = 0.03,
                 velocity_magnitude_limit: float = 0.2,
                 boundary_points: tuple[float, float, float, float] = (-1.6, 1.6, -1.0, 1.0)) -> None:
        self.n, self.d = n, float(projection_distance)
        self.spec = BarrierSpec(safety_radius + 2 * self.d, barrier_gain, velocity_magnitude_limit,
                                first_row_full=False, boundary=tuple(boundary_points))
        self.geo, self.limits = kernel_geometry(self.spec)
        self.normals = np.array(POLYGON_NORMALS)  # writable, as every caller's (one compiled signature)
        self.act = np.zeros((batch, 2 * n), np.int64)
        self.nact = np.zeros(batch, np.int64)
        self.solve = kernel_solver(kernels.doa_kernel(kernel))
        self._fallback: BarrierQP | None = None

    def take(self, idx: np.ndarray) -> None:
        """Keep the runs ``idx`` (the batch's compaction)."""
        self.act, self.nact = self.act[idx], self.nact[idx]

    def __call__(self, dxu: np.ndarray, poses: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
        """Certified ``[v, omega]`` ``(B, n, 2)`` for the nominal ``dxu`` ``(B, n, 2)`` (m/s, rad/s).

        Parameters
        ----------
        dxu : ndarray, shape (B, n, 2)
            Nominal ``[v, omega]`` per robot.
        poses : ndarray, shape (B, n, 3)
            ``[x, y, theta]`` (m, rad).
        cos, sin : ndarray, shape (B, n)
            ``cos theta`` and ``sin theta`` of the poses (computed once by the caller).

        Returns
        -------
        ndarray, shape (B, n, 2)
            A new array; with ``n < 2`` the nominal itself, copied (as rps, no walls).
        """
        for name, value in (("dxu", dxu), ("poses", poses)):
            if not np.all(np.isfinite(value)):
                b, i = np.argwhere(~np.isfinite(value).all(axis=-1))[0]
                raise ValueError(f"{name}: expected finite values, got {value[b, i].tolist()} for robot {i} of run {b}")
        if self.n < 2:
            return np.array(dxu, dtype=float)
        d = self.d
        p = np.empty(dxu.shape)
        p[..., 0] = poses[..., 0] + d * cos  # the SI points d ahead of the poses
        p[..., 1] = poses[..., 1] + d * sin
        v, dw = dxu[..., 0], d * dxu[..., 1]
        u_hat = np.empty(dxu.shape)
        u_hat[..., 0] = v * cos - dw * sin  # R(theta) [v, d omega]
        u_hat[..., 1] = v * sin + dw * cos
        u = np.zeros(dxu.shape)
        status = np.zeros(dxu.shape[0], np.int64)
        self.solve(u_hat, p, self.act, self.nact, self.geo, self.normals, self.limits, True, u, status)
        zero = np.zeros(dxu.shape[0], bool)
        for b in np.flatnonzero(status != barrier_kernel.OK):
            zero[b] = not self._fall_back(u_hat[b], p[b], u[b])
        out = np.empty(dxu.shape)
        out[..., 0] = cos * u[..., 0] + sin * u[..., 1]  # R(-theta) u = [v, d omega]
        out[..., 1] = (cos * u[..., 1] - sin * u[..., 0]) / d
        out[zero] = 0.0
        return out

    def _fall_back(self, u_hat: np.ndarray, p: np.ndarray, u: np.ndarray) -> bool:
        """rps's checked fallback for one run (no warm start); False, with the official warning, if it fails too."""
        if self._fallback is None:
            self._fallback = BarrierQP(self.spec, self.n)
            self._fallback.warm_start = False
        sol = self._fallback.solve(u_hat, p)
        if sol.u is None:
            _log.info("batched barrier certificate QP failed: %s", sol.message)
            warnings.warn(FAILED_MESSAGE, BarrierCertificateWarning, stacklevel=4)
            return False
        u[...] = sol.u
        return True


def kernel_geometry(spec: BarrierSpec) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's ``geo`` (9,) and the polygon's limits (8,) for ``spec`` (:func:`.barrier_kernel.solve_batch`)."""
    limits = spec.limits
    margin = 1.0 + 1e-9  # rps's: rows redundant only up to rounding are kept
    r_max = polygon_max_speed(limits)
    if spec.boundary is None:
        offsets = [0.0] * 4
    else:
        x_min, x_max, y_min, y_max = spec.boundary
        half = spec.safety_radius / 2
        offsets = [y_max - half, -(y_min + half), x_max - half, -(x_min + half)]
    r = spec.safety_radius
    geo = np.array([r**2, spec.barrier_gain, 0.4 * spec.barrier_gain, 4.0 * r_max * margin, r_max * margin, *offsets])
    return geo, np.ascontiguousarray(limits, dtype=float)


@functools.cache
def kernel_solver(kernel: str) -> _Solver:
    """The QP kernel for ``kernel`` (``"numpy"``: interpreted; ``"numba"``: compiled, if it passes the self-check)."""
    if kernel != "numba":
        # Measured (docs/speed.md, section 5): 705 us a run-step at N = 8, 10,639 us at N = 24, against 73 and
        # 256 us compiled; the same rows either way, so only the wait differs.
        if kernels.numba_available():  # asked for (RESILIENT_KERNEL=numpy): say so, quietly
            _log.info("the barrier certificate runs interpreted (RESILIENT_KERNEL=numpy), 10-40x slower than compiled")
        else:
            _log.warning("the barrier certificate runs interpreted (numba is not installed), 10-40x slower than "
                         "compiled: pip install 'resilient-robotarium[fast]' for the compiled kernel")
        return barrier_kernel.solve_batch_numpy
    try:
        from .barrier_numba import solve_batch_compiled
    except Exception as exc:  # noqa: BLE001 - numba there but unusable: the same answers, interpreted
        _log.warning("the compiled barrier kernel is unavailable (%s): using the interpreted one", exc)
        return barrier_kernel.solve_batch_numpy
    if not same_answers(solve_batch_compiled, barrier_kernel.solve_batch_numpy):
        _log.warning("the compiled barrier kernel differs from the interpreted one on this machine: using the latter")
        return barrier_kernel.solve_batch_numpy
    return solve_batch_compiled


def _self_check_problems(seed: int = 20261221) -> list[tuple[np.ndarray, np.ndarray]]:
    """Fixed problems: packed teams near walls and corners, fast nominals; two calls each (the warm start)."""
    rng = np.random.default_rng(seed)
    out = []
    for n, spread in ((4, 0.2), (6, 0.35)):
        centre = np.array([[1.3, 0.7]]) * rng.choice([-1.0, 1.0], 2)
        p = centre + spread * rng.uniform(-1, 1, (2, n, 2))
        for _ in range(2):
            out.append((rng.normal(0.0, 0.3, (2, n, 2)), p.copy()))
            p = p + 0.033 * rng.normal(0.0, 0.1, p.shape)
    return out


def same_answers(compiled: _Solver, interpreted: _Solver) -> bool:
    """Whether two kernels give the same bits (answers, statuses, warm states) on the self-check problems."""
    geo, limits = kernel_geometry(BarrierSpec(0.18, 150.0, 0.2, first_row_full=False, boundary=(-1.6, 1.6, -1.0, 1.0)))
    normals = np.array(POLYGON_NORMALS)
    states: dict = {}
    for u_hat, p in _self_check_problems():
        B, n = u_hat.shape[:2]
        got = []
        for f in (compiled, interpreted):
            act, nact = states.get((f, n), (np.zeros((B, 2 * n), np.int64), np.zeros(B, np.int64)))
            u, status = np.zeros_like(u_hat), np.zeros(B, np.int64)
            f(u_hat, p, act, nact, geo, normals, limits, True, u, status)
            states[(f, n)] = (act, nact)
            got.append((u.view(np.int64), status, act, nact))
        if not all(np.array_equal(a, b) for a, b in zip(*got, strict=True)):
            return False
    return True

