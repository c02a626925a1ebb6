"""The consensus criterion's radius: measured per N behind the certificate, 0.4 m where N robots can reach it."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from resilient.method.attacks.plan import AttackPlan
from resilient.method.attacks.schedule import AttackSchedule
from resilient.method.consensus_radius import CENTROID_RADIUS_M, consensus_radius
from resilient.method.scenarios import random_initial_positions
from resilient.method.team_step import TeamConfig

SUMMARY = Path(__file__).resolve().parents[2] / "docs" / "results" / "reachable-radius-summary.csv"


def test_the_table_is_the_published_measurement():
    rows = {int(r["n"]): float(r["radius_m"]) for r in csv.DictReader(SUMMARY.open())}
    assert rows == CENTROID_RADIUS_M


def test_radii_are_never_below_the_papers_and_grow_with_n():
    values = [CENTROID_RADIUS_M[n] for n in sorted(CENTROID_RADIUS_M)]
    assert min(values) == 0.4 and values == sorted(values)
    assert consensus_radius(8, "centroid") == 0.4 and consensus_radius(24, "centroid") > 0.6
    assert consensus_radius(2, "centroid") == 0.4  # below the table: the paper's 0.4 m
    assert consensus_radius(30, "centroid") > consensus_radius(24, "centroid")  # beyond it: area scaling


def test_pairwise_is_the_papers_and_bad_input_is_named():
    assert consensus_radius(24, "pairwise") == 0.4
    with pytest.raises(ValueError, match="criterion"):
        consensus_radius(8, "auto")
    with pytest.raises(ValueError, match="n_robots"):
        consensus_radius(0, "centroid")


def test_the_team_uses_the_criterions_radius_unless_told_otherwise():
    assert TeamConfig().consensus_distance_m(16, "centroid") == CENTROID_RADIUS_M[16]
    assert TeamConfig().consensus_distance_m(16, "pairwise") == 0.4
    assert TeamConfig(consensus_tol_m=0.3).consensus_distance_m(16, "centroid") == 0.3
    with pytest.raises(ValueError, match="consensus_tol_m"):
        TeamConfig(consensus_tol_m=-1.0)


def test_sixteen_honest_robots_behind_the_certificate_reach_the_criterion():
    # With 0.4 m this could never hold (16 robots 0.18 m apart do not fit); with the measured radius it does.
    from resilient.simulation.batched import simulate

    n, runs = 16, 2
    rngs = [np.random.default_rng(s) for s in (3, 4)]
    x0 = np.stack([random_initial_positions(n, np.random.default_rng(10 + i)) for i in range(runs)])
    config = TeamConfig(defence="none", criterion="centroid")
    plan = AttackPlan.stack([AttackSchedule(()).compile(n, config.dt)] * runs)
    res = simulate(config, x0, plan, rngs, int(40 / config.dt), dynamics="unicycle")
    assert res.tol_m == CENTROID_RADIUS_M[16]
    assert res.consensus.all() and (res.max_centroid_final_m <= res.tol_m).all()
    assert (res.max_centroid_final_m > 0.4).any()  # the paper's radius would have failed them
