"""The official's recordings per numeric class, and ours against the class this machine does not have.

The official simulator's outputs depend on the machine in their last bits
(:mod:`rps._numerics`): ``tests/golden/<class>/`` and
``tests/golden/certificates/<class>/`` hold one recording per class, made
by the same probes. These tests show that the recordings cover the same
probes, that the classes really differ (so one recording could not serve
both), and, on an AVX-512 machine, that our rps matches the AVX2 recording
when it computes as an AVX2 machine does (``PLAIN_ENVIRONMENT``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rps._numerics import NUMERIC_CLASSES, PLAIN_ENVIRONMENT, numeric_class

GOLDEN = Path(__file__).resolve().parents[1] / "golden"


def _probes(cls: str) -> list[str]:
    return sorted(json.loads((GOLDEN / cls / "golden.json").read_text())["probes"])


def _cases(cls: str) -> list[str]:
    return [c["name"] for c in json.loads((GOLDEN / "certificates" / cls / "manifest.json").read_text())["cases"]]


def test_each_class_records_the_same_probes():
    assert _probes("plain") == _probes("fused") and len(_probes("plain")) > 200
    assert _cases("plain") == _cases("fused") and len(_cases("plain")) > 200
    for cls in NUMERIC_CLASSES:
        assert json.loads((GOLDEN / cls / "manifest.json").read_text())["numeric_class"] == cls


def test_the_classes_differ_in_the_officials_own_outputs():
    # Why one recording per class: the official's QP right-hand sides (np.dot, scalar pow) differ in the
    # last bits, and one transformation probe differs by 2 pi (atan2 of a zero of either sign).
    plain = np.load(GOLDEN / "certificates" / "plain" / "certificates.npz")
    fused = np.load(GOLDEN / "certificates" / "fused" / "certificates.npz")
    rows = [k for k in plain.files if k.endswith("/qp_h")]
    differ = [k for k in rows if not np.array_equal(plain[k], fused[k])]
    assert len(differ) > len(rows) // 2
    assert max(float(np.max(np.abs(plain[k] - fused[k]) / np.maximum(1.0, np.abs(plain[k])))) for k in differ) < 1e-12
    with np.load(GOLDEN / "plain" / "golden.npz") as p, np.load(GOLDEN / "fused" / "golden.npz") as f:
        key = "transformations-si_to_uni_dynamics-gains-seed4/dxu"
        assert np.max(np.abs(p[key] - f[key])) == pytest.approx(2 * np.pi)


@pytest.mark.skipif(numeric_class() != "fused", reason="the plain class is emulated on AVX-512 machines only")
def test_ours_matches_the_plain_recording_under_plain_numerics():
    here = Path(__file__).parent
    env = dict(os.environ, **PLAIN_ENVIRONMENT)
    check = subprocess.run([sys.executable, "-c", "from rps._numerics import numeric_class; print(numeric_class())"],
                           env=env, capture_output=True, text=True, check=True)
    assert check.stdout.strip() == "plain"  # the emulation took effect
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(here / "test_golden.py"),
         str(here / "test_barrier_golden.py")],
        env=env, capture_output=True, text=True, timeout=600,
    )
    assert res.returncode == 0, res.stdout[-3000:]
    assert " passed" in res.stdout and "skipped" not in res.stdout.splitlines()[-1]
