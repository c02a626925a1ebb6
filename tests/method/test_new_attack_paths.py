"""Each new attack in the per-script loop (Team, wrappers) and in the batched simulation: the same numbers."""

from __future__ import annotations

import dataclasses
import importlib
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from resilient.method import scenarios, team_step
from resilient.method.attacks.custom import LinkAttack, UserDefined
from resilient.method.attacks.link import Delay
from resilient.method.attacks.plan import AttackPlan
from resilient.method.attacks.schedule import AttackSchedule
from resilient.method.streams import Streams
from resilient.method.wrappers import AttackLayer, SensorLayer
from resilient.simulation import batched
from resilient.simulation.plant import ModelPlant, run_model_loop

N = 8


@dataclasses.dataclass(frozen=True)
class Jitter(LinkAttack):
    """A user-defined deception: its own noise on the positions, commands scaled by ``gain``."""

    sigma: float = 0.05
    gain: float = 0.5

    def measurements(self, k, y, stale, active, state, streams):
        out = np.array(y, copy=True)
        out[..., :2] += self.sigma * streams.normal("z", (y.shape[-2], 2))
        return out, stale, state

    def commands(self, k, u, active, state):
        return self.gain * u, state


KINDS = ["delay", "replay", "stealthy", "coordinated", Jitter()]


def _batch(kind, seeds, cfg):
    x0 = np.stack([scenarios.random_initial_positions(N, np.random.default_rng(s)) for s in seeds])
    scheds = [scenarios.random_schedule(N, 0.5, kind, np.random.default_rng(s), start_range_s=(1.0, 2.0))
              for s in seeds]
    return x0, AttackPlan.stack([sc.compile(N, cfg.dt) for sc in scheds])


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k if isinstance(k, str) else "user")
def test_script_loop_and_batch_give_the_same_run(kind):
    cfg = team_step.TeamConfig()
    seeds, steps = [3, 4], 150
    x0, plans = _batch(kind, seeds, cfg)
    res = batched.simulate(cfg, x0, plans, [np.random.default_rng(100 + s) for s in seeds], steps, record_traces=True)
    assert res.traces is not None
    for b, s in enumerate(seeds):
        alone = batched.simulate(cfg, x0[b : b + 1], plans.take([b]), [np.random.default_rng(100 + s)], steps,
                                 record_traces=True)
        assert alone.traces is not None
        for key in ("x", "x_hat", "flag", "mode", "stale"):
            assert np.array_equal(alone.traces[key][0], res.traces[key][b], equal_nan=True), key
        end = int(res.end_step[b])
        log = run_model_loop(cfg, x0[b], plans.run(b), np.random.default_rng(100 + s), end)
        np.testing.assert_allclose(log["x"], res.traces["x"][b, :end], rtol=0, atol=1e-9)
        np.testing.assert_allclose(log["x_hat"], res.traces["x_hat"][b, :end], rtol=0, atol=1e-9)
        for key in ("flag", "mode", "stale"):
            assert np.array_equal(log[key], res.traces[key][b, :end]), key
    assert plans.attacked.sum() == 2 * N // 2  # the runs were attacked (half the team each)


def test_user_attack_runs_in_team_with_the_wrappers_as_in_the_batch():
    # The per-script form a script uses: its own Robotarium-like plant, the sensor and attack layers, Team.
    cfg = team_step.TeamConfig()
    x0 = scenarios.random_initial_positions(N, np.random.default_rng(1))
    schedule = AttackSchedule((UserDefined(Jitter(), (0, 5), 1.0), Delay((2,), 1.5, steps=(4, 8))))
    plan = schedule.compile(N, cfg.dt)
    steps = 120
    res = batched.simulate(cfg, x0[None], AttackPlan.stack([plan]), [np.random.default_rng(7)], steps,
                           record_traces=True)
    log = run_model_loop(cfg, x0, schedule, np.random.default_rng(7), int(res.end_step[0]))
    assert res.traces is not None
    np.testing.assert_allclose(log["x_hat"], res.traces["x_hat"][0], rtol=0, atol=1e-9)
    # The layers take the schedule itself too (compiled at the plant's TIME_STEP).
    streams = Streams(np.random.default_rng(7))
    plant = ModelPlant(cfg.model, x0, cfg.dt, streams)
    env = AttackLayer(SensorLayer(plant, cfg.model, streams), schedule, streams, safety=None)
    assert env.plan == plan
    poses = env.get_poses()
    assert poses.shape == (3, N) and not env.stale.any()


def test_actuator_delay_goes_through_the_certificate_in_the_wrapper():
    cfg = team_step.TeamConfig()
    x0 = scenarios.random_initial_positions(4, np.random.default_rng(2))
    schedule = AttackSchedule((Delay((1,), 0.0, steps=2),))
    plant = ModelPlant(cfg.model, x0, cfg.dt)
    calls = []

    def safety(dxu, poses):
        calls.append(dxu.copy())
        return dxu

    env = AttackLayer(plant, schedule, np.random.default_rng(0), safety, commands="nominal")
    sent = []
    for k in range(6):
        env.get_poses()
        cmd = np.full((2, 4), float(k + 1))
        sent.append(cmd)
        env.set_velocities(np.arange(4), cmd)
        env.step()
        want = sent[k - 2][:, 1] if k >= 2 else np.zeros(2)  # nothing was sent 2 steps before the start
        np.testing.assert_array_equal(env.executed_command[:, 1], want)
        np.testing.assert_array_equal(env.executed_command[:, 0], cmd[:, 0])
    assert len(calls) == 6  # every executed command was certified


def test_the_documented_example_runs_in_a_script_loop_and_a_batch(tmp_path, monkeypatch):
    doc = (Path(__file__).resolve().parents[2] / "docs" / "method.md").read_text()
    code = re.search(r"A complete example, a file `freeze.py`.*?```python\n(.*?)```", doc, re.S)
    assert code is not None, "docs/method.md: the user-defined attack's example is gone"
    (tmp_path / "freeze.py").write_text(code.group(1))
    monkeypatch.syspath_prepend(str(tmp_path))
    freeze = importlib.import_module("freeze")
    try:
        cfg = team_step.TeamConfig()
        x0 = scenarios.random_initial_positions(N, np.random.default_rng(4))
        schedule = AttackSchedule((UserDefined(freeze.Freeze(), targets=(0, 3), start_s=1.0),))
        steps = 100
        res = batched.simulate(cfg, x0[None], AttackPlan.stack([schedule.compile(N, cfg.dt)]),
                               [np.random.default_rng(2)], steps, record_traces=True)
        log = run_model_loop(cfg, x0, schedule, np.random.default_rng(2), int(res.end_step[0]))
        assert res.traces is not None
        np.testing.assert_allclose(log["x_hat"], res.traces["x_hat"][0], rtol=0, atol=1e-9)
        k0 = int(np.ceil(1.0 / cfg.dt - 1e-9))
        y = log["y"]
        assert np.array_equal(y[k0:, [0, 3]], np.broadcast_to(y[k0, [0, 3]], y[k0:, [0, 3]].shape))  # frozen
        assert not np.array_equal(y[k0 + 5, 1], y[k0, 1])
    finally:
        sys.modules.pop("freeze", None)
