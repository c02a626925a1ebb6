"""``scripts/operating_curves.py``: one detector at a time through the sweep engine, the default marked."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from resilient.method.detection.config import DetectionConfig


@pytest.fixture(scope="module")
def oc():
    path = Path(__file__).resolve().parents[2] / "scripts" / "operating_curves.py"
    spec = importlib.util.spec_from_file_location("operating_curves", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["operating_curves"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop("operating_curves", None)


def test_detector_fields_exist_and_defaults_are_swept(oc):
    fields = {f for f in DetectionConfig.__dataclass_fields__}
    for det in oc.DETECTORS.values():
        assert det.field in fields and det.attack in ("deception", "dos")
        assert getattr(DetectionConfig(), det.field) in det.values


def test_overrides_isolate_one_detector(oc):
    over = oc.detection_overrides(oc.DETECTORS, "glr", 20.0)
    assert over["glr_threshold"] == 20.0
    others = {d.field for d in oc.DETECTORS.values()} - {"glr_threshold"}
    assert all(over[f] == oc.DISABLED for f in others) and set(over) == others | {"glr_threshold"}
    DetectionConfig(**over)  # the detector configuration accepts the disabled thresholds
    kept = oc.detection_overrides(oc.DETECTORS, "doa_dos", 70.0)
    assert kept["doa_threshold"] == 70.0 and "bernoulli_threshold" not in kept


def test_one_point_runs_through_the_sweep_and_records_the_override(oc, tmp_path):
    rows = oc.run_point(oc.DETECTORS, "bernoulli", 10.0, (4,), 1, 0.25, tmp_path, 1)
    assert len(rows) == 1 and rows[0]["default"] and rows[0]["n"] == 4 and rows[0]["runs"] == 1
    assert 0.0 <= rows[0]["detected_share"] <= 1.0
    doc = json.loads((tmp_path / "bernoulli" / "10" / "config.json").read_text())
    assert doc["team"]["detection"]["bernoulli_threshold"] == 10.0
    assert doc["team"]["detection"]["doa_threshold"] == oc.DISABLED
    table = oc.markdown_table(rows, oc.DETECTORS)
    assert "| Bernoulli CUSUM (h) | 10 (default) | 4 | 1 |" in table
