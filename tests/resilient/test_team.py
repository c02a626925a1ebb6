"""The team: consensus under the paper's scenarios, batched == one-at-a-time, logs, options."""

import dataclasses

import numpy as np
import pytest

from resilient import attacks, network, scenarios, team
from resilient.attacks import attack_commands, attack_measurements, init_attack_state
from resilient.sensing import measure
from resilient.streams import Streams
from resilient import supervisor as sv

DT = 0.033


def _batch(n, seeds, schedule_for, connected=True):
    x0 = np.stack([scenarios.random_initial_positions(n, np.random.default_rng(s), connected=connected) for s in seeds])
    plans = attacks.AttackPlan.stack([schedule_for(s).compile(n, DT) for s in seeds])
    rngs = [np.random.default_rng(10_000 + s) for s in seeds]
    return x0, plans, rngs


def _run(defence, n, seeds, schedule_for, max_steps=900, **kw):
    x0, plans, rngs = _batch(n, seeds, schedule_for)
    return team.simulate(team.TeamConfig(defence=defence), x0, plans, rngs, max_steps, **kw)


@pytest.mark.parametrize("n", [8, 24])
def test_no_attack_p0_reaches_pairwise_consensus(n):
    res = _run("none", n, range(4), lambda s: attacks.AttackSchedule(()))
    assert res.criterion == "pairwise"
    assert res.connected_at_start.all()
    assert res.consensus.all(), res.max_pairwise_final_m
    assert (res.max_pairwise_final_m <= 0.4).all()
    assert np.isfinite(res.time_to_consensus_s).all() and (res.time_to_consensus_s > 0).all()


def test_deception_on_half_switching_succeeds_where_no_defence_fails():
    def sched(s):
        return scenarios.random_schedule(8, 0.5, "deception", np.random.default_rng(s), start_range_s=(3.0, 3.0))

    seeds = range(4)
    ours = _run("switching", 8, seeds, sched, record_traces=True)
    none = _run("none", 8, seeds, sched, max_steps=600)
    assert ours.consensus.all(), ours.max_pairwise_final_m
    # detection is part 1; here it only has to trigger the switch (measured: 15 of 16 robots flagged)
    assert (ours.n_detected >= 3).all() and not ours.wrong_type.any()
    # the detected robots switched to P1 (and the team with them)
    assert (ours.traces["mode"] == sv.P1).any(axis=(1, 2)).all()
    assert not none.consensus.any()
    assert (none.max_pairwise_final_m > 0.4).all()


def test_dos_on_half_followers_inside_leader_hull_and_consensus():
    x0 = scenarios.experiment_initial_positions()[None]
    plan = attacks.AttackPlan.stack([scenarios.experiment_schedule("dos").compile(8, DT)])
    # hold consensus for 8 s so the followers have time to settle after the team first meets
    res = team.simulate(team.TeamConfig(hold_s=8.0), x0, plan, [np.random.default_rng(7)], 1200, record_traces=True)
    assert res.consensus[0]
    assert res.n_detected[0] == 4 and not res.wrong_type.any()
    end = res.end_step[0] - 1
    modes = res.traces["mode"][0, end]
    x = res.traces["x"][0, end]
    fol, lead = modes == sv.P2_FOLLOWER, modes == sv.P2_LEADER
    assert fol.sum() >= 1 and lead.sum() >= 3
    assert res.isolated_followers[0] == 0
    # each follower inside the leaders' convex hull, up to the consensus tolerance
    hull_tol = 0.05
    lx = x[lead]
    for p in x[fol]:
        # inside the hull iff for every direction the point does not exceed the leaders' extreme
        dirs = np.stack([np.cos(np.linspace(0, 2 * np.pi, 64)), np.sin(np.linspace(0, 2 * np.pi, 64))], axis=1)
        assert np.all(dirs @ p <= (lx @ dirs.T).max(axis=0) + hull_tol)


def _one_at_a_time(config, x0, plan, seed, steps):
    """The per-script loop: Team (filterpy) + the same sensor, attack and plant functions."""
    streams = Streams(np.random.default_rng(seed))
    tm = team.Team(config, x0.shape[0], x0, streams)
    atk = init_attack_state(plan)
    x = x0.copy()
    xs = []
    for k in range(steps):
        xs.append(x.copy())
        y = measure(x, config.model, streams)
        y_a, stale, atk = attack_measurements(plan, k, y, atk, streams)
        u = tm.step(y_a, stale, x)
        u_a, atk = attack_commands(plan, k, u, atk, stale)
        x = x @ config.model.A.T + u_a @ config.model.B.T
    return np.array(xs), tm.log()


@pytest.mark.parametrize("defence", ["switching", "wmsr"])
def test_batched_equals_one_at_a_time(defence):
    n, seeds = 8, [3, 4, 5]

    def sched(s):
        return scenarios.random_schedule(n, 0.5, "hybrid", np.random.default_rng(s), start_range_s=(1.0, 2.0))

    x0, plans, _ = _batch(n, seeds, sched)
    config = team.TeamConfig(defence=defence, packet_loss=0.02)
    steps = 200
    res = team.simulate(
        config, x0, plans, [np.random.default_rng(100 + s) for s in seeds], steps, record_traces=True
    )
    for b, s in enumerate(seeds):
        single = team.simulate(
            config, x0[b : b + 1], plans.take([b]), [np.random.default_rng(100 + s)], steps, record_traces=True
        )
        for key in ("x", "x_hat", "flag", "mode", "alarm_deception", "alarm_dos", "stale"):
            assert np.array_equal(single.traces[key][0], res.traces[key][b], equal_nan=key.startswith("x")), key
        end = res.end_step[b]
        xs, log = _one_at_a_time(config, x0[b], plans.run(b), 100 + s, end)
        assert np.allclose(xs, res.traces["x"][b, :end], atol=1e-9, rtol=0)
        assert np.allclose(log["x_hat"], res.traces["x_hat"][b, :end], atol=1e-9, rtol=0)
        for key in ("flag", "mode", "alarm_deception", "alarm_dos", "stale"):
            assert np.array_equal(log[key], res.traces[key][b, :end]), key
    assert (res.traces["mode"] > 0).any()  # the runs exercised the defence


def test_team_log_matches_the_log_schema():
    from resilient import logs

    x0 = scenarios.experiment_initial_positions()
    config = team.TeamConfig()
    _, log = _one_at_a_time(config, x0, scenarios.experiment_schedule("deception").compile(8, DT), 1, 30)
    assert log["x_hat"].shape == (30, 8, 2) and log["mode"].dtype == np.int8
    for key in logs.STEP_KEYS:
        if key != "poses":
            assert key in log, key
    assert np.allclose(log["phi"].mean(axis=-1), log["phi_mean"])


def test_unicycle_with_barrier_keeps_robots_apart():
    pytest.importorskip("rps.utilities.barrier_certificates")
    x0 = scenarios.experiment_initial_positions()[None]
    plan = attacks.AttackPlan.stack([attacks.AttackSchedule(()).compile(8, DT)])
    res = team.simulate(team.TeamConfig(), x0, plan, [np.random.default_rng(0)], 60, dynamics="unicycle", record_traces=True)
    assert res.criterion == "centroid"
    x = res.traces["x"][0, : res.end_step[0]]
    d = network.pairwise_distances(x)
    d[:, np.arange(8), np.arange(8)] = np.inf
    assert d.min() > 0.12
    assert res.max_centroid_final_m[0] < scenarios.experiment_initial_positions().std() * 4


def test_config_checks_and_json_round_trip(tmp_path):
    from resilient.config import load_json, save_json

    with pytest.raises(ValueError, match="defence"):
        team.TeamConfig(defence="magic")
    with pytest.raises(ValueError, match="supervisor"):
        team.TeamConfig(supervisor=sv.SupervisorConfig(dt=0.05))
    cfg = team.TeamConfig(defence="wmsr", packet_loss=0.1)
    save_json(cfg, tmp_path / "team.json")
    back = load_json(team.TeamConfig, tmp_path / "team.json")
    assert back.defence == "wmsr" and back.packet_loss == 0.1 and back.model == cfg.model
    with pytest.raises(ValueError, match="n_robots|kappa"):
        team.init_team_state(team.TeamConfig(), np.zeros((40, 2)))
    with pytest.raises(ValueError, match="plans"):
        x0, plans, rngs = _batch(8, [0, 1], lambda s: attacks.AttackSchedule(()))
        team.simulate(team.TeamConfig(), x0, plans.take([0]), rngs, 10)
