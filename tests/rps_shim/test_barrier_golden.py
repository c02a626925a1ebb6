"""The four certificates and ``_solve_qp`` against the official V2 module's recorded answers.

``tests/golden/certificates/<class>/`` holds the official module's outputs on 228
probes (random, near the walls, with obstacles, with other parameters,
closed-loop states, infeasible and fewer than two robots), recorded by
``make_certificates.py`` in the official's environment (numpy 2.2.6, cvxopt
1.3.2). Two modes are checked:

* ``solver='testbed'``: the same QP (rows bit for bit) and the same answers to
  1e-9, the same warnings, the input object itself for N < 2, and the
  official's closed loops rerun step by step to 1e-9 (measured: at most
  9e-13 after 108 steps);
* ``solver='exact'``: our answer lies within the official solver's own error
  of the official answer. cvxopt's iterate ``x`` is primal feasible
  (``primal infeasibility`` ~1e-13 here) and the objective ``|u - u_hat|^2``
  is 2-strongly convex, so ``|x - x*|^2 <= F(x) - F(x*) <= gap + |r|^2/4``
  with cvxopt's reported duality gap and dual residual ``r``: the official
  answer is within ``sqrt(gap + |r|^2/4)`` of the exact optimum ``x*``
  (0.5-8e-2 m/s on these probes, reltol = 1e-2), and ours must be within
  that of the official's. Measured: at most 0.51 of the bound.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import rps.utilities.barrier_certificates as bc
from rps._numerics import numeric_class
from rps.errors import BarrierCertificateWarning
from rps.utilities._qp import testbed as tb

# One recording per numeric class (rps._numerics): the official's QP rows differ in the last bits between
# AVX2 and AVX-512 machines (its np.dot and scalar pow), and ours must follow the official on each.
GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "certificates" / numeric_class()
if not GOLDEN.is_dir():
    pytest.skip(f"no official certificates recorded for numeric class {numeric_class()!r} (make_certificates.py)",
                allow_module_level=True)
MANIFEST = json.loads((GOLDEN / "manifest.json").read_text())
DATA = np.load(GOLDEN / "certificates.npz")
FACTORY = {
    "si": bc.create_si_barrier_certificate,
    "si_boundary": bc.create_si_barrier_certificate_with_boundary,
    "uni": bc.create_uni_barrier_certificate,
    "uni_boundary": bc.create_uni_barrier_certificate_with_boundary,
}
DEFAULTS = {  # (SI radius, gain, limit, boundary, projection distance) with the factories' defaults
    "si": (0.15, 100.0, 0.2, None, None),
    "si_boundary": (0.15, 100.0, 0.2, np.array([-1.7, 1.7, -1.1, 1.1]), None),
    "uni": (0.15 + 2 * 0.05, 100.0, 0.2, None, 0.05),
    "uni_boundary": (0.12 + 2 * 0.03, 150.0, 0.2, np.array([-1.6, 1.6, -1.0, 1.0]), 0.03),
}
CASES = [(k, c) for k, c in enumerate(MANIFEST["cases"]) if c["kind"] != "_solve_qp"]


def _params(case: dict) -> dict:
    return {k: (np.array(v) if k == "boundary_points" else v) for k, v in case["params"].items()}


def _call(k: int, case: dict, solver: str):
    """The certificate's output on case ``k``, the warnings it raised and its ``dx`` argument."""
    f = FACTORY[case["kind"]](**_params(case), solver=solver)
    dx, x = DATA[f"{k}/dx"], DATA[f"{k}/x"]
    obs = DATA[f"{k}/obstacles"] if f"{k}/obstacles" in DATA else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = f(dx, x, obs) if obs is not None else f(dx, x)
    return out, [w for w in caught if issubclass(w.category, BarrierCertificateWarning)], dx


def _qp_points(k: int, case: dict) -> tuple[np.ndarray, tuple]:
    """The SI points the official QP was stated at (obstacles appended) and its row parameters."""
    r, gain, limit, boundary, d = DEFAULTS[case["kind"]]
    p = case["params"]
    if case["kind"].startswith("uni"):
        d = p.get("projection_distance", d)
        r = p.get("safety_radius", r - 2 * DEFAULTS[case["kind"]][4]) + 2 * d
        limit = p.get("velocity_magnitude_limit", limit)
    else:
        r, limit = p.get("safety_radius", r), p.get("magnitude_limit", limit)
    gain = p.get("barrier_gain", gain)
    if "boundary_points" in p:
        boundary = np.array(p["boundary_points"])
    x = DATA[f"{k}/x"]
    pts = tb.si_points(x, d) if d is not None else x
    if f"{k}/obstacles" in DATA:
        pts = np.hstack((pts, DATA[f"{k}/obstacles"]))
    return pts, (r, gain, limit, boundary, d)


def test_manifest_names_the_official_and_its_versions():
    assert MANIFEST["official_commit"].startswith("b23069e")
    assert (MANIFEST["numpy"], MANIFEST["cvxopt"]) == ("2.2.6", "1.3.2")
    assert MANIFEST["cvxopt_options"] == tb.OFFICIAL_OPTIONS
    assert len(CASES) > 200


def test_import_sets_the_official_cvxopt_options():
    from cvxopt import solvers

    for key, value in tb.OFFICIAL_OPTIONS.items():
        assert solvers.options[key] == value


def _case_id(value) -> str:
    return str(value) if isinstance(value, int) else value["name"]


@pytest.mark.parametrize("k,case", [c for c in CASES if c[1]["solved"]], ids=_case_id)
def test_testbed_states_the_official_qp_bit_for_bit(k, case):
    pts, (r, gain, limit, boundary, _) = _qp_points(k, case)
    A, b = tb.si_problem(pts, r, gain, limit, boundary)
    assert np.array_equal(A, DATA[f"{k}/qp_G"])
    assert np.array_equal(b, DATA[f"{k}/qp_h"])


#: Where cvxopt diverges (4 infeasible problems: duality gaps 4e83 to 1e107) its last iterate is noise of the
#: BLAS it was built with: on an AVX-512 machine cvxopt 1.3.3 itself (RPS_QP=cvxopt), like our clone, ends
#: 0.16 m/s from the official's 1.3.2 on coincident_si (equal on AVX2 machines). Compared on the plain class only.
DIVERGED_GAP = 1e6


def test_testbed_answers_match_the_official():
    worst = 0.0
    compared = 0
    for k, case in CASES:
        out, caught, dx = _call(k, case, "testbed")
        assert [str(w.message) for w in caught] == case["warnings"], case["name"]
        assert (out is dx) == case["identity"], case["name"]
        assert out.shape == DATA[f"{k}/out"].shape, case["name"]
        if case.get("gap", 0.0) > DIVERGED_GAP and MANIFEST["numeric_class"] != "plain":
            continue
        compared += 1
        worst = max(worst, float(np.max(np.abs(out - DATA[f"{k}/out"]), initial=0.0)))
    # Measured: 0 in the official's environment, ~1e-12 here (cvxopt 1.3.3, numpy 2.4), 1.4e-11 on AVX-512.
    assert worst <= 1e-9
    assert compared >= len(CASES) - 4


def test_exact_lies_within_the_official_solvers_error():
    checked = 0
    for k, case in CASES:
        if not case["solved"] or case["status"] != "optimal" or not np.isfinite(case["gap"]):
            continue
        if case["name"].startswith("coincident_si"):
            continue  # infeasible: test_exact_reports_infeasible_problems
        out, caught, _ = _call(k, case, "exact")
        assert not caught, case["name"]
        n = out.shape[1]
        _, (*_, d) = _qp_points(k, case)
        ours = tb.uni_to_si_velocities(out, DATA[f"{k}/x"], d) if d is not None else out
        official = DATA[f"{k}/qp_x"].reshape(-1, 2).T[:, :n]
        assert case["primal_infeasibility"] < 1e-9, case["name"]
        # Dual residual r = P x + q + G'z (cvxopt reports it relative to max(1, |q|)): min_x L(x, z) =
        # L(x, z) - |r|^2 / 4 for the Hessian 2 I, so F(x) - F(x*) <= gap + |r|^2 / 4.
        r = case["dual_infeasibility"] * max(1.0, float(np.linalg.norm(DATA[f"{k}/qp_q"])))
        bound = np.sqrt(case["gap"] + r * r / 4)
        assert np.linalg.norm(ours - official) <= bound * (1 + 1e-6) + 1e-9, case["name"]
        checked += 1
    assert checked >= 200


def test_exact_reports_infeasible_problems():
    """Coincident SI points make a zero pair row with a negative bound: no velocity satisfies it.

    cvxopt reports 'optimal' with a duality gap of ~1e109 (its relative gap is
    tiny) and the official returns that iterate; the exact mode warns and
    commands zero velocity, the testbed mode returns the official's iterate.
    """
    for k, case in CASES:
        if not case["name"].startswith("coincident_si"):
            continue
        assert case["gap"] > 1e30
        out, caught, _ = _call(k, case, "exact")
        assert len(caught) == 1 and np.array_equal(out, np.zeros_like(out)), case["name"]


def test_fewer_than_two_robots_return_the_input_object():
    for k, case in CASES:
        if case["name"].startswith(("n0_", "n1_")):
            for solver in ("exact", "testbed"):
                out, caught, dx = _call(k, case, solver)
                assert out is dx and not caught and case["identity"]


def test_solve_qp_matches_the_official():
    for k, case in enumerate(MANIFEST["cases"]):
        if case["kind"] != "_solve_qp":
            continue
        out = bc._solve_qp(1, DATA[f"{k}/vhat"], DATA[f"{k}/A"], DATA[f"{k}/b"])
        assert (out is None) == case["none"], case["name"]
        if out is not None:
            assert out.shape == (2, 1)
            assert np.max(np.abs(out - DATA[f"{k}/out"])) <= 1e-9


def _recorded_loops():
    """The official closed loops of the golden set: {(kind, rep): {step: case index}}."""
    loops: dict = {}
    for k, case in CASES:
        if case["name"].startswith("recorded_"):
            kind, rep, step = case["name"][len("recorded_"):].rsplit("_", 2)
            loops.setdefault((kind, int(rep)), {})[int(step)] = k
    return loops


@pytest.mark.parametrize("loop", sorted(_recorded_loops()), ids=lambda v: f"{v[0]}-{v[1]}")
def test_testbed_closed_loops_follow_the_official(loop):
    """The golden set's closed loops (120 steps, as make_certificates.recorded) rerun in the testbed mode.

    Every 12th state and nominal command must match the official's run to 1e-9.
    """
    kind, rep = loop
    steps = _recorded_loops()[loop]
    f = FACTORY[kind](solver="testbed")
    x0 = DATA[f"{steps[0]}/x"]
    p, theta = x0[:2].copy(), (x0[2].copy() if kind.startswith("uni") else None)
    goal = -p if rep == 0 else np.zeros_like(p)
    worst = 0.0
    for step in range(120):
        dxi = np.clip(goal - p, -1.0, 1.0) * 0.5
        if theta is not None:
            x = np.vstack([p, theta])
            heading = np.vstack([np.cos(theta), np.sin(theta)])
            along = np.sum(heading * dxi, axis=0)
            across = np.sum(np.vstack([-heading[1], heading[0]]) * dxi, axis=0)
            dx = np.vstack([along, 4.0 * np.arctan2(across, along)])
        else:
            x, dx = p.copy(), dxi
        if step in steps:
            k = steps[step]
            worst = max(worst, float(np.max(np.abs(x - DATA[f"{k}/x"]))), float(np.max(np.abs(dx - DATA[f"{k}/dx"]))))
        out = f(dx, x)
        if theta is not None:
            p = p + 0.033 * out[0] * heading
            theta = theta + 0.033 * out[1]
        else:
            p = p + 0.033 * out
    assert len(steps) == 10
    assert worst <= 1e-9
