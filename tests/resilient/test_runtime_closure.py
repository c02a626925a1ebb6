"""Testbed-runtime modules of resilient load nothing beyond stdlib, libraries.txt and filterpy."""

import json
import subprocess
import sys

import pytest

RUNTIME = [
    "constants",
    "team_step",
    "simulation",
    "team",
    "model",
    "sensing",
    "attacks",
    "wrappers",
    "script_loop",
    "logs",
    "estimation",
    "detection",
    "metrics",
    "streams",
    "config",
    "_validate",
]
FORBIDDEN = ("cvxpy", "dask", "distributed", "tqdm", "hypothesis", "osqp", "clarabel", "scs", "pytest")


@pytest.mark.parametrize("mod", RUNTIME)
def test_import_loads_no_forbidden_module(mod):
    code = (
        "import sys, json, numpy as np\n"
        f"import resilient.{mod}\n"
        "from resilient.model import LTIModel\n"
        "from resilient.estimation import KalmanBank\n"
        "KalmanBank(LTIModel.robotarium(), np.zeros((2, 2)))\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = {m.split(".")[0] for m in json.loads(out)}
    assert not loaded & set(FORBIDDEN), loaded & set(FORBIDDEN)
