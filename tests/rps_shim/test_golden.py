"""Golden tests: our `rps` against outputs recorded from the official simulator V2.

The probes (``tests/golden/probes.py``) are run here against our ``rps`` and compared with
``tests/golden/<class>/`` (written by ``scripts/make_golden.py`` from the official package with
the testbed's versions; no official code is needed here, and no network). ``<class>`` is this
machine's numeric class (:func:`rps._numerics.numeric_class`): the official's own outputs differ
in the last bits, and at an ``atan2`` branch by 2 pi, between AVX2 and AVX-512 machines, so each
class has its recording; ``test_golden_classes.py`` checks the other class where it can.

Tolerances (issue 11):

- 1e-9 (absolute, or relative for magnitudes over 1) for deterministic arithmetic; exact for
  integers, booleans, strings (printed text line for line), shapes, dtypes, raised error
  classes and the global ``np.random`` / ``random`` states after each probe. Name lists
  (keys ``subset_*``: star imports, public attributes) must hold every official name.
- Certificates in our default (exact) mode: the official stops its cvxopt solve at
  reltol = feastol = 1e-2 (abstol 1e-7), so its answer is only near the optimum. With
  ``pc`` the cvxopt primal objective of the official answer (``J - ||v_hat||^2``), cvxopt's
  stopping rule bounds its suboptimality by ``tol = 1e-2 |pc| + 1e-7``. Our exact objective
  ``J`` (``||v - v_hat||^2`` in the single-integrator domain) must lie within ``tol`` of the
  official's, and since the objective is strongly convex (``J(v) - J(v*) >= ||v - v*||^2``),
  our velocities within ``sqrt(tol)`` (2-norm over all robots) of the official's. On the
  recorded probes, tightly solved with the official's own problem, the official's error
  stays under half of that bound (worst ``J`` gap 4.7e-3 |pc|). With obstacles the official
  also solves the obstacles' velocities but returns only the robots'; ``J`` and the bound
  then cover the robots' part (the velocity bound still holds for a part of the vector).
- Under the testbed-identical certificate (keyword ``solver="testbed"`` or
  ``RPS_CERTIFICATE=testbed``): everything, closed loops and start-up included, to 1e-9.

``test_golden_switches`` reruns the Robotarium and start-up probes with ``RPS_HEADLESS=1``,
``RPS_REALTIME=0`` and ``RPS_REPORT`` set: those switches must not change an official output.

Test ids start with the probe's area (``constants``, ``misc``, ``graph``,
``transformations``, ``controllers``, ``sensors``, ``robotarium``, ``certificates``,
``loop``, ``startup``, ``surface``), so ``pytest -k misc`` runs one area.
"""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rps._numerics import numeric_class

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
CLASS_DIR = GOLDEN / numeric_class()
if not CLASS_DIR.is_dir():
    pytest.skip(f"no official outputs recorded for numeric class {numeric_class()!r} (scripts/make_golden.py)",
                allow_module_level=True)
TOL = 1e-9
RELTOL, ABSTOL = 1e-2, 1e-7  # the official's cvxopt stopping tolerances
TESTBED_VERSIONS = {"numpy": "2.2.6", "scipy": "1.15.3", "matplotlib": "3.10.8", "cvxopt": "1.3.2"}


def _load_probes() -> Any:
    spec = importlib.util.spec_from_file_location("rps_golden_probes", GOLDEN / "probes.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


probes = _load_probes()
META = json.loads((CLASS_DIR / "golden.json").read_text())
MANIFEST = json.loads((CLASS_DIR / "manifest.json").read_text())
with np.load(CLASS_DIR / "golden.npz", allow_pickle=False) as _npz:
    ARRAYS = {k: _npz[k] for k in _npz.files}
BY_ID = {p.id: p for p in probes.PROBES}


# ----------------------------------------------------------------------------- comparison


def _first_diff_array(key: str, want: np.ndarray, got: Any, tol: float) -> str | None:
    if not isinstance(got, (np.ndarray, np.generic, float, int, bool)):
        return f"{key}: expected an array, got {type(got).__name__}"
    got = np.asarray(got)
    if got.shape != want.shape:
        return f"{key}: shape {got.shape}, official {want.shape}"
    if got.dtype != want.dtype:
        return f"{key}: dtype {got.dtype}, official {want.dtype}"
    if want.dtype.kind not in "fc":
        bad = np.argwhere(got != want)
        if bad.size:
            i = tuple(int(v) for v in bad[0])
            return f"{key}{list(i)}: {got[i]!r}, official {want[i]!r} ({len(bad)} of {want.size} differ)"
        return None
    nan_w, nan_g = np.isnan(want), np.isnan(got)
    err = np.where(nan_w | nan_g, 0.0, np.abs(got - want) / np.maximum(1.0, np.abs(want)))
    bad_mask = (nan_w != nan_g) | (err > tol)
    if bad_mask.any():
        bad = np.argwhere(bad_mask)
        i = tuple(int(v) for v in bad[0])
        return (f"{key}{list(i)}: {float(got[i])!r}, official {float(want[i])!r} ({len(bad)} of {want.size} differ, "
                f"largest error {np.nanmax(np.where(nan_w != nan_g, np.inf, err)):.3g})")
    return None


def _first_diff_text(key: str, want: str, got: str) -> str | None:
    if got == want:
        return None
    w, g = want.split("\n"), got.split("\n")
    for n, (a, b) in enumerate(zip(w, g, strict=False)):
        if a != b:
            return f"{key} line {n + 1}: {b!r}, official {a!r}"
    return f"{key}: {len(g)} lines, official {len(w)} (first extra: {(g[len(w):] or w[len(g):])[0]!r})"


def first_diff(key: str, desc: dict[str, Any], want_arr: np.ndarray | None, got: Any, tol: float) -> str | None:
    """The first difference between an official output (``desc``/``want_arr``) and ours, or None."""
    kind = desc["kind"]
    if isinstance(got, probes.ErrorOut) and kind != "error":
        return f"{key}: ours raised {got.names[0]}, official returned a {kind}"
    if kind == "error":
        if not isinstance(got, probes.ErrorOut):
            return f"{key}: official raised {desc['names'][0]}, ours returned {type(got).__name__}"
        if desc["names"][0] not in got.names:
            return f"{key}: ours raised {got.names[0]} (bases {got.names[1:]}), official {desc['names'][0]}"
        return None
    if kind == "array":
        assert want_arr is not None
        return _first_diff_array(key, want_arr, got, tol)
    if kind == "none":
        return None if got is None else f"{key}: {got!r}, official None"
    if kind == "bool":
        ok = isinstance(got, (bool, np.bool_)) and bool(got) == desc["value"]
        return None if ok else f"{key}: {got!r}, official {desc['value']!r}"
    if kind == "int":
        ok = isinstance(got, (int, np.integer)) and not isinstance(got, (bool, np.bool_)) and got == desc["value"]
        return None if ok else f"{key}: {got!r}, official {desc['value']!r}"
    if kind == "float":
        want = desc["value"]
        if not isinstance(got, (float, int, np.floating, np.integer)) or isinstance(got, bool):
            return f"{key}: {got!r}, official {want!r}"
        same = (math.isnan(want) and math.isnan(got)) or abs(got - want) <= tol * max(1.0, abs(want))
        return None if same else f"{key}: {got!r}, official {want!r}"
    if kind == "floats":
        return _first_diff_array(key, np.asarray(desc["value"], dtype=float), np.asarray(got, dtype=float), tol)
    if kind == "str":
        got_s = json.dumps(got, sort_keys=True) if isinstance(got, dict) else got
        if not isinstance(got_s, str):
            return f"{key}: {got!r}, official a string"
        return _first_diff_text(key, desc["value"], got_s)
    raise AssertionError(f"unknown kind {kind}")


def _objective_diffs(probe_id: str, outputs: dict[str, Any], ours: dict[str, Any]) -> list[str]:
    """Exact-mode certificate check: objective and velocities within the official's solver error."""
    j_off = outputs["qp_J"]["value"]
    pc = j_off - outputs["qp_vhat2"]["value"]
    tol = RELTOL * abs(pc) + ABSTOL
    diffs = []
    if abs(ours["qp_J"] - j_off) > tol:
        diffs.append(f"qp_J: {ours['qp_J']!r}, official {j_off!r} (allowed +-{tol:.3g})")
    dv = float(np.linalg.norm(np.asarray(ours["qp_v"]) - ARRAYS[f"{probe_id}/qp_v"]))
    if dv > math.sqrt(tol):
        diffs.append(f"qp_v: off by {dv:.3g} (2-norm), allowed {math.sqrt(tol):.3g}")
    if "qp_violation" in ours and ours["qp_violation"] > 1e-8:
        diffs.append(f"qp_violation: ours violates A v <= b by {ours['qp_violation']:.3g}")
    return diffs


def check(probe_id: str, exact_certificates: bool, probe: Any = None) -> None:
    """Run one probe (or a stand-in ``probe`` under its id) on our rps and assert it matches the golden outputs."""
    entry = META["probes"][probe_id]
    probe = BY_ID[probe_id] if probe is None else probe
    ours = probes.run_probe(probe)
    outputs = entry["outputs"]
    diffs: list[str] = []
    missing = sorted(set(outputs) ^ set(ours))
    if missing:
        diffs.append(f"keys differ: {missing}")
    objective = exact_certificates and entry["cert"] == "qp" and "qp_J" in outputs and "qp_J" in ours
    for key, desc in outputs.items():
        if key not in ours:
            continue
        if objective and (key.startswith("cert_") or key in ("qp_J", "qp_v", "qp_violation")):
            continue
        if key.startswith("subset_"):  # names the official offers: ours must offer them too
            lost = sorted(set(desc["value"].split("\n")) - set(str(ours[key]).split("\n")) - {""})
            if lost:
                diffs.append(f"{key}: ours lacks {lost}")
            continue
        tol = 0.0 if key.startswith("rng_") else TOL
        d = first_diff(key, desc, ARRAYS.get(f"{probe_id}/{key}"), ours[key], tol)
        if d:
            diffs.append(d)
    if objective:
        diffs[:0] = _objective_diffs(probe_id, outputs, ours)
    assert not diffs, f"{probe_id}: {len(diffs)} output(s) differ; first: {diffs[0]}\n  " + "\n  ".join(diffs[1:8])


# ----------------------------------------------------------------------------- fixtures and tests


@pytest.fixture
def official_environment(monkeypatch: pytest.MonkeyPatch) -> Iterator[pytest.MonkeyPatch]:
    """No RPS_* switch set (the official has none), default certificate options, Agg."""
    import os

    # The start-up cache's two variables stay (tests/conftest.py: off, in a folder of this session).
    for name in [k for k in os.environ if k.startswith("RPS_") and k not in ("RPS_STARTUP_CACHE", "RPS_CACHE_DIR")]:
        monkeypatch.delenv(name)
    monkeypatch.setattr(probes, "CERT_OPTIONS", {})
    import matplotlib.pyplot as plt

    yield monkeypatch
    plt.close("all")


def _ids(cert: set[str]) -> list[str]:
    return [pid for pid, e in META["probes"].items() if e["cert"] in cert]


@pytest.mark.parametrize("probe_id", _ids({"none", "qp", "startup"}))
def test_golden(probe_id: str, official_environment: pytest.MonkeyPatch) -> None:
    """Default mode: everything to 1e-9 (the start-up drive included), certificates through their objective."""
    check(probe_id, exact_certificates=True)


# the keyword on every certificate probe and loop; the environment variable on the certificates
# and on the cheapest start-up with a QP (the start-ups run in the default mode too, and cost seconds)
_TESTBED = [f"{pid}-kw" for pid in _ids({"qp", "loop"})]
_TESTBED += [f"{pid}-env" for pid in _ids({"qp"}) + ["startup-n2-given"]]


@pytest.mark.parametrize("case", _TESTBED)
def test_golden_testbed(case: str, official_environment: pytest.MonkeyPatch) -> None:
    """The testbed-identical certificate, by keyword (``-kw``) or RPS_CERTIFICATE (``-env``): 1e-9."""
    probe_id, how = case.rsplit("-", 1)
    if how == "kw":
        official_environment.setattr(probes, "CERT_OPTIONS", {"solver": "testbed"})
    else:
        official_environment.setenv("RPS_CERTIFICATE", "testbed")
    check(probe_id, exact_certificates=False)


_SWITCHED = [pid for pid in _ids({"none"})
             if pid.startswith(("robotarium", "startup", "misc-determine_font_size")) and pid != "startup-n1-figure"]


@pytest.mark.parametrize("probe_id", _SWITCHED)
def test_golden_switches(probe_id: str, official_environment: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Extras stay extras: our RPS_* switches that promise no change (headless drawing, no pacing,
    the machine-readable report) leave every official output as it is."""
    official_environment.setenv("RPS_HEADLESS", "1")
    official_environment.setenv("RPS_REALTIME", "0")
    official_environment.setenv("RPS_REPORT", str(tmp_path / "report.json"))
    check(probe_id, exact_certificates=True)


def test_golden_files_current() -> None:
    """The golden files come from this probe set, from the official commit, with the testbed's versions."""
    assert META["probes_sha256"] == probes.source_digest(), (
        "tests/golden/probes.py changed since the golden files were written: rerun scripts/make_golden.py")
    assert sorted(META["probes"]) == sorted(BY_ID)
    assert MANIFEST["official"]["commit"].startswith("b23069e")
    assert {k: MANIFEST["versions"][k] for k in TESTBED_VERSIONS} == TESTBED_VERSIONS
    assert MANIFEST["numeric_class"] == numeric_class()
    size = sum((CLASS_DIR / n).stat().st_size for n in ("golden.npz", "golden.json", "manifest.json"))
    assert size < 5e6


@pytest.mark.parametrize("change", ["extra_draw", "python_draw", "nudge", "text"])
def test_golden_detects_changes(change: str, official_environment: pytest.MonkeyPatch) -> None:
    """A probe that drifts from the official (one more random draw, a nudged pose, a changed line) fails."""
    import dataclasses
    import random

    base = BY_ID["robotarium-step-n4-x1.0-seed6"]

    def drifted(**kwargs: Any) -> dict[str, Any]:
        if change == "extra_draw":
            np.random.random_sample()
        elif change == "python_draw":
            random.random()
        out = base.func(**kwargs)
        if change == "nudge":
            out["final"] = out["final"] + 1e-8
        elif change == "text":
            out["debug"] = out["debug"].replace("WARNING: ", "WARNING:  ")
        return out

    check(base.id, exact_certificates=True)  # the unchanged probe passes
    with pytest.raises(AssertionError):
        check(base.id, exact_certificates=True, probe=dataclasses.replace(base, func=drifted))


def test_comparison_detects_differences() -> None:
    """The comparator itself: a change past the tolerance, a dtype, a line of text, an error class."""
    arr = {"kind": "array"}
    want = np.array([1.0, 2.0])
    assert first_diff("a", arr, want, want + 0.5e-9, TOL) is None
    assert first_diff("a", arr, want, want + [0, 1e-8], TOL) is not None
    assert first_diff("a", arr, want, want.astype(np.float32), TOL) is not None
    assert first_diff("a", arr, np.array([np.nan]), np.array([0.0]), TOL) is not None
    assert first_diff("s", {"kind": "str", "value": "x\ny"}, None, "x\nz", TOL) == "s line 2: 'z', official 'y'"
    err = {"kind": "error", "names": ["AssertionError", "Exception", "BaseException"]}
    assert first_diff("e", err, None, probes.ErrorOut(("ArgumentError", "AssertionError")), TOL) is None
    assert first_diff("e", err, None, probes.ErrorOut(("ValueError", "Exception")), TOL) is not None
    assert first_diff("i", {"kind": "int", "value": 3}, None, 3.0, TOL) is not None
