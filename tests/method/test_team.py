"""The team: consensus under the paper's scenarios, batched == one-at-a-time, logs, options."""


import numpy as np
import pytest

from resilient.method import network, protocols, scenarios, team, team_step
from resilient.method import supervisor as sv
from resilient.method.attacks import plan as attack_plan
from resilient.method.attacks.schedule import AttackSchedule, DoS
from resilient.method.sensing import measure
from resilient.method.streams import Streams
from resilient.simulation import batched
from resilient.simulation.plant import run_model_loop

DT = 0.033


def _batch(n, seeds, schedule_for, connected=True):
    x0 = np.stack([scenarios.random_initial_positions(n, np.random.default_rng(s), connected=connected) for s in seeds])
    plans = attack_plan.AttackPlan.stack([schedule_for(s).compile(n, DT) for s in seeds])
    rngs = [np.random.default_rng(10_000 + s) for s in seeds]
    return x0, plans, rngs


def _run(defence, n, seeds, schedule_for, max_steps=900, **kw):
    x0, plans, rngs = _batch(n, seeds, schedule_for)
    return batched.simulate(team_step.TeamConfig(defence=defence), x0, plans, rngs, max_steps, **kw)


@pytest.mark.parametrize("n", [8, 24])
def test_no_attack_p0_reaches_pairwise_consensus(n):
    res = _run("none", n, range(4), lambda s: AttackSchedule(()))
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
    plan = attack_plan.AttackPlan.stack([scenarios.experiment_schedule("dos").compile(8, DT)])
    # hold consensus for 8 s so the followers have time to settle after the team first meets
    config = team_step.TeamConfig(hold_s=8.0)
    res = batched.simulate(config, x0, plan, [np.random.default_rng(7)], 1200, record_traces=True)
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
    """The per-script loop of the experiments (``script_loop``) on the SI plant (``plant.ModelPlant``)."""
    log = run_model_loop(config, x0, plan, np.random.default_rng(seed), steps)
    return log["x"], log


@pytest.mark.parametrize("defence", ["switching", "wmsr"])
def test_batched_equals_one_at_a_time(defence):
    n, seeds = 8, [3, 4, 5]

    def sched(s):
        return scenarios.random_schedule(n, 0.5, "hybrid", np.random.default_rng(s), start_range_s=(1.0, 2.0))

    x0, plans, _ = _batch(n, seeds, sched)
    config = team_step.TeamConfig(defence=defence, packet_loss=0.02)
    steps = 200
    res = batched.simulate(
        config, x0, plans, [np.random.default_rng(100 + s) for s in seeds], steps, record_traces=True
    )
    for b, s in enumerate(seeds):
        single = batched.simulate(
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
    from resilient.method import log_writer as logs

    x0 = scenarios.experiment_initial_positions()
    config = team_step.TeamConfig()
    _, log = _one_at_a_time(config, x0, scenarios.experiment_schedule("deception").compile(8, DT), 1, 30)
    assert log["x_hat"].shape == (30, 8, 2) and log["mode"].dtype == np.int8
    for key in logs.STEP_KEYS:
        if key != "poses":
            assert key in log, key
    assert np.allclose(log["phi"].mean(axis=-1), log["extra_phi_mean"])


def test_unicycle_with_barrier_keeps_robots_apart():
    x0 = scenarios.experiment_initial_positions()[None]
    plan = attack_plan.AttackPlan.stack([AttackSchedule(()).compile(8, DT)])
    rngs = [np.random.default_rng(0)]
    res = batched.simulate(team_step.TeamConfig(), x0, plan, rngs, 60, dynamics="unicycle", record_traces=True)
    assert res.criterion == "centroid"
    x = res.traces["x"][0, : res.end_step[0]]
    d = network.pairwise_distances(x)
    d[:, np.arange(8), np.arange(8)] = np.inf
    assert d.min() > 0.12
    assert res.max_centroid_final_m[0] < scenarios.experiment_initial_positions().std() * 4


def test_config_checks_and_json_round_trip(tmp_path):
    from resilient.method.config_io import load_json, save_json

    with pytest.raises(ValueError, match="defence"):
        team_step.TeamConfig(defence="magic")
    with pytest.raises(ValueError, match="supervisor"):
        team_step.TeamConfig(supervisor=sv.SupervisorConfig(dt=0.05))
    cfg = team_step.TeamConfig(defence="wmsr", packet_loss=0.1)
    save_json(cfg, tmp_path / "team.json")
    back = load_json(team_step.TeamConfig, tmp_path / "team.json")
    assert back.defence == "wmsr" and back.packet_loss == 0.1 and back.model == cfg.model
    with pytest.raises(ValueError, match="n_robots|kappa"):
        team_step.init_team_state(team_step.TeamConfig(), np.zeros((40, 2)))
    with pytest.raises(ValueError, match="plans"):
        x0, plans, rngs = _batch(8, [0, 1], lambda s: AttackSchedule(()))
        batched.simulate(team_step.TeamConfig(), x0, plans.take([0]), rngs, 10)


def _chain(n=7, spacing=0.55):
    """Robots on a line, each in range of its two neighbours only (a chain)."""
    return np.stack([np.arange(n) * spacing - spacing * (n - 1) / 2, np.zeros(n)], axis=1)


def test_p2_leaders_bridged_only_by_followers_still_reach_consensus():
    # DoS on every second robot of a chain: the leaders have no leader neighbour at
    # all. The paper's "leaders run P0 among leaders only" (weight 0) freezes them;
    # the default weak link to follower neighbours keeps the team together.
    n = 7
    x0 = np.repeat(_chain(n)[None], 2, axis=0)
    sched = AttackSchedule((DoS(targets=(1, 3, 5), start_s=0.0),))
    plans = attack_plan.AttackPlan.stack([sched.compile(n, DT)] * 2)
    out = {}
    for w in (0.0, protocols.ProtocolConfig().leader_follower_weight):
        cfg = team_step.TeamConfig(protocol=protocols.ProtocolConfig(leader_follower_weight=w))
        out[w] = batched.simulate(cfg, x0, plans, [np.random.default_rng(s) for s in (1, 2)], 1500, record_traces=True)
    paper, ours = out[0.0], out[protocols.ProtocolConfig().leader_follower_weight]
    assert ours.consensus.all() and not paper.consensus.any()
    assert (paper.max_pairwise_final_m > 2.5).all()  # the leaders did not move
    for res in (paper, ours):
        modes = res.traces["mode"][0, res.end_step[0] - 1]
        assert modes.tolist() == [sv.P2_LEADER, sv.P2_FOLLOWER] * 3 + [sv.P2_LEADER]
        assert (res.isolated_followers == 0).all()


def test_stall_rule_ends_hopeless_runs_early_without_changing_outcomes():
    n = 8
    # two clusters 2 m apart: hopeless; and a connected start that converges
    split = np.concatenate([_chain(4, 0.3) - [1.0, 0.0], _chain(4, 0.3) + [1.0, 0.0]])
    x0 = np.stack([split, scenarios.random_initial_positions(n, np.random.default_rng(0))])
    plans = attack_plan.AttackPlan.stack([AttackSchedule(()).compile(n, DT)] * 2)
    runs = {}
    for stall_s in (0.0, team_step.TeamConfig().stall_s):
        cfg = team_step.TeamConfig(defence="none", stall_s=stall_s)
        runs[stall_s] = batched.simulate(cfg, x0, plans, [np.random.default_rng(s) for s in (1, 2)], 600)
    off, on = runs[0.0], runs[team_step.TeamConfig().stall_s]
    assert off.consensus.tolist() == on.consensus.tolist() == [False, True]
    assert on.stalled.tolist() == [True, False] and not off.stalled.any()
    assert off.end_step[0] == 600 and on.end_step[0] < 600  # ended stall_s after the clusters settled
    assert on.end_step[1] == off.end_step[1] and on.time_to_consensus_s[1] == off.time_to_consensus_s[1]
    with pytest.raises(ValueError, match="stall_s"):
        team_step.TeamConfig(stall_s=-1.0)


def test_follower_observer_integrates_the_guarded_command():
    # Two robots 0.698 m apart, robot 1 a DoS follower with an observer state pushing it
    # away from robot 0: the link guard must cut its command, and the observer must
    # integrate the command after the cut.
    cfg = team_step.TeamConfig()
    x = np.array([[0.0, 0.0], [0.698, 0.0]])
    state = team_step.init_team_state(cfg, x)
    far = np.iinfo(np.int64).max // 4
    det = state.detector._replace(since_dos=np.array([far, 0]))  # robot 1's DoS flag is live
    state = state._replace(detector=det, v_obs=np.array([[0.0, 0.0], [-0.2, 0.0]]))  # F v points to +x
    streams = Streams(np.random.default_rng(0))
    u, new, rec = team_step.team_step(cfg, state, x, np.zeros(2, bool), x, streams)
    assert rec.mode.tolist() == [sv.P0, sv.P2_FOLLOWER]  # robot 0 hears of the flag next step
    g, m = cfg.protocol.follower, cfg.model
    u_unguarded = np.clip(-0.2 * g.F[0, 0], -cfg.protocol.v_max, cfg.protocol.v_max)
    assert 0.0 <= u[1, 0] < 0.5 * u_unguarded  # the guard cut it
    xi = state.v_obs[1] @ m.C.T - rec.x_hat[1] @ m.C.T - (-(rec.x_hat[0] @ m.C.T))
    expected = state.v_obs[1] @ m.A.T + u[1] @ m.B.T + g.dt * g.c * (xi @ g.L.T)
    assert np.allclose(new.v_obs[1], expected, atol=1e-12)
    assert np.array_equal(new.v_obs[0], [0.0, 0.0])


def test_run_does_not_end_before_its_last_attack_window_opens():
    # The paper's hybrid experiment: deception 3-8 s, then DoS from 11 s. The team
    # converges before 11 s, but a run only ends once consensus has held after the
    # DoS window opened (the robots' first onsets are at 3 s).
    x0 = scenarios.experiment_initial_positions()[None]
    plan = attack_plan.AttackPlan.stack([scenarios.experiment_schedule("hybrid").compile(8, DT)])
    res = batched.simulate(team_step.TeamConfig(), x0, plan, [np.random.default_rng(3)], 900)
    assert res.consensus[0]
    assert res.end_step[0] * DT >= 11.0 + team_step.TeamConfig().hold_s - 1e-9


def test_team_log_carries_the_glr_and_round_trips_through_the_schema(tmp_path):
    from resilient.method import config_io as rconfig
    from resilient.method import log_writer as logs
    from resilient.report import log_reader

    x0 = scenarios.experiment_initial_positions()
    cfg = team_step.TeamConfig()
    sched = scenarios.experiment_schedule("deception")
    _, log = _one_at_a_time(cfg, x0, sched.compile(8, DT), 1, 150)  # deception from 3 s = step 91
    assert log["glr"].shape == (150, 8) and (log["glr"] >= 0).all()
    assert float(log["threshold_glr"]) == cfg.detection.glr_threshold
    attacked = [0, 1, 3, 7]
    # the bias GLR is what sees the onset transient: it crosses its threshold on the liars
    assert (log["glr"][91:, attacked] > cfg.detection.glr_threshold).any(axis=0).sum() >= 3
    arrays = dict(log)
    arrays["poses"] = np.concatenate([log["x"], np.zeros((150, 8, 1))], axis=-1)
    arrays["attack_windows"] = logs.attack_windows_array([(i, 1, 3.0, None) for i in attacked])
    arrays["meta"] = {"scenario": "deception", "n_robots": 8, "dt": DT}
    arrays["config"] = rconfig.to_dict(cfg)
    arrays["schedule"] = rconfig.to_dict(sched)
    back = log_reader.load_log(logs.save_log(tmp_path / "log.npz", arrays))
    assert np.array_equal(back["glr"], log["glr"])
    assert back.threshold("glr").shape == (150, 8)
    # the statistic and its threshold come together; older logs have neither
    with pytest.raises(logs.LogFormatError, match="threshold_glr"):
        logs.save_log(tmp_path / "bad.npz", {k: v for k, v in arrays.items() if k != "threshold_glr"})
    old = log_reader.load_log(logs.save_log(tmp_path / "old.npz", {k: v for k, v in arrays.items() if "glr" not in k}))
    with pytest.raises(KeyError, match="threshold_glr"):
        old.threshold("glr")


def test_team_step_predicts_with_the_applied_velocity():
    # A robot whose command is cut (certificate, stale actuator) moves less than
    # commanded; the filter must predict with what it applied.
    cfg = team_step.TeamConfig(defence="none")
    x0 = scenarios.experiment_initial_positions()
    n = x0.shape[0]
    runs = {}
    for applied in (False, True):
        streams = Streams(np.random.default_rng(4))
        tm = team.Team(cfg, n, x0, streams)
        x = x0.copy()
        u_a = np.zeros_like(x0)
        for _k in range(40):
            y = measure(x, cfg.model, streams)
            u = tm.step(y, np.zeros(n, bool), x, u_applied=u_a if applied else None)
            u_a = 0.5 * u  # the actuator delivers half of every command
            x = x + DT * u_a
        runs[applied] = tm.log()
    err = {a: np.abs(runs[a]["x_hat"][-1] - runs[a]["x"][-1]).mean() for a in runs}
    res = {a: np.abs(runs[a]["residual"][10:].mean(axis=0)).mean() for a in runs}
    assert res[True] < 0.5 * res[False]  # no persistent offset in the residual
    assert err[True] <= err[False]
    with pytest.raises(ValueError, match="u_applied"):
        team.Team(cfg, n, x0, np.random.default_rng(0)).step(x0, np.zeros(n, bool), x0, u_applied=np.zeros(3))
