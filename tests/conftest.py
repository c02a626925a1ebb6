"""Test-wide settings: headless drawing, no real-time pacing in rps."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("RPS_HEADLESS", "1")
os.environ.setdefault("RPS_REALTIME", "0")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
