"""The stealthy attack's reach, measured in the closed loop (``scripts/stealthy_reach.py``) against the computed one."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from resilient.method.attacks.stealthy import stealthy_bound


@pytest.fixture(scope="module")
def study():
    path = Path(__file__).resolve().parents[2] / "scripts" / "stealthy_reach.py"
    spec = importlib.util.spec_from_file_location("stealthy_reach", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["stealthy_reach"] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop("stealthy_reach", None)


def test_the_stealthy_ramp_reaches_the_computed_push_mostly_unflagged_a_faster_one_is_caught(study):
    reach = stealthy_bound().reach_m
    at_bound = study.measure(1.0, runs=16, duration_s=12.0, seed=1)
    # Pushed by the computed reach (0.113 m; measured 0.116 m median over 400 liars, docs/detection.md) ...
    assert at_bound["push_median_m"] == pytest.approx(reach, abs=0.02)
    # ... and mostly unflagged: at the bound the CUSUMs do not drift, only noise takes them over.
    assert at_bound["flagged"] <= 0.4
    faster = study.measure(4.0, runs=16, duration_s=12.0, seed=1)
    assert faster["flagged"] == 1.0 and faster["delay_median_s"] < 0.5
