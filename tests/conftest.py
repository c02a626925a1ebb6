"""Test-wide settings: headless drawing, no real-time pacing in rps, and the user's caches kept away.

The start-up cache (``docs/rps.md``, "Start-up cache") is off for the suite,
so every start-up test drives for real, and its folder is a temporary one of
this session, so nothing the tests run (child processes included) reads or
writes the user's cache. The compiled DoA rows built ahead of time
(:mod:`resilient.simulation.doa_ahead`) go to a folder of this session too:
the first dry run that wants them builds them there, once. ``tests/rps_shim/test_startup_cache.py`` turns it on
in folders of its own. Tests that clear the ``RPS_*`` switches keep these two.
"""

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("RPS_HEADLESS", "1")
os.environ.setdefault("RPS_REALTIME", "0")

# Forced, whatever the caller's environment says: the suite never uses the user's cache.
_CACHE_DIR = tempfile.mkdtemp(prefix="rps-test-cache-")
atexit.register(shutil.rmtree, _CACHE_DIR, ignore_errors=True)
os.environ["RPS_CACHE_DIR"] = _CACHE_DIR
os.environ["RPS_STARTUP_CACHE"] = "0"
_KERNEL_DIR = tempfile.mkdtemp(prefix="resilient-test-kernels-")
atexit.register(shutil.rmtree, _KERNEL_DIR, ignore_errors=True)
os.environ["RESILIENT_CACHE_DIR"] = _KERNEL_DIR

import matplotlib  # noqa: E402

matplotlib.use("Agg")


@pytest.fixture(scope="session")
def ahead_folder() -> Path:
    """The session's kernel cache holding this machine's DoA rows built ahead of time.

    Built here unless a dry run of the session built them already (5-10 s, once);
    skips the test without numba (the fast extra).
    """
    from resilient.simulation import doa_ahead, host_cache, kernels

    if not kernels.numba_available():
        pytest.skip("numba (the fast extra) not installed")
    folder = host_cache.cache_dir()
    assert folder is not None
    if doa_ahead.load(folder) is None:
        assert doa_ahead.build(folder) is not None
    return folder
