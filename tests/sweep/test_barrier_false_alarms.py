"""``scripts/barrier_false_alarms.py`` finds exactly the false alarms a ``--barrier`` sweep counted."""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
from pathlib import Path

from resilient.method.team_step import TeamConfig
from resilient.sweep import driver, grid

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "barrier_false_alarms.py"


def _script():
    spec = importlib.util.spec_from_file_location("barrier_false_alarms", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_counted_false_alarm_is_found_and_classified(tmp_path: Path) -> None:
    # Low thresholds make honest robots raise false alarms within seconds.
    base = TeamConfig()
    team = dataclasses.replace(base, detection=dataclasses.replace(base.detection, cusum_threshold=4.0,
                                                                      bernoulli_threshold=2.0))
    cfg = grid.SweepConfig(sizes=(6,), fractions=(0.5,), attacks=("deception",), defences=("switching",), runs=3,
                           seed=0, max_duration_s=8.0, attack_start_s=(0.3, 0.6), barrier=True)
    driver.run_sweep(cfg, tmp_path / "b", team=team, workers=1, progress=False, figures=False)
    with open(tmp_path / "b" / "runs.csv", newline="") as fh:
        counted = sum(int(float(r["false_alarms"])) for r in csv.DictReader(fh))
    assert counted > 0
    found = _script().classify(tmp_path / "b", 6, 0.5, "deception")
    assert len(found) == counted
    for raising in found:
        assert raising["type"] in ("deception", "dos") and raising["nearest_m"] > 0.0
        assert set(raising["fired"]) <= {"cusum", "glr", "doa", "dos"}
    summary = _script().summarize(found)
    assert summary["raisings"] == counted and summary["honest"] + summary["compromised_before_onset"] == counted
