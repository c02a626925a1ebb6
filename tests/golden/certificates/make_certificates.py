"""Record the official V2 barrier certificates' answers on a fixed probe set (outputs only).

Run in a virtual environment with the testbed's versions and the official
simulator on the path, from the repository root::

    MPLBACKEND=Agg PYTHONPATH=/work/official /work/venv-official/bin/python \\
        tests/golden/certificates/make_certificates.py --official /work/official

It imports the official ``rps.utilities.barrier_certificates``, wraps the
``cvxopt.solvers.qp`` it calls so that each call's ``G``, ``h`` and solver
report are recorded, and writes ``certificates.npz`` (inputs, the QP each call
stated, cvxopt's answer and statistics, the certificate's output) and
``manifest.json`` (official commit, versions, case list) into ``<class>/``
beside this file: the numeric class of the machine (``rps/_numerics.py``:
``plain`` on AVX2 machines, ``fused`` on AVX-512 ones). ``--numerics plain``
reruns itself under ``PLAIN_ENVIRONMENT``, so an AVX-512 machine remakes the
plain class's outputs too (bit for bit).
No official code is stored. ``tests/rps_shim/test_barrier_golden.py`` reads them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
KINDS = ("si", "si_boundary", "uni", "uni_boundary")
FACTORY = {
    "si": "create_si_barrier_certificate",
    "si_boundary": "create_si_barrier_certificate_with_boundary",
    "uni": "create_uni_barrier_certificate",
    "uni_boundary": "create_uni_barrier_certificate_with_boundary",
}
# The SI radius each kind's QP uses with its default parameters.
RADIUS = {"si": 0.15, "si_boundary": 0.15, "uni": 0.15 + 2 * 0.05, "uni_boundary": 0.12 + 2 * 0.03}
ARENA = {"si": (-1.7, 1.7, -1.1, 1.1), "si_boundary": (-1.7, 1.7, -1.1, 1.1),
         "uni": (-1.6, 1.6, -1.0, 1.0), "uni_boundary": (-1.6, 1.6, -1.0, 1.0)}


def spread(rng: np.random.Generator, n: int, radius: float, arena: tuple, close: int) -> np.ndarray:
    """``n`` points (2, n) in the arena, at least ``1.05 radius`` apart, ``close`` of them near a neighbour."""
    x_min, x_max, y_min, y_max = arena
    pts: list[np.ndarray] = []
    while len(pts) < n:
        if pts and len(pts) <= close:
            base = pts[int(rng.integers(len(pts)))]
            ang = rng.uniform(0, 2 * np.pi)
            cand = base + radius * rng.uniform(1.05, 1.4) * np.array([np.cos(ang), np.sin(ang)])
        else:
            cand = np.array([rng.uniform(x_min + 0.1, x_max - 0.1), rng.uniform(y_min + 0.1, y_max - 0.1)])
        if not (x_min + 0.05 < cand[0] < x_max - 0.05 and y_min + 0.05 < cand[1] < y_max - 0.05):
            continue
        if all(np.linalg.norm(cand - p) >= 1.05 * radius for p in pts):
            pts.append(cand)
    return np.array(pts).T


class Recorder:
    """Wraps the official module's ``qp`` and keeps the last call's problem and report."""

    def __init__(self, module) -> None:
        self.module, self.real, self.last = module, module.qp, None
        module.qp = self

    def __call__(self, P, q, G, h, *args, **kwargs):
        sol = self.real(P, q, G, h, *args, **kwargs)
        self.last = {
            "G": np.array(G), "h": np.array(h).ravel(), "q": np.array(q).ravel(),
            "status": sol["status"], "x": np.array(sol["x"]).ravel() if sol["x"] is not None else np.zeros(0),
            "gap": float(sol["gap"]), "relative_gap": float(sol["relative gap"] or np.nan),
            "primal_infeasibility": float(sol["primal infeasibility"]),
            "dual_infeasibility": float(sol["dual infeasibility"]), "iterations": int(sol["iterations"]),
        }
        return sol


def cases(rng: np.random.Generator):
    """(name, kind, params, dx, x, obstacles) tuples: random, near walls, obstacles, failures, edge sizes."""
    for kind in KINDS:
        for n in (2, 3, 5, 8, 13, 20):
            for rep in range(4):
                p = spread(rng, n, RADIUS[kind], ARENA[kind], close=n // 2)
                theta = rng.uniform(-np.pi, np.pi, n)
                x = np.vstack([p, theta]) if kind.startswith("uni") or rep % 2 else p
                scale = rng.choice([0.1, 0.2, 0.4])
                dx = rng.normal(size=(2, n)) * scale
                if kind.startswith("uni"):
                    dx[1] *= 5.0  # angular velocities, rad/s
                yield f"random_{kind}_n{n}_{rep}", kind, {}, dx, x, None
    for kind in ("si_boundary", "uni_boundary"):
        for rep in range(6):
            n = 6
            x_min, x_max, y_min, y_max = ARENA[kind]
            # Points on or just past the wall margins, heading outwards.
            p = np.array([[x_max - 0.05, x_min + 0.07, 0.0, 0.4, -0.6, x_max + 0.02],
                          [0.0, 0.3, y_max - 0.06, y_min + 0.04, 0.1, -0.5]])
            p = p + rng.normal(size=p.shape) * 0.01
            x = np.vstack([p, rng.uniform(-np.pi, np.pi, n)])
            dx = np.array([[0.2, -0.2, 0.0, 0.0, 0.1, 0.2], [0.0, 0.0, 0.2, -0.2, 0.1, 0.0]])
            dx = dx + rng.normal(size=dx.shape) * 0.05
            yield f"walls_{kind}_{rep}", kind, {}, dx, x, None
    for m in (1, 2, 4):
        for rep in range(4):
            n = 7
            p = spread(rng, n, RADIUS["uni_boundary"], ARENA["uni_boundary"], close=2)
            theta = rng.uniform(-np.pi, np.pi, n)
            dxu = np.vstack([rng.uniform(-0.2, 0.2, n), rng.uniform(-2, 2, n)])
            k = rng.choice(n, m, replace=False)
            # Obstacles just ahead of some robots, at about the radius.
            obs = p[:, k] + 0.2 * np.vstack([np.cos(theta[k]), np.sin(theta[k])])
            yield f"obstacles_m{m}_{rep}", "uni_boundary", {}, dxu, np.vstack([p, theta]), obs
    params = {
        "si": {"safety_radius": 0.2, "barrier_gain": 50.0, "magnitude_limit": 0.15},
        "si_boundary": {"safety_radius": 0.1, "barrier_gain": 200.0, "magnitude_limit": 0.3,
                        "boundary_points": [-1.0, 1.2, -0.8, 0.9]},
        "uni": {"barrier_gain": 80.0, "safety_radius": 0.1, "projection_distance": 0.04,
                "velocity_magnitude_limit": 0.25},
        "uni_boundary": {"safety_radius": 0.15, "barrier_gain": 100.0, "projection_distance": 0.05,
                         "velocity_magnitude_limit": 0.15, "boundary_points": [-1.2, 1.2, -0.7, 0.8]},
    }
    for kind in KINDS:
        for rep in range(3):
            n = 9
            p = spread(rng, n, 0.3, (-0.9, 0.9, -0.6, 0.6), close=5)
            x = np.vstack([p, rng.uniform(-np.pi, np.pi, n)])
            dx = rng.normal(size=(2, n)) * 0.2
            yield f"params_{kind}_{rep}", kind, params[kind], dx, x, None
    for kind in KINDS:
        # Coincident points: a zero pair row with a negative bound, infeasible.
        x = np.array([[0.1, 0.1, 0.5], [0.2, 0.2, -0.3], [0.0, 1.0, 2.0]])
        yield f"coincident_{kind}", kind, {}, np.array([[0.1, 0.0, 0.05], [0.0, 0.1, 0.0]]), x, None
        for n in (0, 1):
            x = np.array([[0.3], [0.1], [0.5]])[:, :n]
            yield f"n{n}_{kind}", kind, {}, np.full((2, n), 0.7), x, None


def recorded(module, rng: np.random.Generator):
    """Closed loops under the official certificates; every 12th state of 120 steps (dt 0.033 s)."""
    for kind in KINDS:
        for rep in range(2):
            n = 10 if rep == 0 else 16
            f = getattr(module, FACTORY[kind])()
            p = spread(rng, n, RADIUS[kind] * 1.5, ARENA[kind], close=0)
            theta = rng.uniform(-np.pi, np.pi, n)
            goal = -p if rep == 0 else np.zeros_like(p)  # swap through the centre, or gather
            for step in range(120):
                dxi = np.clip(goal - p, -1.0, 1.0) * 0.5
                if kind.startswith("uni"):
                    x = np.vstack([p, theta])
                    heading = np.vstack([np.cos(theta), np.sin(theta)])
                    along = np.sum(heading * dxi, axis=0)
                    across = np.sum(np.vstack([-heading[1], heading[0]]) * dxi, axis=0)
                    dxu = np.vstack([along, 4.0 * np.arctan2(across, along)])
                    if step % 12 == 0:
                        yield f"recorded_{kind}_{rep}_{step}", kind, {}, dxu.copy(), x.copy(), None
                    out = f(dxu, x)
                    p = p + 0.033 * out[0] * heading
                    theta = theta + 0.033 * out[1]
                else:
                    x = p.copy()
                    if step % 12 == 0:
                        yield f"recorded_{kind}_{rep}_{step}", kind, {}, dxi.copy(), x.copy(), None
                    p = p + 0.033 * f(dxi, x)


def _numerics_module():
    """rps/_numerics.py of this repository, loaded by path (the official rps is the one on sys.path)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("_rps_numerics", HERE.parents[2] / "rps_shim" / "_numerics.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--official", required=True, help="folder holding the official rps package")
    ap.add_argument("--commit", default="b23069e", help="official commit, when PATH is not a git checkout")
    ap.add_argument("--numerics", choices=("native", "plain"), default="native",
                    help="plain: compute as an AVX2 machine would (PLAIN_ENVIRONMENT)")
    args = ap.parse_args(argv)
    numerics = _numerics_module()
    if args.numerics == "plain" and any(os.environ.get(k) != v for k, v in numerics.PLAIN_ENVIRONMENT.items()):
        # The variables act when numpy loads: start again under them.
        os.execve(sys.executable, [sys.executable, *sys.argv], {**os.environ, **numerics.PLAIN_ENVIRONMENT})
    out_dir = HERE / numerics.numeric_class()
    out_dir.mkdir(exist_ok=True)
    sys.path.insert(0, str(Path(args.official).resolve()))
    import cvxopt
    import rps.utilities.barrier_certificates as bc

    assert Path(bc.__file__).resolve().is_relative_to(Path(args.official).resolve()), bc.__file__
    rec = Recorder(bc)
    rng = np.random.default_rng(20261217)
    arrays: dict[str, np.ndarray] = {}
    names = []
    probe = list(cases(rng)) + list(recorded(bc, rng))
    for name, kind, params, dx, x, obs in probe:
        f = getattr(bc, FACTORY[kind])(**{k: (np.array(v) if k == "boundary_points" else v)
                                          for k, v in params.items()})
        rec.last = None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = f(dx, x, obs) if obs is not None else f(dx, x)
        entry = {"name": name, "kind": kind, "params": params, "identity": out is dx,
                 "warnings": [str(w.message) for w in caught], "solved": rec.last is not None}
        names.append(entry)
        k = len(names) - 1
        arrays[f"{k}/dx"], arrays[f"{k}/x"], arrays[f"{k}/out"] = dx, x, np.asarray(out)
        if obs is not None:
            arrays[f"{k}/obstacles"] = obs
        if rec.last is not None:
            last = rec.last
            entry.update({key: last[key] for key in ("status", "gap", "relative_gap", "primal_infeasibility",
                                                      "dual_infeasibility", "iterations")})
            for key in ("G", "h", "q", "x"):
                arrays[f"{k}/qp_{key}"] = last[key]
    # _solve_qp as an official example calls it: one agent, its own rows.
    for rep in range(3):
        vhat = rng.normal(size=2) * 0.3
        A = np.vstack([rng.normal(size=(3, 2)), [[1, 0], [0, 1], [-1, 0], [0, -1]]])
        b = np.concatenate([rng.uniform(-0.05, 0.1, 3), np.full(4, 0.2)])
        out = bc._solve_qp(1, vhat, A, b)
        names.append({"name": f"solve_qp_{rep}", "kind": "_solve_qp", "params": {}, "none": out is None})
        k = len(names) - 1
        arrays[f"{k}/vhat"], arrays[f"{k}/A"], arrays[f"{k}/b"] = vhat, A, b
        arrays[f"{k}/out"] = np.zeros(0) if out is None else out
    # An infeasible problem: None.
    out = bc._solve_qp(1, np.zeros(2), np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-0.1, -0.1]))
    names.append({"name": "solve_qp_infeasible", "kind": "_solve_qp", "params": {}, "none": out is None})
    k = len(names) - 1
    arrays[f"{k}/vhat"], arrays[f"{k}/A"] = np.zeros(2), np.array([[1.0, 0.0], [-1.0, 0.0]])
    arrays[f"{k}/b"], arrays[f"{k}/out"] = np.array([-0.1, -0.1]), np.zeros(0)

    np.savez_compressed(out_dir / "certificates.npz", **arrays)
    commit = subprocess.run(["git", "-C", args.official, "rev-parse", "HEAD"], capture_output=True, text=True,
                            check=False)
    manifest = {
        "official_commit": commit.stdout.strip() or args.commit,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cvxopt": cvxopt.__version__,
        "cvxopt_options": {k: bc.options[k] for k in ("show_progress", "reltol", "feastol", "maxiters")},
        "numeric_class": numerics.numeric_class(),
        "cases": names,
    }
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"{len(names)} cases written to {out_dir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
