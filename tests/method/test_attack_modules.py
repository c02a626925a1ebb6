"""The attack layer's topic modules each name what they hold; mu = 1 jams from the onset on."""

import importlib

import numpy as np
import pytest

from resilient.method.attacks import layer, schedule
from resilient.method.attacks import plan as attacks_plan
from resilient.method.streams import Streams

DT = 0.033


@pytest.mark.parametrize("module", ["attacks", "attacks.schedule", "attacks.plan", "attacks.layer"])
def test_every_module_has_all_and_its_names_exist(module):
    mod = importlib.import_module(f"resilient.method.{module}")
    assert all(hasattr(mod, name) for name in mod.__all__)


def test_mu_one_jams_samples_and_commands_every_step_from_the_onset():
    n, onset_s, steps = 4, 1.0, 120
    plan = schedule.AttackSchedule((schedule.DoS((1, 2), start_s=onset_s, mu=1.0),)).compile(n, DT)
    streams = Streams(np.random.default_rng(3))
    state = layer.init_attack_state(plan)
    k0 = attacks_plan.window_step(onset_s, DT)
    for k in range(steps):
        y = np.full((n, 2), float(k))  # a fresh sample differs from every earlier one
        u = np.full((n, 2), -float(k))
        ya, stale, state = layer.attack_measurements(plan, k, y, state, streams)
        ua, state = layer.attack_commands(plan, k, u, state, stale)
        jammed = k >= k0
        assert list(stale) == [False, jammed, jammed, False]
        # The jammed robots keep the last sample and command delivered before the onset.
        want = float(k0 - 1) if jammed else float(k)
        assert np.all(ya[[1, 2]] == want) and np.all(ua[[1, 2]] == -want)
        assert np.all(ya[[0, 3]] == k) and np.all(ua[[0, 3]] == -k)
