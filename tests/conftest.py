"""Test-wide settings: headless drawing, no real-time pacing in rps, and rps's start-up cache kept away.

The start-up cache (``docs/rps.md``, "Start-up cache") is off for the suite,
so every start-up test drives for real, and its folder is a temporary one of
this session, so nothing the tests run (child processes included) reads or
writes the user's cache. ``tests/rps_shim/test_startup_cache.py`` turns it on
in folders of its own. Tests that clear the ``RPS_*`` switches keep these two.
"""

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("RPS_HEADLESS", "1")
os.environ.setdefault("RPS_REALTIME", "0")

# Forced, whatever the caller's environment says: the suite never uses the user's cache.
_CACHE_DIR = tempfile.mkdtemp(prefix="rps-test-cache-")
atexit.register(shutil.rmtree, _CACHE_DIR, ignore_errors=True)
os.environ["RPS_CACHE_DIR"] = _CACHE_DIR
os.environ["RPS_STARTUP_CACHE"] = "0"

import matplotlib  # noqa: E402

matplotlib.use("Agg")
