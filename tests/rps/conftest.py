"""Fixtures of the rps tests, and a guard against pytest's import of this folder as a package named ``rps``.

pytest (rootdir-style imports) puts ``tests/`` on ``sys.path``, and the folder
``tests/rps`` (no ``__init__.py``) then shadows the real ``rps`` as an empty
namespace package when ``import rps`` comes first from a test. Submodules
still load from ``rps_shim/`` (the editable finder), so only the top-level
module object is wrong; it is replaced here by the real one, keeping every
submodule already imported (no class is duplicated).
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest


def _ensure_real_rps() -> None:
    top = sys.modules.get("rps")
    if top is not None and getattr(top, "__file__", None):
        return
    origin = Path(importlib.util.find_spec("rps.errors").origin).parent
    spec = importlib.util.spec_from_file_location("rps", origin / "__init__.py", submodule_search_locations=[str(origin)])
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name, sub in list(sys.modules.items()):
        if name.startswith("rps.") and name.count(".") == 1:
            setattr(module, name.split(".")[1], sub)
    sys.modules["rps"] = module


_ensure_real_rps()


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
