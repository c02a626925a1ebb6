"""The method, imported and run in a fresh interpreter, loads only stdlib, the testbed's packages and filterpy.

The static side of the same rule is ``tests/test_import_graph.py``; this is
what actually happens when every module of ``resilient.method`` is imported
and a team is built and stepped (filterpy's Kalman filter loaded).
"""

import json
import subprocess
import sys

from resilient.bundle import shipped_modules
from resilient.check import testbed

PROBE = """
import importlib, json, sys
import numpy as np
for name in sys.argv[1:]:
    importlib.import_module(name)
from resilient.method.team import Team
from resilient.method.team_step import TeamConfig
x0 = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]])
team = Team(TeamConfig(), 3, x0, np.random.default_rng(0))
u = team.step(x0, np.zeros(3, bool), x0)
print(json.dumps({"modules": sorted(sys.modules), "u": np.asarray(u).shape}))
"""


def test_the_method_loads_only_what_the_testbed_has():
    out = subprocess.run(
        [sys.executable, "-c", PROBE, *shipped_modules()], capture_output=True, text=True, check=True
    ).stdout
    probe = json.loads(out)
    assert probe["u"] == [3, 2]  # the team was built (filterpy's filter) and stepped
    loaded = {m.split(".")[0] for m in probe["modules"]}
    # cython_runtime: the module every Cython extension (scipy's) registers.
    allowed = set(sys.stdlib_module_names) | set(testbed.testbed_import_names())
    allowed |= {"filterpy", "resilient", "cython_runtime"}
    # Extension modules and private helpers of allowed packages load under their own names.
    extra = {m for m in loaded - allowed if not m.startswith("_")}
    assert not extra, f"the method loaded {sorted(extra)}"


def test_the_probe_sees_a_forbidden_import():
    # Negative control: the same probe, told to import the host's sweep, loads more than the testbed has.
    out = subprocess.run(
        [sys.executable, "-c", PROBE, "resilient.sweep.driver"], capture_output=True, text=True, check=True
    ).stdout
    loaded = {m.split(".")[0] for m in json.loads(out)["modules"]}
    assert loaded - set(sys.stdlib_module_names) - set(testbed.testbed_import_names()) - {"filterpy", "resilient"}
