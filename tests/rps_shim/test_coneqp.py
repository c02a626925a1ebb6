"""The cvxopt clone ``rps.utilities._qp.coneqp`` against ``cvxopt.solvers.qp``, and the start-up drive on it.

(a) A corpus of certificate QPs (recorded from real start-up drives, and
stated by the official problem builder for SI and unicycle-mapped teams of
2 to 20, with and without walls, tight and near-infeasible): the same status,
iteration count and ``x`` as cvxopt (to 1e-10, and in fact bit for bit).
(b) Start-up drives with the clone and with ``RPS_QP=cvxopt``: the same step
count, poses and random states; the vectorised deadlock logic against the
one-by-one loop. (c) The fallback to cvxopt where the clone does not model
the call. A negative control shows that a wrong step rule fails (a).
"""

from __future__ import annotations

import contextlib
import io
import random
import re

import numpy as np
import pytest
import rps.robotarium as robotarium
from cvxopt import matrix, solvers, sparse, spmatrix
from rps import _startup
from rps._environment import qp_backend
from rps.errors import ArgumentError
from rps.utilities import barrier_certificates  # noqa: F401 - sets the official cvxopt options
from rps.utilities._qp import coneqp, testbed
from rps.utilities.controllers import create_pose_controller_hybrid


@pytest.fixture(autouse=True)
def _official_options():
    """Every test starts from the official options and leaves them so (cvxopt's options are global)."""
    saved = dict(solvers.options)
    solvers.options.clear()
    testbed.set_official_options()
    yield
    solvers.options.clear()
    solvers.options.update(saved)


# ------------------------------------------------------------------ corpus
def _stated(x: np.ndarray, dxi: np.ndarray, radius: float, boundary: list | None) -> tuple:
    """The official SI problem as cvxopt arguments ``(P, q, G, h)``."""
    n = x.shape[1]
    A, b = testbed.si_problem(x, radius, 100.0, 0.2, boundary)
    return testbed._objective(2 * n), matrix(-2.0 * dxi.reshape(-1, order="F")), matrix(A), matrix(b)


def _random_team(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    return np.vstack([rng.uniform(-spread, spread, n), rng.uniform(-0.6 * spread, 0.6 * spread, n),
                      rng.uniform(-np.pi, np.pi, n)])


def _stated_corpus() -> list[tuple]:
    """SI and unicycle-mapped problems, N = 2..20, with and without walls, loose, tight and near-infeasible."""
    rng = np.random.default_rng(20261217)
    walls = [-1.6, 1.6, -1.0, 1.0]
    corpus = []
    for n in range(2, 21):
        for case in range(4):
            x = _random_team(rng, n, 1.4 if case < 2 else 0.5)
            boundary = walls if case % 2 else None
            if case == 3:  # robots 0 and 1 0.16 m apart, inside the 0.17 m radius (h < 0)
                x[:2, 1] = x[:2, 0] + 0.16 * np.array([np.cos(x[2, 0]), np.sin(x[2, 0])])
            dxi = rng.normal(0.0, 0.15, (2, n))
            corpus.append(_stated(x, dxi, 0.17, boundary))
            # The unicycle certificate's problem: SI points 5 cm ahead, radius 0.15 + 2 d.
            dxu = np.vstack([rng.uniform(-0.2, 0.2, n), rng.uniform(-2.0, 2.0, n)])
            xi = testbed.si_points(x, 0.05)
            corpus.append(_stated(xi, testbed.uni_to_si_velocities(dxu, x, 0.05), 0.25, boundary))
    return corpus


def _recorded_corpus(monkeypatch: pytest.MonkeyPatch) -> list[tuple]:
    """Every fourth QP of three short start-up drives (real poses and commands, robots on adjacent chargers)."""
    recorded = []
    real = coneqp.qp

    def recorder(P, q, G, h, *args, **kwargs):
        recorded.append((P, matrix(q), matrix(G), matrix(h)))
        return real(P, q, G, h, *args, **kwargs)

    monkeypatch.setattr(coneqp, "qp", recorder)
    for seed, n in ((0, 3), (1, 6), (2, 10)):
        _short_drive(seed, n)
    monkeypatch.setattr(coneqp, "qp", real)
    return recorded[::4]


def _short_drive(seed: int, n: int) -> robotarium.Robotarium:
    """A start-up to goals 0.3 m in front of the chargers (about 150 steps); the printed lines swallowed."""
    random.seed(seed)
    np.random.seed(seed)
    goals = _startup.charger_poses(n)
    goals[1] -= np.sign(goals[1]) * 0.3
    goals[2] = 0.0
    random.seed(seed)
    np.random.seed(seed)
    with contextlib.redirect_stdout(io.StringIO()):
        return robotarium.Robotarium(number_of_robots=n, show_figure=False, sim_in_real_time=False,
                                     initial_conditions=goals)


def _compare(corpus: list[tuple]) -> list[str]:
    """Disagreements of the clone with cvxopt on ``corpus`` (empty when all agree to 1e-10)."""
    bad = []
    for k, (P, q, G, h) in enumerate(corpus):
        try:
            ref = solvers.qp(P, q, G, h)
        except ValueError as exc:  # e.g. cvxopt's domain error on a near-infeasible problem: the clone's too
            with pytest.raises(ValueError, match=re.escape(str(exc))):
                coneqp.qp(P, q, G, h)
            continue
        ours = coneqp.qp(P, q, G, h)
        xr, xo = np.array(ref["x"]).ravel(), np.array(ours["x"]).ravel()
        scale = max(1.0, float(np.abs(xr).max()))
        if ref["status"] != ours["status"] or ref["iterations"] != ours["iterations"]:
            bad.append(f"{k}: {ref['status']}/{ref['iterations']} vs {ours['status']}/{ours['iterations']}")
        elif np.abs(xr - xo).max() > 1e-10 * scale:
            bad.append(f"{k}: |dx| = {np.abs(xr - xo).max():.3g}")
    return bad


def test_clone_matches_cvxopt_on_stated_corpus():
    corpus = _stated_corpus()
    assert len(corpus) == 2 * 4 * 19
    assert _compare(corpus) == []


def test_clone_matches_cvxopt_on_recorded_startups(monkeypatch):
    corpus = _recorded_corpus(monkeypatch)
    assert len(corpus) > 50
    assert _compare(corpus) == []


def test_clone_is_bit_identical_and_fast_path_taken(monkeypatch):
    """The fast path answers (no fallback) and every returned number is cvxopt's, bit for bit."""
    fallbacks = []
    real = solvers.qp
    monkeypatch.setattr(solvers, "qp", lambda *a, **k: fallbacks.append(1) or real(*a, **k))
    corpus = _stated_corpus()[::3]
    solved = 0
    for P, q, G, h in corpus:
        try:
            ref = real(P, q, G, h)
        except ValueError:
            continue  # cvxopt raises (domain error): the clone falls back to it, see _compare
        if ref["status"] != "optimal":
            continue  # infeasible, 'unknown' after maxiters: the clone falls back to cvxopt
        solved += 1
        ours = coneqp.qp(P, q, G, h)
        assert not fallbacks
        for key in ("x", "s", "z"):
            assert np.array_equal(np.array(ref[key]), np.array(ours[key])), key
        for key in ("status", "iterations", "gap", "relative gap", "primal objective", "dual objective",
                    "primal infeasibility", "dual infeasibility", "primal slack", "dual slack"):
            assert ref[key] == ours[key], key
    assert solved > 0.75 * len(corpus)


@pytest.mark.parametrize(
    "options",
    [
        {"show_progress": False},  # cvxopt's defaults: tight tolerances, more iterations
        {"show_progress": False, "refinement": 2},
        {"show_progress": False, "use_correction": False},
        {"show_progress": False, "abstol": 1e-9, "reltol": 1e-9, "feastol": 1e-9},
    ],
)
def test_clone_matches_cvxopt_under_other_modelled_options(options):
    solvers.options.clear()
    solvers.options.update(options)
    corpus = _stated_corpus()[::5]
    assert _compare(corpus) == []


def test_dense_objective_matches():
    P, q, G, h = _stated_corpus()[40]
    dense = matrix(np.array(matrix(P)))
    assert _compare([(dense, q, G, h)]) == []


def test_negative_control_wrong_step_rule_fails(monkeypatch):
    """A step of 0.98 instead of cvxopt's 0.99 to the boundary: the corpus check catches it."""
    monkeypatch.setattr(coneqp, "_STEP", 0.98)
    corpus = _stated_corpus()[::4]
    assert len(_compare(corpus)) > len(corpus) // 2


# ------------------------------------------------------------------ fallback
def _one_problem() -> tuple:
    return _stated_corpus()[10]


@pytest.mark.parametrize(
    "extra",
    [
        {"show_progress": True},
        {"debug": True},
        {"kktreg": 1e-9},
        {"maxiters": 3},  # cvxopt's 'unknown' status
        {"glpk": {}},  # a key the clone does not model
        {"maxiters": 0},  # a value cvxopt rejects (ValueError from cvxopt itself)
    ],
)
def test_fallback_when_not_modelled(extra, capsys):
    P, q, G, h = _one_problem()
    solvers.options.update(extra)
    assert coneqp.solve(P, q, G, h, solvers.options) is None
    try:
        ref = solvers.qp(P, q, G, h)
    except ValueError as exc:
        with pytest.raises(ValueError, match=re.escape(str(exc))):
            coneqp.qp(P, q, G, h)
        return
    printed = capsys.readouterr().out
    ours = coneqp.qp(P, q, G, h)
    assert capsys.readouterr().out == printed  # show_progress prints cvxopt's own table
    assert ours["status"] == ref["status"] and ours["iterations"] == ref["iterations"]
    assert np.array_equal(np.array(ours["x"]), np.array(ref["x"]))


def test_fallback_for_inputs_not_modelled():
    P, q, G, h = _one_problem()
    options = solvers.options
    assert coneqp.solve(P, q, sparse(G), h, options) is None  # sparse G
    bad_h = matrix(h)
    bad_h[0] = float("nan")
    assert coneqp.solve(P, q, G, bad_h, options) is None
    assert coneqp.solve(P, q, G[:0, :], h[:0], options) is None  # no inequality
    # Equality constraints and custom keywords go to cvxopt (answer equal to cvxopt's).
    A = matrix(1.0, (1, q.size[0]))
    b = matrix(0.0, (1, 1))
    ref = solvers.qp(P, q, G, h, A, b)
    ours = coneqp.qp(P, q, G, h, A, b)
    assert np.array_equal(np.array(ours["x"]), np.array(ref["x"]))
    assert coneqp.qp(P, q, G, h, kktsolver="ldl")["status"] == "optimal"


def test_singular_system_falls_back():
    """A rank-deficient ``P + G'G`` (zero objective, one row): cvxopt's ValueError, from cvxopt itself."""
    n = 4
    P = spmatrix(0.0, range(n), range(n), (n, n))
    G = matrix(0.0, (1, n))
    G[0, 0] = 1.0
    q, h = matrix(0.0, (n, 1)), matrix(1.0, (1, 1))
    assert coneqp.solve(P, q, G, h, solvers.options) is None
    with pytest.raises(ValueError, match="Rank"):
        coneqp.qp(P, q, G, h)


# ------------------------------------------------------------------ switch
def test_qp_backend_switch():
    assert qp_backend({}) == "clone"
    assert qp_backend({"RPS_QP": " "}) == "clone"
    assert qp_backend({"RPS_QP": "CVXOPT"}) == "cvxopt"
    with pytest.raises(ArgumentError, match="RPS_QP"):
        qp_backend({"RPS_QP": "mosek"})


def test_solve_qp_backends_agree(monkeypatch):
    rng = np.random.default_rng(3)
    x = _random_team(rng, 6, 0.6)
    A, b = testbed.si_problem(x, 0.17, 100.0, 0.2, None)
    dxi = rng.normal(0.0, 0.15, (2, 6))
    ours = testbed.solve_qp(6, dxi, A, b)
    monkeypatch.setenv("RPS_QP", "cvxopt")
    assert np.array_equal(testbed.solve_qp(6, dxi, A, b), ours)
    assert np.array_equal(testbed.solve_qp(6, dxi, A, b, backend="clone"), ours)
    with pytest.raises(ArgumentError, match="backend"):
        testbed.solve_qp(6, dxi, A, b, backend="fast")


# ------------------------------------------------------------------ start-up drive
def _drive_record(monkeypatch: pytest.MonkeyPatch, backend: str, seed: int, n: int, *, vectorised: bool = True):
    monkeypatch.setenv("RPS_QP", backend)
    monkeypatch.setattr(_startup, "_VECTORISED", vectorised)
    r = _short_drive(seed, n)
    state = np.random.get_state()
    return r._iteration, r._poses.copy(), state[1].copy(), state[2:], random.getstate()


@pytest.mark.parametrize(("seed", "n"), [(4, 2), (5, 5), (6, 9)])
def test_startup_clone_equals_cvxopt(monkeypatch, seed, n):
    steps, poses, key, rest, py = _drive_record(monkeypatch, "clone", seed, n)
    steps_c, poses_c, key_c, rest_c, py_c = _drive_record(monkeypatch, "cvxopt", seed, n, vectorised=False)
    assert steps == steps_c
    np.testing.assert_allclose(poses, poses_c, rtol=0, atol=1e-9)
    assert np.array_equal(poses, poses_c)  # in fact bit for bit
    assert np.array_equal(key, key_c) and rest == rest_c and py == py_c


def _deadlock_scene(seed: int, n: int):
    """Random poses, goals and deadlock bookkeeping that reach every branch of the deadlock logic."""
    rng = np.random.default_rng(seed)
    np.random.seed(seed)
    x = _random_team(rng, n, 1.2)
    goals = x + np.vstack([rng.normal(0, 0.05, (2, n)), rng.normal(0, 0.3, n)])
    goals[:, ::4] = _random_team(rng, n, 1.2)[:, ::4]
    # Every third robot a few mm from its goal position, heading off: with the flag set it turns and clears it.
    goals[:2, 1::3] = x[:2, 1::3] + rng.normal(0, 0.005, (2, len(range(1, n, 3))))
    goals[2, 1::3] = x[2, 1::3] + 0.5
    d = _startup._Deadlocks(x, np.array([-1.6, 1.6, -1.0, 1.0]))
    d.last = x + np.vstack([rng.normal(0, 0.08, (2, n)), np.zeros(n)])
    d.timers = rng.integers(0, 400, n)
    d.waypointing = rng.random(n) < 0.4
    active = rng.random(n) < 0.9
    return x, goals, d, active


def test_vectorised_deadlocks_equal_one_by_one():
    """Eight scenes; the batched call with flag 0 (after a call cleared the flag) is taken in some of them."""
    cleared = 0
    for seed in range(8):
        cleared += _check_deadlock_scene(seed)
    assert 0 < cleared < 8


def _check_deadlock_scene(seed: int) -> bool:
    n = 12
    x, goals, d_ref, active = _deadlock_scene(seed, n)
    _, _, d_vec, _ = _deadlock_scene(seed, n)
    ctrl_ref = create_pose_controller_hybrid(angular_velocity_limit=np.pi / 3.0, position_epsilon=0.03,
                                             position_error=0.05, rotation_error=0.1)
    ctrl_vec = create_pose_controller_hybrid(angular_velocity_limit=np.pi / 3.0, position_epsilon=0.03,
                                             position_error=0.05, rotation_error=0.1)
    step = 300
    np.random.seed(seed)
    dxu_ref = ctrl_ref(x, goals)  # the team call precedes the one-robot calls, as in the drive
    for i in range(n):
        if active[i]:
            d_ref.command(i, x, goals, dxu_ref, step, ctrl_ref)
    state_ref = np.random.get_state()
    np.random.seed(seed)
    dxu_vec, _ = ctrl_vec(x, goals, np.ones(n))
    flags_given = []

    def recorded(states, poses, in_approach_state):
        flags_given.append(float(np.max(in_approach_state)))
        return ctrl_vec(states, poses, in_approach_state)

    called = d_vec.commands(x, goals, dxu_vec, step, recorded, active)
    assert called
    assert np.array_equal(dxu_vec, dxu_ref)
    for attr in ("timers", "last", "waypointing", "waypoints"):
        assert np.array_equal(getattr(d_vec, attr), getattr(d_ref, attr)), attr
    state_vec = np.random.get_state()
    assert np.array_equal(state_vec[1], state_ref[1]) and state_vec[2:] == state_ref[2:]
    return 0.0 in flags_given
