"""The sweep's batched barrier certificate (``resilient.simulation.barrier``): exact, safe, and the same bits anywhere.

* the three forms of the kernel (the scalar code interpreted, interpreted with its numpy twins, compiled by
  numba) give the same bits: answers, statuses and warm states;
* its answers are the exact optima rps's certificate returns (to rounding) and satisfy every row of the QP,
  dropped ones included, with the KKT conditions;
* a failed QP behaves as rps's certificate: rps's fallback, else the official warning and zero velocity;
* a run gives the same numbers alone, in any batch, compacted or not, with or without numba.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

pytest.importorskip("rps")

from rps.errors import BarrierCertificateWarning  # noqa: E402
from rps.utilities._qp import BarrierSpec, RowSpace, kkt_check, load_lapack  # noqa: E402
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary  # noqa: E402

from resilient.method.attacks import plan as attack_plan  # noqa: E402
from resilient.method.team_step import TeamConfig  # noqa: E402
from resilient.simulation import barrier, barrier_kernel, batched, kernels  # noqa: E402
from resilient.sweep import batch, grid  # noqa: E402

HAVE_NUMBA = kernels.numba_available()
needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed (the 'fast' extra)")
KERNELS = ["numpy", pytest.param("numba", marks=needs_numba)]
SPEC = BarrierSpec(0.18, 150.0, 0.2, first_row_full=False, boundary=(-1.6, 1.6, -1.0, 1.0))


def _solvers():
    out = {"scalar": barrier_kernel.solve_batch, "numpy": barrier_kernel.solve_batch_numpy}
    if HAVE_NUMBA:
        from resilient.simulation.barrier_numba import solve_batch_compiled

        out["numba"] = solve_batch_compiled
    return out


def _sequence(seed: int, B: int, n: int, calls: int):
    """Calls of a batch: teams packed or spread, near walls and corners, fast nominals; points drift between calls."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform(-1.0, 1.0, (B, 1, 2)) * np.array([1.3, 0.75])
    spread = rng.choice([0.15, 0.3, 0.8], (B, 1, 1))
    p = centre + spread * rng.uniform(-1.0, 1.0, (B, n, 2))
    if n >= 3:
        p[0, 1] = p[0, 0]  # two coincident points in run 0: infeasible
    for _ in range(calls):
        yield rng.normal(0.0, rng.choice([0.05, 0.3]), (B, n, 2)), p.copy()
        p = p + 0.033 * rng.normal(0.0, 0.15, p.shape)


@pytest.mark.parametrize("n", [2, 3, 6, 11])
def test_the_kernel_gives_the_same_bits_interpreted_with_numpy_and_compiled(n):
    geo, limits = barrier.kernel_geometry(SPEC)
    normals = np.array(barrier.POLYGON_NORMALS)
    solvers = _solvers()
    B = 5
    states = {k: (np.zeros((B, 2 * n), np.int64), np.zeros(B, np.int64)) for k in solvers}
    seen = set()
    for u_hat, p in _sequence(n, B, n, 6):
        got = {}
        for name, f in solvers.items():
            act, nact = states[name]
            u, status = np.zeros_like(u_hat), np.zeros(B, np.int64)
            f(u_hat, p, act, nact, geo, normals, limits, True, u, status)
            got[name] = (u.view(np.int64).copy(), status.copy(), act.copy(), nact.copy())
        ref = got["scalar"]
        for name, g in got.items():
            assert all(np.array_equal(a, b) for a, b in zip(ref, g, strict=True)), name
        seen.update(ref[1].tolist())
        seen.add("warm" if ref[3].any() else "cold")
    assert barrier_kernel.OK in seen and "warm" in seen
    if n >= 3:
        assert barrier_kernel.FAILED in seen  # the coincident points


def _rps_commands(dxu, poses):
    """rps's certificate, one per run, on the same nominal commands and poses: ``(B, n, 2)``, the warnings."""
    out = np.empty_like(dxu)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for b in range(dxu.shape[0]):
            out[b] = create_uni_barrier_certificate_with_boundary()(dxu[b].T.copy(), poses[b].T.copy()).T
    return out, [str(w.message) for w in caught if issubclass(w.category, BarrierCertificateWarning)]


@pytest.mark.parametrize("kernel", KERNELS)
def test_answers_are_rps_optima_and_a_failed_qp_warns_and_commands_zero(kernel):
    rng = np.random.default_rng(11)
    B, n = 6, 7
    poses = np.concatenate([rng.uniform(-1, 1, (B, n, 2)) * np.array([0.5, 0.3]),
                            rng.uniform(-np.pi, np.pi, (B, n, 1))], axis=-1)
    poses[2, 4, :2] = poses[2, 3, :2]  # coincident robots with equal headings: infeasible for rps too
    poses[2, 4, 2] = poses[2, 3, 2]
    dxu = np.stack([rng.normal(0, 0.2, (B, n)), rng.normal(0, 3.0, (B, n))], axis=-1)
    cert = barrier.BatchBarrier(B, n, kernel=kernel)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = cert(dxu, poses, np.cos(poses[..., 2]), np.sin(poses[..., 2]))
    want, want_warnings = _rps_commands(dxu, poses)
    # (A ResourceWarning is some earlier test's object collected meanwhile, not the certificate's.)
    said = [str(w.message) for w in caught if not issubclass(w.category, ResourceWarning)]
    assert said == want_warnings == [barrier.FAILED_MESSAGE]
    assert np.array_equal(got[2], np.zeros((n, 2))) and np.array_equal(want[2], np.zeros((n, 2)))
    assert np.abs(got - want).max() < 1e-10  # m/s and rad/s: the same optimum, other last bits
    assert cert.nact[2] == 0 and cert.nact[[0, 1, 3, 4, 5]].all()


def test_a_run_the_kernel_cannot_certify_gets_rps_fallback(monkeypatch):
    rng = np.random.default_rng(5)
    B, n = 3, 6
    poses = np.concatenate([rng.uniform(-0.3, 0.3, (B, n, 2)), rng.uniform(-np.pi, np.pi, (B, n, 1))], axis=-1)
    dxu = np.stack([rng.normal(0, 0.2, (B, n)), rng.normal(0, 2.0, (B, n))], axis=-1)
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    plain = barrier.BatchBarrier(B, n, kernel="numpy")
    want = plain(dxu, poses, c, s)
    inner = plain.solve

    def refuse_run_1(*args):  # the kernel's answer for run 1 thrown away: as if it could not certify it
        status = inner(*args)
        status[1] = barrier_kernel.FAILED
        return status

    cert = barrier.BatchBarrier(B, n, kernel="numpy")
    cert.solve = refuse_run_1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = cert(dxu, poses, c, s)
    assert np.array_equal(got[[0, 2]], want[[0, 2]])
    assert np.abs(got[1] - want[1]).max() < 1e-10  # rps's own active set (LAPACK) for that run


def _closed_loop(seed: int, B: int, n: int, steps: int):
    """SI states and answers of a batch of teams gathering behind the batched certificate (the kernel's own)."""
    rng = np.random.default_rng(seed)
    cert = barrier.BatchBarrier(B, n, kernel="numpy")
    d = cert.d
    poses = np.concatenate([rng.uniform(-1, 1, (B, n, 2)) * np.array([1.4, 0.85]),
                            rng.uniform(-np.pi, np.pi, (B, n, 1))], axis=-1)
    for _ in range(steps):
        c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
        goal = -0.5 * poses[..., :2] + rng.normal(0, 0.05, (B, n, 2))  # toward the centre, plus noise
        dxu = np.stack([c * goal[..., 0] + s * goal[..., 1], (c * goal[..., 1] - s * goal[..., 0]) / d], axis=-1)
        out = cert(dxu, poses, c, s)
        p = poses[..., :2] + d * np.stack([c, s], axis=-1)
        u_hat = np.stack([dxu[..., 0] * c - d * dxu[..., 1] * s, dxu[..., 0] * s + d * dxu[..., 1] * c], axis=-1)
        u = np.stack([out[..., 0] * c - d * out[..., 1] * s, out[..., 0] * s + d * out[..., 1] * c], axis=-1)
        yield u_hat, p, u
        poses = poses + 0.033 * np.stack([out[..., 0] * c, out[..., 0] * s, out[..., 1]], axis=-1)


def test_answers_satisfy_every_row_and_the_kkt_conditions():
    load_lapack()
    space = RowSpace(SPEC, 8)
    active = 0
    for u_hat, p, u in _closed_loop(3, 4, 8, 40):
        for b in range(u.shape[0]):
            rows = space.point_rows(p[b])
            # every row, none dropped: the SI velocity mapped back and forth, so 1e-9 (1 + |b|)
            assert kkt_check(space, rows, u_hat[b], u[b], tol=1e-9)
            R = space.candidates(rows, drop=False)
            slack = R.apply(u[b]) - R.b
            assert slack.max() <= 1e-9 * (1 + np.abs(R.b)).max()
            active += int(np.sum(slack[: space.n_pairs] > -1e-9))
    assert active > 50  # the pair rows were at work


def _simulate(task, kernel, *, compact_every=16, idx=None, record_traces=True):
    runs = range(len(task.seeds)) if idx is None else idx
    scen = [batch.run_scenario(task, task.seeds[i]) for i in runs]
    plans = attack_plan.AttackPlan.stack([s.compile(task.cell.n, task.team.dt) for _, s, _ in scen])
    return batched.simulate(
        batch.team_config_for(task.team, task.cell.defence), np.stack([x0 for x0, _, _ in scen]), plans,
        [rng for _, _, rng in scen], task.sweep.max_steps(task.team.dt), dynamics="unicycle",
        record_traces=record_traces, compact_every=compact_every, kernel=kernel,
    )


def _run(result, i):
    """Every per-run array of a SimResult (traces included) for run ``i``."""
    out = {f.name: getattr(result, f.name)[i] for f in dataclasses.fields(result)
           if isinstance(getattr(result, f.name), np.ndarray)}
    out.update({f"trace_{k}": v[i] for k, v in (result.traces or {}).items()})
    return out


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a)


@pytest.mark.parametrize("kernel", KERNELS)
def test_a_run_is_the_same_alone_and_in_any_batch(kernel):
    cfg = grid.SweepConfig(sizes=(7,), fractions=(0.5,), attacks=("hybrid",), defences=("switching",), runs=4,
                           seed=3, max_duration_s=2.5, attack_start_s=(0.3, 1.5), barrier=True)
    # A loose criterion, so the runs end at different steps and the batch is compacted (the certificate's take).
    task = grid.plan_tasks(cfg, TeamConfig(consensus_tol_m=1.2, hold_s=0.2), batch_size=4)[0]
    whole = _simulate(task, kernel)
    assert len(set(whole.end_step.tolist())) == 3
    compacted = _simulate(task, kernel, compact_every=1)
    reordered = _simulate(task, kernel, idx=[3, 1, 0])
    for i in range(4):
        alone = _run(_simulate(task, kernel, idx=[i]), 0)
        assert _same(alone, _run(whole, i)), i
        assert _same(alone, _run(compacted, i)), i
    for j, i in enumerate([3, 1, 0]):
        assert _same(_run(reordered, j), _run(whole, i))


@needs_numba
def test_the_same_rows_with_and_without_numba():
    cfg = grid.SweepConfig(sizes=(5, 9), fractions=(0.5,), attacks=("deception", "dos"), defences=("switching",),
                           runs=2, seed=8, max_duration_s=2.0, attack_start_s=(0.3, 1.0), barrier=True)
    for task in grid.plan_tasks(cfg, TeamConfig()):
        a, b = _simulate(task, "numpy"), _simulate(task, "numba")
        assert all(_same(_run(a, i), _run(b, i)) for i in range(a.batch))


def test_take_keeps_each_runs_warm_start():
    rng = np.random.default_rng(2)
    B, n = 4, 6
    cert = barrier.BatchBarrier(B, n, kernel="numpy")
    poses = np.concatenate([rng.uniform(-0.25, 0.25, (B, n, 2)), rng.uniform(-np.pi, np.pi, (B, n, 1))], axis=-1)
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    dxu = np.stack([rng.normal(0, 0.2, (B, n)), rng.normal(0, 2.0, (B, n))], axis=-1)
    cert(dxu, poses, c, s)
    act, nact = cert.act.copy(), cert.nact.copy()
    assert nact.all()
    keep = np.array([3, 1])
    cert.take(keep)
    assert np.array_equal(cert.act, act[keep]) and np.array_equal(cert.nact, nact[keep])
    again = cert(dxu[keep], poses[keep], c[keep], s[keep])
    fresh = barrier.BatchBarrier(B, n, kernel="numpy")
    fresh(dxu, poses, c, s)
    assert np.array_equal(again, fresh(dxu, poses, c, s)[keep])


def test_bad_input_and_small_teams():
    cert = barrier.BatchBarrier(1, 3, kernel="numpy")
    poses = np.zeros((1, 3, 3))
    poses[0, :, 0] = [-0.5, 0.0, 0.5]
    dxu = np.zeros((1, 3, 2))
    dxu[0, 1, 1] = np.nan
    with pytest.raises(ValueError, match=r"dxu: expected finite values, got \[0.0, nan\] for robot 1 of run 0"):
        cert(dxu, poses, np.ones((1, 3)), np.zeros((1, 3)))
    one = barrier.BatchBarrier(2, 1, kernel="numpy")
    dxu1 = np.array([[[0.5, 9.0]], [[-0.1, 0.0]]])
    got = one(dxu1, np.zeros((2, 1, 3)), np.ones((2, 1)), np.zeros((2, 1)))
    assert np.array_equal(got, dxu1) and got is not dxu1  # as rps: fewer than two robots, no certificate


def test_the_self_check_tells_kernels_apart():
    interpreted = barrier_kernel.solve_batch_numpy

    def last_bit_off(uh, p, act, nact, geo, normals, limits, has_walls, out, status):
        interpreted(uh, p, act, nact, geo, normals, limits, has_walls, out, status)
        out[0, 0, 0] = np.nextafter(out[0, 0, 0], np.inf)
        return status

    assert barrier.same_answers(interpreted, barrier_kernel.solve_batch)
    assert not barrier.same_answers(last_bit_off, interpreted)
    if HAVE_NUMBA:
        from resilient.simulation.barrier_numba import solve_batch_compiled

        assert barrier.same_answers(solve_batch_compiled, interpreted)
        assert barrier.kernel_solver("numba") is solve_batch_compiled


def test_the_per_run_path_is_reachable_and_a_bad_choice_is_named(monkeypatch):
    x0 = np.random.default_rng(0).uniform(-0.5, 0.5, (2, 4, 2))
    monkeypatch.setenv("RESILIENT_BARRIER", "per-run")
    assert batched._Unicycle(x0, 0.033).per_run is not None
    monkeypatch.setenv("RESILIENT_BARRIER", "fast")
    with pytest.raises(ValueError, match="RESILIENT_BARRIER"):
        batched._Unicycle(x0, 0.033)


def test_the_interpreted_certificate_says_it_is_slow_when_numba_is_missing(monkeypatch, caplog) -> None:
    import logging

    monkeypatch.setattr(barrier.kernels, "numba_available", lambda: False)
    barrier.kernel_solver.cache_clear()
    try:
        with caplog.at_level(logging.INFO, logger=barrier.__name__):
            assert barrier.kernel_solver("numpy") is barrier.barrier_kernel.solve_batch_numpy
        assert [r.levelname for r in caplog.records] == ["WARNING"] and "fast" in caplog.records[0].getMessage()
    finally:
        barrier.kernel_solver.cache_clear()
