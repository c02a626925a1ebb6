"""The attack layer's topic modules: ``resilient.attacks`` re-exports them all; mu = 1 jams from the onset on."""

import importlib

import numpy as np
import pytest

from resilient import attacks as at
from resilient.streams import Streams

DT = 0.033


@pytest.mark.parametrize("module", ["attacks", "attack_schedule", "attack_plan", "attack_layer"])
def test_every_module_has_all_and_its_names_exist(module):
    mod = importlib.import_module(f"resilient.{module}")
    assert mod.__all__ and all(hasattr(mod, name) for name in mod.__all__)


def test_public_import_paths_keep_working():
    from resilient import attack_layer, attack_plan, attack_schedule

    for name in ("Deception", "DoS", "AttackSchedule"):
        assert getattr(at, name) is getattr(attack_schedule, name)
    for name in ("AttackPlan", "NEVER", "PROFILES", "window_step"):
        assert getattr(at, name) is getattr(attack_plan, name)
    for name in ("AttackState", "init_attack_state", "attack_measurements", "attack_commands"):
        assert getattr(at, name) is getattr(attack_layer, name)
    assert set(attack_schedule.__all__) | set(attack_plan.__all__) | set(attack_layer.__all__) <= set(at.__all__)


def test_mu_one_jams_samples_and_commands_every_step_from_the_onset():
    n, onset_s, steps = 4, 1.0, 120
    plan = at.AttackSchedule((at.DoS((1, 2), start_s=onset_s, mu=1.0),)).compile(n, DT)
    streams = Streams(np.random.default_rng(3))
    state = at.init_attack_state(plan)
    k0 = at.window_step(onset_s, DT)
    for k in range(steps):
        y = np.full((n, 2), float(k))  # a fresh sample differs from every earlier one
        u = np.full((n, 2), -float(k))
        ya, stale, state = at.attack_measurements(plan, k, y, state, streams)
        ua, state = at.attack_commands(plan, k, u, state, stale)
        jammed = k >= k0
        assert list(stale) == [False, jammed, jammed, False]
        # The jammed robots keep the last sample and command delivered before the onset.
        want = float(k0 - 1) if jammed else float(k)
        assert np.all(ya[[1, 2]] == want) and np.all(ua[[1, 2]] == -want)
        assert np.all(ya[[0, 3]] == k) and np.all(ua[[0, 3]] == -k)
