"""Scenarios: random starts, random schedules, the paper's experiments."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.method import constants, network, scenarios


@settings(max_examples=20, deadline=None)
@given(st.sampled_from([8, 12, 16, 20, 24]), st.integers(0, 2**31 - 1))
def test_random_initial_positions_properties(n, seed):
    x = scenarios.random_initial_positions(n, np.random.default_rng(seed))
    assert x.shape == (n, 2)
    lo, hi = np.array([-1.4, -0.8]), np.array([1.4, 0.8])
    assert np.all(x >= lo) and np.all(x <= hi)
    d = network.pairwise_distances(x)
    d[np.arange(n), np.arange(n)] = np.inf
    assert d.min() >= 0.2
    adj = network.disk_adjacency(x)
    assert adj.any(axis=1).all() and network.is_connected(adj)
    # reproducible from the seed
    assert np.array_equal(x, scenarios.random_initial_positions(n, np.random.default_rng(seed)))


def test_neighbour_only_option_and_impossible_request():
    x = scenarios.random_initial_positions(8, np.random.default_rng(1), connected=False)
    assert network.disk_adjacency(x).any(axis=1).all()
    with pytest.raises(ValueError, match="max_tries"):
        scenarios.random_initial_positions(40, np.random.default_rng(0), min_separation=0.7, max_tries=3)
    with pytest.raises(ValueError, match="min_separation"):
        scenarios.random_initial_positions(4, np.random.default_rng(0), min_separation=0.9)


@pytest.mark.parametrize("attack", ["deception", "dos", "hybrid"])
@pytest.mark.parametrize("fraction", [0.25, 0.5, 0.75])
def test_random_schedule_counts_and_kinds(attack, fraction):
    for n in (8, 24):
        sch = scenarios.random_schedule(n, fraction, attack, np.random.default_rng(n))
        plan = sch.compile(n, 0.033)
        assert plan.attacked.sum() == round(fraction * n)
        kinds = plan.kind[plan.attacked]
        if attack == "deception":
            assert (kinds == constants.KIND_DECEPTION).all()
        elif attack == "dos":
            assert (kinds == constants.KIND_DOS).all()
        else:
            assert set(kinds.tolist()) <= {constants.KIND_DECEPTION, constants.KIND_DOS}
        onset = plan.onset_step[plan.attacked] * 0.033
        assert np.all((onset >= 2.0 - 0.034) & (onset <= 6.0 + 0.034))
    both = scenarios.random_schedule(8, 0.5, "hybrid", np.random.default_rng(0), hybrid_gap_s=(3.0, 4.0))
    p = both.compile(8, 0.033)
    assert (p.kind[p.attacked] == constants.KIND_DECEPTION | constants.KIND_DOS).all()


def test_experiments_match_the_paper_table():
    want = {"undefended": (1, 3, 4, 7), "deception": (0, 1, 3, 7), "dos": (0, 1, 3, 4), "hybrid": (0, 2, 5, 6)}
    assert scenarios.experiment_schedule("no_attack").targets == ()
    for name, targets in want.items():
        sch = scenarios.experiment_schedule(name)
        assert sch.targets == targets
        assert min(a.start_s for a in sch.attacks) == 3.0
    assert scenarios.experiment_defence("undefended") == "none"
    assert scenarios.experiment_defence("hybrid") == "switching"
    h = scenarios.experiment_schedule("hybrid").compile(8, 0.033)
    assert (h.dos_start[list(want["hybrid"])] > h.dec_end[list(want["hybrid"])]).all()
    x = scenarios.experiment_initial_positions()
    assert x.shape == (8, 2) and network.is_connected(network.disk_adjacency(x))
    with pytest.raises(ValueError, match="name"):
        scenarios.experiment_schedule("fig9")
