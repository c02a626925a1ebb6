"""The per-script path and the batched path report the same numbers for the same seeded run.

One run of a sweep cell is simulated by the batched ``team.simulate`` (a
``runs.csv`` row) and by the per-script ``Team`` loop the sweep's replay uses;
the second one's log goes through ``report.summarize_log`` (what
``summary.json`` holds). Every number both report must agree: they share the
definitions of :mod:`resilient.method.metrics`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from resilient.method import log_writer as logs
from resilient.method.detection.config import DetectionConfig
from resilient.method.team_step import TeamConfig
from resilient.report import figures as report
from resilient.report import log_reader
from resilient.simulation.plant import run_model_loop
from resilient.sweep import batch, grid

CONFIG = grid.SweepConfig(
    sizes=(8,), fractions=(0.25,), attacks=("deception", "dos", "hybrid"), defences=("switching",),
    runs=1, seed=5, max_duration_s=8.0, attack_start_s=(0.5, 1.5),
)


def _touchy() -> TeamConfig:
    """Detector thresholds at a third: false alarms happen within seconds (the paths must agree on them too)."""
    d = DetectionConfig()
    return TeamConfig(detection=dataclasses.replace(d, cusum_threshold=d.cusum_threshold / 3,
                                                    bernoulli_threshold=d.bernoulli_threshold / 3))


def _both_paths(tmp_path, attack: str, run: int = 0, team: TeamConfig | None = None) -> tuple[dict, dict]:
    cell = grid.Cell(8, 0.25, attack, "switching")
    seed = grid.run_seed(CONFIG.seed, cell.n, cell.fraction, cell.attack, run)
    task = grid.Task(CONFIG, team or TeamConfig(), cell, (run,), (seed,))
    result = batch.simulate_batch(task)
    row = batch.run_task(task)[0]
    x0, schedule, rng = batch.run_scenario(task, seed)
    team_cfg = batch.team_config_for(task.team, cell.defence)
    arrays = run_model_loop(team_cfg, x0, schedule, rng, int(result.end_step[0]))
    poses = arrays.pop("poses")
    meta = {"scenario": "two paths", "n_robots": cell.n, "dt": team_cfg.dt, "consensus_criterion": result.criterion}
    path = logs.save_log(tmp_path / f"{attack}.npz", logs.run_log_arrays(arrays, poses, schedule, team_cfg, meta))
    return row, report.summarize_log(log_reader.load_log(path))


@pytest.mark.parametrize(
    ("attack", "run", "touchy"),
    [("deception", 0, False), ("dos", 0, False), ("hybrid", 0, False),
     ("deception", 5, True), ("dos", 2, True), ("hybrid", 0, True)],
)
def test_summary_numbers_equal_the_sweep_row(tmp_path, attack, run, touchy):
    row, summary = _both_paths(tmp_path, attack, run, _touchy() if touchy else None)
    assert row["n_detected"] > 0 and (row["false_alarms"] > 0) == touchy  # the cases exercise what they claim
    assert summary["consensus"] == row["consensus"]
    ttc = row["time_to_consensus_s"]
    assert (summary["time_to_consensus_s"] is None) == math.isnan(ttc)
    if not math.isnan(ttc):
        assert summary["time_to_consensus_s"] == round(ttc, 3)
    assert summary["max_pairwise_final_m"] == round(row["max_pairwise_final_m"], 4)
    assert len(summary["attacked"]) == row["n_attacked"]
    assert summary["n_detected"] == row["n_detected"]
    assert summary["wrong_type"] == row["wrong_type"]
    delays = [float("nan") if d is None else d for d in summary["detection_delays_s"].values()]
    row_delays = [float(d) for d in row["detection_delays_s"].split()]
    np.testing.assert_allclose(delays, np.round(row_delays, 3), atol=1e-12)
    assert summary["false_alarms"] == row["false_alarms"]
    assert summary["exposure_robot_min"] == round(row["observed_robot_min"], 4)
    rate = row["false_alarms_per_robot_min"]
    assert summary["false_alarms_per_robot_minute"] == (None if math.isnan(rate) else round(rate, 4))
