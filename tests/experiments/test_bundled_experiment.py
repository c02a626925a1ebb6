"""A bundled experiment runs where only the testbed's packages exist, and gives the unbundled script's log."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from resilient import logs
from resilient.bundle import bundle_script
from resilient.check import check_script

from _experiment_helpers import EXPERIMENTS_DIR

HIDDEN = ("cvxpy", "filterpy", "resilient", "osqp", "clarabel", "scs", "ecos")


def _blocker(folder: Path) -> Path:
    """A sitecustomize that makes the packages the testbed lacks unimportable (they are installed here)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sitecustomize.py").write_text(
        textwrap.dedent(
            f"""
            import sys

            class _TestbedBlocker:
                def find_spec(self, name, path=None, target=None):
                    if name.split(".")[0] in {HIDDEN!r}:
                        raise ModuleNotFoundError(f"No module named {{name!r}} (not on the testbed)", name=name)
                    return None

            sys.meta_path.insert(0, _TestbedBlocker())
            """
        )
    )
    return folder


def _run(script: Path, cwd: Path, extra_path: str | None) -> subprocess.CompletedProcess:
    env = dict(os.environ, RPS_HEADLESS="1", RPS_SHOW_FIGURE="0", RPS_REALTIME="0", MPLBACKEND="Agg", RESILIENT_DURATION_S="4")
    env.pop("RPS_REPORT", None)
    if extra_path:
        env["PYTHONPATH"] = extra_path
    cwd.mkdir(parents=True, exist_ok=True)
    return subprocess.run([sys.executable, str(script)], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("name", ["hybrid"])
def test_bundle_runs_without_cvxpy_filterpy_resilient_and_matches_the_script(tmp_path: Path, name: str) -> None:
    result = bundle_script(EXPERIMENTS_DIR / f"{name}.py", tmp_path / "upload")
    embedded = {m.name for m in result.modules}
    assert {"_common", "resilient.team", "resilient.wrappers", "filterpy.kalman.kalman_filter"} <= embedded
    assert not any(m.startswith(("cvxpy", "rps")) for m in embedded)

    blocked = _run(result.path, tmp_path / "bundled", str(_blocker(tmp_path / "blocker")))
    assert blocked.returncode == 0, blocked.stderr[-3000:]
    assert "Your script will run on the Robotarium" in blocked.stdout
    plain = _run(EXPERIMENTS_DIR / f"{name}.py", tmp_path / "plain", None)
    assert plain.returncode == 0, plain.stderr[-3000:]

    a = logs.load_log(tmp_path / "bundled" / f"{name}_log.npz")
    b = logs.load_log(tmp_path / "plain" / f"{name}_log.npz")
    assert set(a.arrays) == set(b.arrays)
    for key in a.arrays:
        if key == "meta":
            continue  # holds the creation time
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert {k: v for k, v in a.meta.items() if k != "created_utc"} == {k: v for k, v in b.meta.items() if k != "created_utc"}

    # And the pre-flight check finds nothing blocking in the bundle.
    report = check_script(result.path, dynamic=False)
    assert report.ready, report.format_text()
