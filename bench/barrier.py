"""Benchmark of rps.utilities.barrier_certificates against the official module (or its formulation).

For N in 4, 8, 16, 20, 24, 50 robots, a closed-loop consensus run (robots
spread in the arena at 0.3 m or more, driven toward their centroid at up to
0.2 m/s behind our unicycle certificate with boundary) is recorded; every
step's state and nominal command is then replayed, in order, through

* ours: ``create_si_barrier_certificate()`` (SI points and SI nominal of the
  run) and ``create_uni_barrier_certificate_with_boundary()`` (poses and
  unicycle nominal of the run), each a complete call with its argument checks,
  in the default exact mode ("ours") and with ``solver='testbed'`` ("testbed");
* the reference, one of:

  - ``--official PATH``: **the official V2 module itself**, imported from
    ``PATH`` in a subprocess (``bench/_official_worker.py``) under
    ``--official-python`` (default: ``$RPS_OFFICIAL_PYTHON``, else this
    interpreter), timed on the same inputs, in the same order, right after ours;
  - without it: **an in-repo re-implementation** of the official formulation
    (``testbed_si``, ``testbed_uni_with_boundary`` below: Python loops filling
    dense A and b, ``cvxopt.solvers.qp`` at reltol = feastol = 1e-2, maxiters =
    50). It runs 11-33 % slower than the official module, so its ratios are
    overstated; it is kept for machines without the official source.

Reported per certificate and N: per-call median/min/max (ms), the ratio
reference/ours of the medians (wall and process CPU), each one's largest
error (m/s, on the SI velocities) against the exact solution (quadprog,
every row kept), the largest difference between our testbed mode and the
reference's outputs, and the share of calls in which at least one pair row
is active at the exact solution. The testbed mode is timed twice in the same
run: on the cvxopt clone (``rps.utilities._qp.coneqp``, the default) and with
``RPS_QP=cvxopt`` (cvxopt itself); the CPU ratio of the two and the largest
difference of their answers (0: bit for bit) close the row.

``--clone`` instead times the testbed's cvxopt solve against its clone
(``rps.utilities._qp.coneqp``) per solve, at N = 2, 8, 16 and 20.

``--startup`` instead times start-up drives (the experiments',
``go_to_pose_clf``'s and ``si_barriers``' initial conditions, three seeds)
before (``RPS_QP=cvxopt``, the one-by-one deadlock loop) and after.

``--dryrun`` instead dry-runs a 24-robot, 60 s testbed-style script with
``resilient run`` (headless, start-up drive included) and reports the share
of its wall time spent in the unicycle certificate with boundary, for the
whole dry run and for the control loop alone.

Run: ``python bench/barrier.py [--official PATH [--official-python PY]] [--quick] [--json PATH] [--dryrun]``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import Column, benchmark_parser, environment, print_table, time_per_call, write_json  # noqa: E402
from rps.utilities.barrier_certificates import (  # noqa: E402
    create_si_barrier_certificate,
    create_uni_barrier_certificate_with_boundary,
)

__all__ = ["testbed_si", "testbed_uni_with_boundary", "exact_solution", "record_run", "main"]

NS = (4, 8, 16, 20, 24, 50)
DT = 0.033
ARENA = (-1.6, 1.6, -1.0, 1.0)
# Defaults of the two certificates (V2).
SI = dict(safety_radius=0.15, barrier_gain=100.0, magnitude_limit=0.2)
UNI = dict(safety_radius=0.12, barrier_gain=150.0, projection_distance=0.03, velocity_magnitude_limit=0.2)


# ----------------------------------------------------- testbed-style reference
def _cvxopt_qp(H, f, A, b):
    from cvxopt import matrix, solvers

    opts = {"show_progress": False, "reltol": 1e-2, "feastol": 1e-2, "maxiters": 50}
    return np.array(solvers.qp(H, matrix(f), matrix(A), matrix(b), options=opts)["x"]).ravel()


def testbed_si_rows(x, safety_radius=0.15, barrier_gain=100.0, magnitude_limit=0.2):
    """A, b of the SI certificate built with the testbed's loops (first polygon row at full limit)."""
    N = x.shape[1]
    A = np.zeros((N * (N - 1) // 2 + 8 * N, 2 * N))
    b = np.zeros(A.shape[0])
    count = 0
    for i in range(N - 1):
        for j in range(i + 1, N):
            error = x[:2, i] - x[:2, j]
            h = (error[0] * error[0] + error[1] * error[1]) - safety_radius**2
            A[count, (2 * i, 2 * i + 1)] = -2 * error
            A[count, (2 * j, 2 * j + 1)] = 2 * error
            b[count] = barrier_gain * h**3
            count += 1
    for i in range(N):
        for k in range(8):
            A[count, (2 * i, 2 * i + 1)] = [math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)]
            b[count] = magnitude_limit if k == 0 else magnitude_limit * math.cos(math.pi / 8)
            count += 1
    return A, b


def testbed_si(dxi, x, **kw):
    """The testbed's way: loops for A and b, then cvxopt at reltol = feastol = 1e-2, 50 iterations."""
    from cvxopt import matrix, sparse

    N = dxi.shape[1]
    if N < 2:
        return dxi.copy()
    A, b = testbed_si_rows(x, **kw)
    H = sparse(matrix(2 * np.identity(2 * N)))
    f = -2 * np.reshape(dxi, 2 * N, order="F")
    return np.reshape(_cvxopt_qp(H, f, A, b), (2, N), order="F")


def testbed_uni_rows(p, safety_radius, barrier_gain, magnitude_limit, boundary=ARENA):
    """A, b of the SI certificate with boundary at SI points ``p`` (testbed loops, cos(pi/8) polygon)."""
    N = p.shape[1]
    A = np.zeros((N * (N - 1) // 2 + 12 * N, 2 * N))
    b = np.zeros(A.shape[0])
    count = 0
    for i in range(N - 1):
        for j in range(i + 1, N):
            diff = p[:, i] - p[:, j]
            h = np.sum(np.square(diff)) - safety_radius**2
            A[count, (2 * i, 2 * i + 1)] = -2 * diff
            A[count, (2 * j, 2 * j + 1)] = 2 * diff
            b[count] = barrier_gain * np.power(h, 3)
            count += 1
    for k in range(N):
        for a in range(8):
            A[count, (2 * k, 2 * k + 1)] = [math.cos(a * math.pi / 4), math.sin(a * math.pi / 4)]
            b[count] = magnitude_limit * math.cos(math.pi / 8)
            count += 1
    for k in range(N):
        A[count, (2 * k, 2 * k + 1)] = np.array([0, 1])
        b[count] = 0.4 * barrier_gain * (boundary[3] - safety_radius / 2 - p[1, k]) ** 3
        count += 1
        A[count, (2 * k, 2 * k + 1)] = -np.array([0, 1])
        b[count] = 0.4 * barrier_gain * (-boundary[2] - safety_radius / 2 + p[1, k]) ** 3
        count += 1
        A[count, (2 * k, 2 * k + 1)] = np.array([1, 0])
        b[count] = 0.4 * barrier_gain * (boundary[1] - safety_radius / 2 - p[0, k]) ** 3
        count += 1
        A[count, (2 * k, 2 * k + 1)] = -np.array([1, 0])
        b[count] = 0.4 * barrier_gain * (-boundary[0] - safety_radius / 2 + p[0, k]) ** 3
        count += 1
    return A, b


def _uni_maps(x, d):
    c, s = np.cos(x[2]), np.sin(x[2])
    p = x[:2] + d * np.vstack([c, s])
    to_si = lambda dxu: np.vstack([c * dxu[0] - d * s * dxu[1], s * dxu[0] + d * c * dxu[1]])  # noqa: E731
    to_uni = lambda dxi: np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / d])  # noqa: E731
    return p, to_si, to_uni


def testbed_uni_with_boundary(dxu, x, safety_radius=0.12, barrier_gain=150.0, projection_distance=0.03,
                              velocity_magnitude_limit=0.2):
    """Unicycle certificate with boundary the testbed's way (map, loops, cvxopt, map back)."""
    from cvxopt import matrix, sparse

    N = dxu.shape[1]
    p, to_si, to_uni = _uni_maps(x, projection_distance)
    dxi = to_si(dxu)
    A, b = testbed_uni_rows(p, safety_radius + 2 * projection_distance, barrier_gain, velocity_magnitude_limit)
    H = sparse(matrix(2 * np.identity(2 * N)))
    f = -2 * np.reshape(dxi, 2 * N, order="F")
    return to_uni(np.reshape(_cvxopt_qp(H, f, A, b), (2, N), order="F"))


def exact_solution(u_hat, A, b):
    """Exact ``argmin ||u - u_hat||^2, A u <= b`` (quadprog, every row), u_hat (2, N) -> (2, N)."""
    import quadprog

    N = u_hat.shape[1]
    v = np.reshape(u_hat, 2 * N, order="F")
    return np.reshape(quadprog.solve_qp(2 * np.eye(2 * N), 2 * v, -A.T, -b, 0)[0], (2, N), order="F")


# ------------------------------------------------------------ configurations
def initial_poses(rng, n, spacing=0.3, margin=0.2):
    """Poses (3, N) spread in the arena, points at least ``min(spacing, 0.75 sqrt(area / N))`` apart."""
    lo = np.array([ARENA[0] + margin, ARENA[2] + margin])
    hi = np.array([ARENA[1] - margin, ARENA[3] - margin])
    # Random sequential packing fills about half the area: shrink the spacing for large teams.
    spacing = min(spacing, 0.75 * math.sqrt(float(np.prod(hi - lo)) / n))
    pts = []
    for _ in range(200000):
        if len(pts) == n:
            break
        q = rng.uniform(lo, hi)
        if all(np.hypot(*(q - o)) >= spacing for o in pts):
            pts.append(q)
    else:
        raise RuntimeError(f"could not place {n} robots {spacing:.2f} m apart")
    p = np.array(pts).T
    theta = rng.uniform(-np.pi, np.pi, n)
    return np.vstack([p, theta])


def record_run(n, steps, rng):
    """States and commands of a consensus run behind our certificate.

    Returns ``(uni_inputs, si_inputs)``: per step ``(dxu, poses)`` and
    ``(dxi, si_points)``, with the nominal toward the centroid (gain 1/s,
    clipped at 0.2 m/s) plus a small random component, as a consensus
    protocol does when the team gathers.
    """
    d = UNI["projection_distance"]
    cert = create_uni_barrier_certificate_with_boundary(**UNI)
    x = initial_poses(rng, n)
    uni, si = [], []
    for _ in range(steps):
        p, to_si, to_uni = _uni_maps(x, d)
        dxi = (p.mean(axis=1, keepdims=True) - p) + rng.normal(0, 0.03, (2, n))
        norms = np.linalg.norm(dxi, axis=0)
        dxi = dxi * np.minimum(1.0, 0.2 / np.maximum(norms, 1e-12))
        dxu = to_uni(dxi)
        uni.append((dxu, x.copy()))
        si.append((dxi, p))
        safe = cert(dxu, x)
        x = x.copy()
        x[0] += DT * safe[0] * np.cos(x[2])
        x[1] += DT * safe[0] * np.sin(x[2])
        x[2] = np.angle(np.exp(1j * (x[2] + DT * safe[1])))
    return uni, si


# ------------------------------------------------------------------- bench
def run_official(official, python, series):
    """Time the official module on ``series`` ({name: (factory, kwargs, inputs)}) in a subprocess.

    Returns ``{name: (Timing, outputs)}`` and the official module's file.
    """
    import subprocess
    import tempfile

    from _timing import Timing

    worker = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_official_worker.py")
    with tempfile.TemporaryDirectory() as tmp:
        arrays = {"params": np.array(json.dumps({k: {"factory": f, "kwargs": kw} for k, (f, kw, _) in series.items()}))}
        for name, (_, _, inputs) in series.items():
            arrays[f"{name}/nominal"] = np.array([a for a, _ in inputs])
            arrays[f"{name}/state"] = np.array([b for _, b in inputs])
        path_in, path_out = os.path.join(tmp, "in.npz"), os.path.join(tmp, "out.npz")
        np.savez(path_in, **arrays)
        env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.path.abspath(official))
        subprocess.run([python, worker, official, path_in, path_out], check=True, env=env)
        res = np.load(path_out)
        module = str(res["module"])
        if not os.path.abspath(module).startswith(os.path.abspath(official)):
            raise RuntimeError(f"--official: imported {module}, not the module under {official}")
        return {name: (Timing.from_seconds(res[f"{name}/wall"], res[f"{name}/cpu"]), list(res[f"{name}/out"]))
                for name in series}, module


@contextlib.contextmanager
def _qp_backend(backend):
    """``RPS_QP=backend`` for the duration (the testbed mode reads it at each solve)."""
    old = os.environ.get("RPS_QP")
    os.environ["RPS_QP"] = backend
    try:
        yield
    finally:
        if old is None:
            del os.environ["RPS_QP"]
        else:
            os.environ["RPS_QP"] = old


def _bench_certificate(name, ours, testbed, reference, inputs, rows_of, to_si, label):
    """One row: ``reference`` is a callable (timed here) or ``(Timing, outputs)`` from the official."""
    out_ours, out_tb, out_cvx = [], [], []
    t_ours = time_per_call(ours, inputs, collect=out_ours)
    t_tb = time_per_call(testbed, inputs, collect=out_tb)
    with _qp_backend("cvxopt"):  # the testbed mode on cvxopt itself instead of its clone, same run
        t_cvx = time_per_call(testbed, inputs, collect=out_cvx)
    clone_diff = max(float(np.max(np.abs(a - c))) for a, c in zip(out_tb, out_cvx, strict=True))
    if callable(reference):
        out_ref: list = []
        t_ref = time_per_call(reference, inputs, collect=out_ref)
    else:
        t_ref, out_ref = reference
    err_ours = err_ref = tb_diff = 0.0
    pair_active = 0
    for (nominal, state), a, r, t in zip(inputs, out_ours, out_ref, out_tb, strict=True):
        u_hat = to_si(nominal, state)
        A, b = rows_of(state)
        exact = exact_solution(u_hat, A, b)
        err_ours = max(err_ours, float(np.max(np.abs(to_si(a, state) - exact))))
        err_ref = max(err_ref, float(np.max(np.abs(to_si(r, state) - exact))))
        tb_diff = max(tb_diff, float(np.max(np.abs(t - r))))
        n = u_hat.shape[1]
        slack = A[: n * (n - 1) // 2] @ np.reshape(exact, 2 * n, order="F") - b[: n * (n - 1) // 2]
        pair_active += int(np.any(slack > -1e-9))
    return {
        "certificate": name,
        "reference": label,
        "N": inputs[0][0].shape[1],
        "calls": len(inputs),
        "pair_active_share": pair_active / len(inputs),
        "ours_ms": t_ours.median_ms,
        "ours_min_ms": t_ours.min_ms,
        "ours_max_ms": t_ours.max_ms,
        "reference_ms": t_ref.median_ms,
        "reference_min_ms": t_ref.min_ms,
        "reference_max_ms": t_ref.max_ms,
        "ratio": t_ref.median_ms / t_ours.median_ms,
        "ours_cpu_ms": t_ours.cpu_median_ms,
        "reference_cpu_ms": t_ref.cpu_median_ms,
        "cpu_ratio": t_ref.cpu_median_ms / t_ours.cpu_median_ms,
        "testbed_ms": t_tb.median_ms,
        "testbed_cpu_ms": t_tb.cpu_median_ms,
        "testbed_cvxopt_ms": t_cvx.median_ms,
        "testbed_cvxopt_cpu_ms": t_cvx.cpu_median_ms,
        "clone_cpu_ratio": t_cvx.cpu_median_ms / t_tb.cpu_median_ms,
        "clone_vs_cvxopt": clone_diff,
        "ours_max_err": err_ours,
        "reference_max_err": err_ref,
        "testbed_vs_reference": tb_diff,
    }


def run_benchmark(ns=NS, steps=200, seed=0, official=None, official_python=None):
    """Rows of the benchmark table (see the module docstring)."""
    rng = np.random.default_rng(seed)
    d = UNI["projection_distance"]
    r_uni = UNI["safety_radius"] + 2 * d
    rows = []

    def uni_to_si(v, x):
        return _uni_maps(x, d)[1](v)

    for n in ns:
        print(f"N = {n} ...", file=sys.stderr, flush=True)
        uni_inputs, si_inputs = record_run(n, steps, rng)
        # Fresh certificates: the recording run must not warm-start the timed one.
        ours = {"si": create_si_barrier_certificate(**SI),
                "uni_boundary": create_uni_barrier_certificate_with_boundary(**UNI)}
        testbed = {"si": create_si_barrier_certificate(**SI, solver="testbed"),
                   "uni_boundary": create_uni_barrier_certificate_with_boundary(**UNI, solver="testbed")}
        if official is not None:
            # Ours first, then the official on the same inputs (timed in its own interpreter).
            for name, inputs in (("si", si_inputs), ("uni_boundary", uni_inputs)):
                time_per_call(ours[name], inputs[:5])
            refs, _ = run_official(official, official_python, {
                "si": ("create_si_barrier_certificate", SI, si_inputs),
                "uni_boundary": ("create_uni_barrier_certificate_with_boundary", UNI, uni_inputs)})
            label = "official"
        else:
            refs = {"si": testbed_si, "uni_boundary": testbed_uni_with_boundary}
            label = "in-repo"
        rows.append(_bench_certificate(
            "si", ours["si"], testbed["si"], refs["si"], si_inputs,
            rows_of=lambda x: testbed_si_rows(x, **SI), to_si=lambda v, x: v, label=label,
        ))
        rows.append(_bench_certificate(
            "uni_boundary", ours["uni_boundary"], testbed["uni_boundary"], refs["uni_boundary"], uni_inputs,
            rows_of=lambda x: testbed_uni_rows(_uni_maps(x, d)[0], r_uni, UNI["barrier_gain"],
                                               UNI["velocity_magnitude_limit"]),
            to_si=uni_to_si, label=label,
        ))
    return rows


COLUMNS = [
    Column("certificate", "certificate"),
    Column("reference", "reference"),
    Column("N", "N", "d"),
    Column("pair_active_share", "pair rows active", ".0%"),
    Column("ours_ms", "ours ms", ".3f"),
    Column("ours_min_ms", "min", ".3f"),
    Column("ours_max_ms", "max", ".3f"),
    Column("reference_ms", "ref ms", ".2f"),
    Column("reference_min_ms", "min", ".2f"),
    Column("reference_max_ms", "max", ".2f"),
    Column("ratio", "ratio", ".1f"),
    Column("ours_cpu_ms", "ours cpu ms", ".3f"),
    Column("reference_cpu_ms", "ref cpu ms", ".2f"),
    Column("cpu_ratio", "cpu ratio", ".1f"),
    Column("testbed_ms", "testbed ms", ".2f"),
    Column("testbed_cvxopt_ms", "RPS_QP=cvxopt ms", ".2f"),
    Column("clone_cpu_ratio", "clone cpu ratio", ".2f"),
    Column("clone_vs_cvxopt", "clone - cvxopt", ".1e"),
    Column("ours_max_err", "ours err", ".1e"),
    Column("reference_max_err", "ref err", ".1e"),
    Column("testbed_vs_reference", "testbed - ref", ".1e"),
]


# ------------------------------------------------------------------ the cvxopt clone, per solve
def clone_per_solve(ns=(2, 8, 16, 20), problems=50, rounds=6, seed=5):
    """Per-solve CPU time of ``cvxopt.solvers.qp`` and its clone ``coneqp.qp``, alternating on the same problems.

    The official problems (``testbed.si_problem``) at random poses: the
    unicycle certificate without walls (the start-up drive's) and the SI
    certificate with walls. Rows: median CPU ms of each, their ratio, median
    iterations and how many answers were bit-identical.
    """
    from cvxopt import matrix, solvers
    from rps.utilities._qp import coneqp, testbed

    testbed.set_official_options()
    rng = np.random.default_rng(seed)
    rows = []
    for kind in ("uni, no walls", "si, walls"):
        for n in ns:
            cases = []
            for _ in range(problems):
                x = np.vstack([rng.uniform(-1.4, 1.4, n), rng.uniform(-0.85, 0.85, n), rng.uniform(-np.pi, np.pi, n)])
                if kind.startswith("uni"):
                    A, b = testbed.si_problem(testbed.si_points(x, 0.05), 0.25, 100.0, 0.2, None)
                else:
                    A, b = testbed.si_problem(x, 0.17, 100.0, 0.2, [-1.6, 1.6, -1.0, 1.0])
                cases.append((testbed._objective(2 * n), matrix(-2.0 * rng.normal(0, 0.15, 2 * n)), matrix(A),
                              matrix(b)))
            t_cvx, t_clone, iters, same = [], [], [], 0
            for _ in range(rounds):
                for case in cases:
                    t0 = time.process_time()
                    ref = solvers.qp(*case)
                    t1 = time.process_time()
                    ours = coneqp.qp(*case)
                    t2 = time.process_time()
                    t_cvx.append(t1 - t0)
                    t_clone.append(t2 - t1)
                    iters.append(ref["iterations"])
                    same += bool(np.array_equal(np.array(ref["x"]), np.array(ours["x"])))
            cvx, clone = float(np.median(t_cvx)), float(np.median(t_clone))
            rows.append({"problem": kind, "N": n, "rows": cases[0][2].size[0], "iterations": float(np.median(iters)),
                         "cvxopt_cpu_ms": 1e3 * cvx, "clone_cpu_ms": 1e3 * clone, "ratio": cvx / clone,
                         "identical": f"{same}/{len(t_cvx)}"})
    return rows


def startup_before_after(configs=("experiments", "go_to_pose_clf", "si_barriers"), seeds=(1, 2, 3)):
    """Start-up drive CPU time before (``RPS_QP=cvxopt``, one-by-one deadlock loop) and after (the defaults).

    Alternating in this process, after ``random.seed(s); np.random.seed(s)``:
    the experiments' start-up (``experiments/_common.py``: N = 8 and its
    initial conditions), ``go_to_pose_clf``'s (N = 6, goals from
    ``generate_random_poses(6, spacing=0.5)``) and ``si_barriers``' (N = 10,
    random goals). Each pair must end with the same steps, poses, random
    states and prints (hashed).
    """
    import contextlib
    import hashlib
    import io
    import random

    import rps._startup as startup
    import rps.robotarium as robotarium
    from rps.utilities.misc import generate_random_poses

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "experiments"))
    import _common

    def once(config, seed, after):
        startup._VECTORISED = after
        random.seed(seed)
        np.random.seed(seed)
        if config == "experiments":
            n, ic = _common.N_ROBOTS, _common.INITIAL_CONDITIONS
        elif config == "go_to_pose_clf":
            n, ic = 6, generate_random_poses(6, spacing=0.5)
        else:
            n, ic = 10, np.array([])
        printed = io.StringIO()
        with _qp_backend("clone" if after else "cvxopt"), contextlib.redirect_stdout(printed):
            t0 = time.process_time()
            r = robotarium.Robotarium(number_of_robots=n, show_figure=False, sim_in_real_time=False,
                                      initial_conditions=ic)
            cpu = time.process_time() - t0
        state = np.random.get_state()
        digest = hashlib.sha1(r._poses.tobytes() + state[1].tobytes() + repr(state[2:]).encode()
                              + repr(random.getstate()).encode() + printed.getvalue().encode()).hexdigest()
        return r._iteration, digest, cpu

    rows = []
    try:
        for config in configs:
            for seed in seeds:
                steps_b, hash_b, cpu_b = once(config, seed, False)
                steps_a, hash_a, cpu_a = once(config, seed, True)
                rows.append({"start-up": config, "seed": seed, "steps": steps_b, "same": steps_a == steps_b and
                             hash_a == hash_b, "before_s": cpu_b, "after_s": cpu_a, "ratio": cpu_b / cpu_a,
                             "before_ms_step": 1e3 * cpu_b / steps_b, "after_ms_step": 1e3 * cpu_a / steps_a})
    finally:
        startup._VECTORISED = True
    return rows


STARTUP_COLUMNS = [
    Column("start-up", "start-up"), Column("seed", "seed", "d"), Column("steps", "steps", "d"),
    Column("same", "same"), Column("before_s", "before cpu s", ".2f"), Column("after_s", "after cpu s", ".2f"),
    Column("ratio", "ratio", ".2f"), Column("before_ms_step", "before ms/step", ".2f"),
    Column("after_ms_step", "after ms/step", ".2f"),
]


CLONE_COLUMNS = [
    Column("problem", "problem"), Column("N", "N", "d"), Column("rows", "rows", "d"),
    Column("iterations", "iterations", ".0f"), Column("cvxopt_cpu_ms", "cvxopt cpu ms", ".3f"),
    Column("clone_cpu_ms", "clone cpu ms", ".3f"), Column("ratio", "ratio", ".2f"),
    Column("identical", "bit-identical x"),
]


# ------------------------------------------------------------------ dry run
# A testbed-style script (only rps and numpy), timed from the inside: the loop's
# wall time, and the time spent in every call of the unicycle certificate with
# boundary, the start-up drive's included (Robotarium builds its certificate
# through the same factory, patched here before the Robotarium is made).
_DRY_RUN_SCRIPT = """
import contextlib
import json
import time

import numpy as np

import rps.robotarium as robotarium
import rps.utilities.barrier_certificates as barrier_certificates
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.transformations import create_si_to_uni_dynamics_with_backwards_motion, create_si_to_uni_mapping

spent = {{"startup_s": 0.0, "loop_s": 0.0}}
phase = "startup_s"
_factory = barrier_certificates.create_uni_barrier_certificate_with_boundary


def timed_factory(*args, **kwargs):
    certificate = _factory(*args, **kwargs)

    def timed(*a, **k):
        t = time.perf_counter()
        out = certificate(*a, **k)
        spent[phase] += time.perf_counter() - t
        return out

    return timed


barrier_certificates.create_uni_barrier_certificate_with_boundary = timed_factory

N = {n}
x0 = np.array({x0})
r = robotarium.Robotarium(number_of_robots=N, show_figure={show_figure}, initial_conditions=x0, sim_in_real_time=False)
if {show_figure}:
    r._fig  # a script that plots reaches for the figure: built now, its artists then follow every step
cert = barrier_certificates.create_uni_barrier_certificate_with_boundary()
ctrl = create_si_position_controller(velocity_magnitude_limit=0.2)
si_to_uni = create_si_to_uni_dynamics_with_backwards_motion()
_, uni_to_si_states = create_si_to_uni_mapping(projection_distance=0.03)
goals = np.zeros((2, N)) if "{scenario}" == "gather" else -x0[:2] * 0.8
phase = "loop_s"
t0 = time.perf_counter()
for k in range({steps}):
    x = r.get_poses()
    target = goals if "{scenario}" == "gather" or (k // 600) % 2 == 0 else x0[:2]
    dxu = cert(si_to_uni(ctrl(uni_to_si_states(x), target), x), x)
    r.set_velocities(np.arange(N), dxu)
    r.step()
loop_wall = time.perf_counter() - t0
r.debug()
with open("certificate_time.json", "w") as fh:
    json.dump(dict(spent, loop_wall_s=loop_wall), fh)
"""


def dry_run(n=24, seconds=60.0, seed=0, show_figure=False, scenario="swap"):
    """A headless ``n``-robot dry run through ``resilient run`` and the part of it spent in the certificate.

    The script is a testbed-style one (:data:`_DRY_RUN_SCRIPT`): start-up drive
    from the chargers, then an SI position controller toward goals
    (``scenario="swap"``: mirrored through the centre, so every robot crosses
    the team, then back, every 600 steps; ``"gather"``: all to the centre, as
    a consensus run ends), ``create_si_to_uni_dynamics_with_backwards_motion``,
    the unicycle certificate with boundary, ``set_velocities``/``step``. With
    ``show_figure`` the script reaches for ``r._fig``, so the headless figure
    is built and its robot artists are updated every step (rendered only for
    a video frame or a savefig, as in any headless dry run).

    Two shares are reported: of the whole dry run (``resilient run``'s wall
    time: interpreter, imports, start-up drive, loop, ``debug()``), and of
    the control loop alone.
    """
    import subprocess
    import tempfile

    rng = np.random.default_rng(seed)
    x0 = initial_poses(rng, n, spacing=0.3)
    steps = int(round(seconds / DT))
    with tempfile.TemporaryDirectory() as tmp:
        script = os.path.join(tmp, "dry_run_bench.py")
        with open(script, "w") as fh:
            fh.write(_DRY_RUN_SCRIPT.format(n=n, x0=np.round(x0, 6).tolist(), show_figure=bool(show_figure),
                                            scenario=scenario, steps=steps))
        out = os.path.join(tmp, "out")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "resilient.cli.main", "run", script, "--out", out],
                       check=True, capture_output=True)
        outer = time.perf_counter() - t0
        with open(os.path.join(out, "summary.json")) as fh:
            summary = json.load(fh)
        with open(os.path.join(out, "certificate_time.json")) as fh:
            spent = json.load(fh)
    wall = summary["wall_time_s"]
    cert_total = spent["startup_s"] + spent["loop_s"]
    return {"N": n, "scenario": scenario, "show_figure": bool(show_figure), "steps": steps,
            "verdict": summary["verdict"], "wall_s": wall, "resilient_run_s": outer,
            "certificate_s": cert_total, "certificate_share": cert_total / wall,
            "loop_s": spent["loop_wall_s"], "loop_certificate_s": spent["loop_s"],
            "loop_certificate_share": spent["loop_s"] / spent["loop_wall_s"],
            "ms_per_step": 1e3 * spent["loop_wall_s"] / steps,
            "certificate_ms_per_step": 1e3 * spent["loop_s"] / steps}


def main(argv=None) -> int:
    parser = benchmark_parser(__doc__.split("\n\n")[0])
    parser.add_argument("--dryrun", action="store_true", help="time a 24-robot 60 s dry run instead")
    parser.add_argument("--steps", type=int, default=200, help="recorded steps per N (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--official", metavar="PATH",
                        help="folder holding the official rps package: time it (in a subprocess) as the reference")
    parser.add_argument("--official-python", metavar="PY", default=os.environ.get("RPS_OFFICIAL_PYTHON"),
                        help="interpreter of the official's environment (default $RPS_OFFICIAL_PYTHON, else this one)")
    parser.add_argument("--clone", action="store_true",
                        help="time the cvxopt clone against cvxopt per solve (N = 2, 8, 16, 20) instead")
    parser.add_argument("--startup", action="store_true",
                        help="time start-up drives before (RPS_QP=cvxopt, one-by-one loop) and after instead")
    args = parser.parse_args(argv)
    warnings.simplefilter("error", category=RuntimeWarning)  # a failed certificate would spoil the numbers
    def report(rows: list[dict], columns, title: str) -> int:
        print_table(rows, columns, title=title)
        if args.json:
            write_json(args.json, rows)
        return 0

    if args.startup:
        os.environ.setdefault("RPS_HEADLESS", "1")
        return report(startup_before_after(seeds=(1,) if args.quick else (1, 2, 3)), STARTUP_COLUMNS,
                      "Start-up drive, process CPU: before = RPS_QP=cvxopt with the one-by-one deadlock loop, "
                      "after = the defaults")
    if args.clone:
        return report(clone_per_solve(problems=10 if args.quick else 50, rounds=2 if args.quick else 6,
                                      seed=args.seed or 5), CLONE_COLUMNS,
                      "cvxopt.solvers.qp and its clone rps.utilities._qp.coneqp, per solve "
                      "(process CPU, alternating in one process)")
    if args.dryrun:
        rows = [dry_run(seconds=15.0 if args.quick else 60.0, seed=args.seed, show_figure=fig, scenario=sc)
                for sc in ("swap", "gather") for fig in (False, True)]
        print_table(rows, [Column("N", "N", "d"), Column("scenario", "scenario"), Column("show_figure", "figure"),
                           Column("steps", "steps", "d"), Column("verdict", "verdict"),
                           Column("wall_s", "dry run s", ".2f"),
                           Column("certificate_s", "certificate s", ".2f"),
                           Column("certificate_share", "share", ".1%"),
                           Column("loop_s", "loop s", ".2f"),
                           Column("loop_certificate_share", "loop share", ".1%"),
                           Column("ms_per_step", "loop ms/step", ".3f"),
                           Column("certificate_ms_per_step", "cert ms/step", ".3f")],
                    title="Dry run (resilient run), unicycle certificate with boundary, 24 robots")
        if args.json:
            write_json(args.json, rows)
        return 0
    steps = 40 if args.quick else args.steps
    python = args.official_python or sys.executable
    rows = run_benchmark(steps=steps, seed=args.seed, official=args.official, official_python=python)
    env = environment()
    ref = (f"reference: the official module under {args.official} ({python})" if args.official
           else "reference: the in-repo re-implementation of the official formulation")
    print_table(rows, COLUMNS, title=(f"Barrier certificates, {steps} consecutive steps of a consensus run per N "
                                      f"(numpy {env['numpy']}, cvxopt {env['cvxopt']}, {env['cpu_count']} cpus; "
                                      f"{ref})"))
    if args.json:
        write_json(args.json, rows, meta=dict(env, reference=ref, official=args.official, official_python=python))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
