"""Headless mode drops ``draw_idle()`` renders of Agg canvases (docs/rps.md, ``RPS_HEADLESS``).

Each case runs in a fresh interpreter, because the change is process-wide (it is
made on matplotlib's Agg canvas class) and must not leak into other tests.
"""

import json
import os
import subprocess
import sys

import pytest

CHILD = r"""
import io, json
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import rps.robotarium as robotarium

fig, ax = plt.subplots()
ax.plot([0, 1], [0, 1])
renders = []
fig.canvas.mpl_connect("draw_event", lambda event: renders.append(1))
r = robotarium.Robotarium(number_of_robots=1, show_figure=False, sim_in_real_time=False,
                          initial_conditions=np.array([[0.0], [0.0], [0.0]]), skip_initialization=True)
fig.canvas.draw_idle()
after_idle = len(renders)
fig.savefig(io.BytesIO(), format="png")
after_save = len(renders)
fig.canvas.draw()
print(json.dumps({"backend": matplotlib.get_backend(), "idle": after_idle, "save": after_save,
                  "draw": len(renders)}))
"""


def _run(headless: str) -> dict:
    keep = ("RPS_STARTUP_CACHE", "RPS_CACHE_DIR")  # the start-up cache stays off, in the session's folder
    env = {k: v for k, v in os.environ.items() if not k.startswith("RPS_") or k in keep}
    env.update(MPLBACKEND="Agg", RPS_HEADLESS=headless, RPS_REALTIME="0")
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True,
                         timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("headless, idle", [("1", 0), ("0", 1)])
def test_draw_idle_renders_only_with_a_screen(headless, idle):
    counts = _run(headless)
    assert counts["backend"].lower() == "agg"
    assert counts["idle"] == idle  # headless: the request is dropped
    assert counts["save"] == idle + 1  # savefig always renders
    assert counts["draw"] == idle + 2  # and so does an explicit draw()
