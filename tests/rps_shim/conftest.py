"""Fixtures of the rps tests (the folder is named after the source folder ``rps_shim/``;
a test folder named ``rps`` would shadow the installed package on ``sys.path``)."""

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _rps_environment(monkeypatch):
    """Each test starts headless, without pacing, video or report, and with the legacy warnings re-armed."""
    monkeypatch.setenv("RPS_HEADLESS", "1")
    monkeypatch.setenv("RPS_REALTIME", "0")
    for name in ("RPS_SHOW_FIGURE", "RPS_VIDEO", "RPS_REPORT"):
        monkeypatch.delenv(name, raising=False)
    from rps import compat

    compat._reset_warnings()
    state = np.random.get_state()
    yield
    np.random.set_state(state)


def make_robotarium(n=3, poses=None, **kwargs):
    """A Robotarium with the robots placed directly (no start-up drive): fast, for behaviour tests."""
    import rps.robotarium as robotarium

    if poses is None:
        poses = np.vstack((np.linspace(-1.0, 1.0, n), np.zeros(n), np.zeros(n))) if n > 1 else np.zeros((3, n))
    kwargs.setdefault("skip_initialization", True)
    return robotarium.Robotarium(number_of_robots=poses.shape[1], initial_conditions=poses, **kwargs)


@pytest.fixture
def make_r():
    """Factory fixture: ``make_r(n=3, poses=None, **kwargs)`` -> Robotarium placed directly at ``poses``."""
    return make_robotarium
