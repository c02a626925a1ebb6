"""Write ``tests/golden/`` from the official Robotarium simulator V2.

Runs the probes of ``tests/golden/probes.py`` (our own calls of the public V2 API) in a
subprocess whose ``sys.path`` starts with the official package, under an interpreter that
has the testbed's versions, and stores only their outputs:

- ``tests/golden/<class>/golden.npz``: the arrays (``np.savez_compressed``, no pickled objects),
- ``tests/golden/<class>/golden.json``: every other output and each output's kind, dtype and shape,
- ``tests/golden/<class>/manifest.json``: the official commit, the versions used, the probe count.

``<class>`` is the numeric class of the machine (:mod:`rps._numerics`: ``plain`` on AVX2
machines, ``fused`` on AVX-512 ones), the last bits numpy and OpenBLAS give there. On an
AVX-512 machine ``--numerics plain`` runs the official under ``PLAIN_ENVIRONMENT``, which
reproduces the plain class's outputs bit for bit, so both sets can be remade on one machine.

Usage::

    python scripts/make_golden.py --official /work/official --commit b23069e \\
        --python /work/venv-official/bin/python

Without ``--out`` the outputs go to ``tests/golden/<class>/``. ``--official`` is the folder
that holds the official ``rps/`` package (or that package itself). The commit is read
with git when that folder is a checkout, otherwise it must be given with ``--commit``.
The script refuses to write when the interpreter's versions differ from the testbed's
(numpy 2.2.6, scipy 1.15.3, matplotlib 3.10.8, cvxopt 1.3.2) unless ``--allow-versions``
is given.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["TESTBED_VERSIONS", "main", "official_environment", "numeric_class_of"]

ROOT = Path(__file__).resolve().parents[1]
PROBES = ROOT / "tests" / "golden" / "probes.py"
GOLDEN = ROOT / "tests" / "golden"
NUMERICS = ROOT / "rps_shim" / "_numerics.py"

#: The package versions of the Robotarium testbed's Python environment.
TESTBED_VERSIONS = {"numpy": "2.2.6", "scipy": "1.15.3", "matplotlib": "3.10.8", "cvxopt": "1.3.2"}

_OUTPUTS = ("golden.npz", "golden.json", "manifest.json")


def _official_root(path: Path) -> Path:
    """The folder to put on ``sys.path`` so that ``import rps`` finds the official package."""
    path = path.resolve()
    if (path / "rps" / "robotarium.py").is_file():
        return path
    if (path / "robotarium.py").is_file() and path.name == "rps":
        return path.parent
    raise SystemExit(f"--official: no official rps package (rps/robotarium.py) under {path}")


def _git_commit(path: Path) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(path), "rev-parse", "HEAD"], capture_output=True, text=True,
                             check=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def _git_dirty(path: Path) -> bool:
    out = subprocess.run(["git", "-C", str(path), "status", "--porcelain", "--", "rps"], capture_output=True,
                         text=True, timeout=30)
    return bool(out.stdout.strip())


def official_environment(root: Path, numerics: str) -> dict[str, str]:
    """The environment of the official run: its package first, Agg, none of our RPS_ switches."""
    env = dict(os.environ, PYTHONPATH=str(root), MPLBACKEND="Agg", PYTHONHASHSEED="0")
    for name in [k for k in env if k.startswith("RPS_")]:
        del env[name]  # our switches must not reach the official run
    if numerics == "plain":
        env.update(_plain_environment())
    return env


def _plain_environment() -> dict[str, str]:
    spec = importlib.util.spec_from_file_location("_rps_numerics", NUMERICS)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return dict(module.PLAIN_ENVIRONMENT)


def numeric_class_of(python: str, env: dict[str, str], cwd: str) -> str:
    """The numeric class of ``python`` under ``env`` (rps/_numerics.py, loaded by path in that interpreter)."""
    code = (
        "import importlib.util, sys\n"
        "spec = importlib.util.spec_from_file_location('_rps_numerics', sys.argv[1])\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "print(m.numeric_class())\n"
    )
    out = subprocess.run([python, "-c", code, str(NUMERICS)], cwd=cwd, env=env, capture_output=True, text=True,
                         check=True, timeout=120)
    return out.stdout.strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write tests/golden/ from the official Robotarium simulator.")
    parser.add_argument("--official", required=True, type=Path, help="folder holding the official rps/ package")
    parser.add_argument("--python", default=sys.executable, help="interpreter with the testbed's versions")
    parser.add_argument("--commit", default=None, help="official commit, when --official is not a git checkout")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default tests/golden/<class>)")
    parser.add_argument("--numerics", choices=("native", "plain"), default="native",
                        help="plain: run the official as an AVX2 machine would (PLAIN_ENVIRONMENT)")
    parser.add_argument("--allow-versions", action="store_true", help="write even if versions differ from the testbed")
    parser.add_argument("--only", default="", help="run only probes whose id contains this text (for trials)")
    args = parser.parse_args(argv)

    if args.only and args.out is None:
        raise SystemExit("--only writes a partial probe set: give an --out outside tests/golden")
    root = _official_root(args.official)
    python = shutil.which(args.python) if os.sep not in args.python else str(Path(args.python).absolute())
    if python is None or not Path(python).is_file():
        raise SystemExit(f"--python: no interpreter at {args.python}")
    commit = _git_commit(root)
    if commit is not None and _git_dirty(root):
        raise SystemExit(f"--official: {root} has local changes under rps/; golden outputs need a clean commit")
    if commit is None:
        if not args.commit:
            raise SystemExit("--official is not a git checkout: give the official commit with --commit")
        commit = args.commit
    elif args.commit and not commit.startswith(args.commit):
        raise SystemExit(f"--commit {args.commit} differs from the checkout's HEAD {commit}")

    with tempfile.TemporaryDirectory(prefix="golden-") as tmp:
        env = official_environment(root, args.numerics)
        numeric = numeric_class_of(python, env, tmp)
        if args.out is None:
            args.out = GOLDEN / numeric
        cmd = [python, str(PROBES), "--out", tmp]
        if args.only:
            cmd += ["--only", args.only]
        # run from the empty folder so that no other `rps` shadows the official one
        subprocess.run(cmd, cwd=tmp, env=env, check=True)
        meta = json.loads((Path(tmp) / "golden.json").read_text())
        used = meta["environment"]
        if Path(meta["rps_path"]).resolve() != (root / "rps").resolve():
            raise SystemExit(f"the probes imported rps from {meta['rps_path']}, not from {root / 'rps'}")
        wrong = {k: (used.get(k), v) for k, v in TESTBED_VERSIONS.items() if used.get(k) != v}
        if wrong and not args.allow_versions:
            detail = ", ".join(f"{k} {got} (testbed {want})" for k, (got, want) in wrong.items())
            raise SystemExit(f"versions differ from the testbed's: {detail}; use --allow-versions to write anyway")
        manifest = {
            "official": {"repository": "robotarium/robotarium_python_simulator", "commit": commit},
            "versions": used,
            "testbed_versions": TESTBED_VERSIONS,
            "versions_match_testbed": not wrong,
            "probe_count": len(meta["probes"]),
            "only": args.only,
            "generator": "scripts/make_golden.py (probes: tests/golden/probes.py)",
            "numeric_class": numeric,
            "numerics": args.numerics,
        }
        del meta["rps_path"]  # a local path says nothing to a reader of the golden files
        (Path(tmp) / "golden.json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
        (Path(tmp) / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        args.out.mkdir(parents=True, exist_ok=True)
        for name in _OUTPUTS:
            shutil.copyfile(Path(tmp) / name, args.out / name)
    size = sum((args.out / n).stat().st_size for n in _OUTPUTS)
    print(f"wrote {len(meta['probes'])} probes to {args.out} ({size / 1e6:.2f} MB), official commit {commit}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
