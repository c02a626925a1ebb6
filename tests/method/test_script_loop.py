"""The per-script loop (resilient.method.script_loop) on the single-integrator plant (resilient.simulation.plant)."""

import numpy as np
import pytest

from resilient.method import scenarios, team_step
from resilient.method.attacks.schedule import AttackSchedule
from resilient.method.plant_maps import PlantMaps, identity_maps
from resilient.method.script_loop import run_script_loop
from resilient.method.streams import Streams
from resilient.simulation.plant import ModelPlant


def _plant(n=8, seed=0, **kw):
    x0 = scenarios.random_initial_positions(n, np.random.default_rng(seed))
    config = team_step.TeamConfig()
    return config, x0, ModelPlant(config.model, x0, config.dt, **kw)


class _Stop(Exception):
    pass


class _StoppingPlant(ModelPlant):
    """Raises in its step number ``stop_at`` (0-based), like a script stopped mid-run."""

    def __init__(self, *a, stop_at, **kw):
        super().__init__(*a, **kw)
        self.stop_at, self.steps = stop_at, 0

    def step(self):
        if self.steps == self.stop_at:
            raise _Stop
        self.steps += 1
        super().step()


def test_plant_moves_by_the_model_and_reports_poses_with_heading_zero():
    config, x0, plant = _plant()
    poses = plant.get_poses()
    assert poses.shape == (3, 8) and np.array_equal(poses[:2].T, x0) and not poses[2].any()
    u = np.tile([[0.1], [-0.05]], (1, 8))
    plant.set_velocities(np.arange(8), u)
    plant.step()
    np.testing.assert_allclose(plant.get_poses()[:2].T, x0 + config.dt * u.T, rtol=0, atol=1e-15)


def test_plant_refuses_bad_input():
    config, x0, plant = _plant()
    with pytest.raises(ValueError, match="velocities"):
        plant.set_velocities(np.arange(8), np.zeros((3, 8)))
    with pytest.raises(ValueError, match="x0"):
        ModelPlant(config.model, np.zeros((8, 3)), config.dt)
    with pytest.raises(TypeError, match="streams"):
        ModelPlant(config.model, x0, config.dt, process_noise=True)
    with pytest.raises(TypeError, match="maps"):
        run_script_loop(plant, config, AttackSchedule(()), plant.get_poses(), 1, np.random.default_rng(0), None)
    with pytest.raises(ValueError, match="rng"):
        run_script_loop(plant, config, AttackSchedule(()), plant.get_poses(), 1, Streams([np.random.default_rng(0)]),
                        identity_maps())


def test_a_stopped_loop_hands_the_steps_done_to_on_stop_and_reraises():
    config = team_step.TeamConfig()
    x0 = scenarios.experiment_initial_positions()
    schedule = scenarios.experiment_schedule("deception")
    got = []
    plant = _StoppingPlant(config.model, x0, config.dt, stop_at=12)
    with pytest.raises(_Stop):
        run_script_loop(plant, config, schedule, plant.get_poses(), 40, np.random.default_rng(3), identity_maps(),
                        on_stop=got.append)
    (partial,) = got
    # The step that raised had read its poses and stepped the team: 13 steps done, the last one unmoved.
    assert partial["t"].shape[0] == 13 and partial["poses"].shape == (13, 8, 3)
    plant = ModelPlant(config.model, x0, config.dt)
    full = run_script_loop(plant, config, schedule, plant.get_poses(), 13, np.random.default_rng(3), identity_maps())
    assert set(full) == set(partial)
    for key in full:
        np.testing.assert_array_equal(partial[key], full[key], err_msg=key)


def test_the_maps_are_applied_where_the_loop_meets_the_robots():
    """Maps that scale commands by 2 (and back for the filter) move the SI plant twice as far each step."""
    config, x0, plant = _plant()
    calls = {"safety": 0}

    def safety(dxu, poses):
        calls["safety"] += 1
        return dxu

    maps = PlantMaps(lambda v, p: 2.0 * v, lambda p: p[:2], lambda v, p: 0.5 * v, safety)
    log = run_script_loop(plant, config, AttackSchedule(()), plant.get_poses(), 5, np.random.default_rng(1), maps)
    assert calls["safety"] == 5
    # x holds the true points at the start of each step; u_applied is what the filter was told.
    moved = log["x"][1:] - log["x"][:-1]
    np.testing.assert_allclose(moved, 2.0 * config.dt * log["u"][:-1], rtol=0, atol=1e-12)
