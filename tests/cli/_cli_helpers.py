"""Helpers of the command-line tests: synthetic logs and a module blocker that mimics the testbed."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from resilient.method.constants import KIND_DECEPTION, KIND_DOS
from resilient.method.log_writer import LogRecorder

#: Packages the testbed does not have; the blocker makes importing them fail.
BLOCKED = ("cvxpy", "filterpy", "resilient", "osqp", "clarabel", "scs")


def write_blocker(folder: Path, blocked=BLOCKED) -> Path:
    """Write a ``sitecustomize.py`` into ``folder`` that makes ``import <blocked>`` fail; return the folder.

    Put the folder on ``PYTHONPATH`` of a subprocess: the interpreter then
    behaves like the testbed's as far as these packages go (they are
    installed here, so hiding them is the only way to test without them).
    """
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sitecustomize.py").write_text(
        textwrap.dedent(
            f"""
            import sys

            _BLOCKED = {tuple(blocked)!r}


            class _TestbedBlocker:
                def find_spec(self, name, path=None, target=None):
                    if name.split(".")[0] in _BLOCKED:
                        raise ModuleNotFoundError(f"No module named {{name!r}} (hidden: not on the testbed)", name=name)
                    return None


            sys.meta_path.insert(0, _TestbedBlocker())
            """
        )
    )
    return folder


def make_log(path: Path, *, n: int = 3, steps: int = 300, dt: float = 0.033, converge: bool = True) -> Path:
    """A synthetic log: robots move to their centroid (or not), robot 1 deceived from 2 s, robot 2 DoS'd from 4 s.

    Robot 1 is flagged deception at 3 s, robot 2 first flagged deception (wrong)
    at 5 s then DoS at 6 s, robot 0 raises one false DoS flag at 1 s.
    """
    rng = np.random.default_rng(0)
    rec = LogRecorder(n, dt)
    x0 = np.array([[-0.5, 0.0], [0.5, 0.0], [0.0, 0.5], [0.0, -0.5], [0.3, 0.3]])[:n]
    target = x0.mean(axis=0)
    for k in range(steps):
        t = k * dt
        a = min(1.0, t / 5.0) if converge else 0.0
        x = x0 + a * (target - x0)
        flag = np.zeros(n, dtype=np.int8)
        if t >= 3.0:
            flag[1] = KIND_DECEPTION
        if 5.0 <= t < 6.0:
            flag[2] = KIND_DECEPTION
        elif t >= 6.0:
            flag[2] = KIND_DOS
        if 1.0 <= t < 1.2:
            flag[0] = KIND_DOS
        noise = 0.01 * rng.standard_normal((n, 2))
        rec.record(
            poses=np.concatenate([x, np.zeros((n, 1))], axis=1),
            x=x,
            y=x + noise,
            x_hat=x + noise / 2,
            residual=noise,
            u=np.zeros((n, 2)),
            stale=np.zeros(n, dtype=bool),
            cusum=np.abs(noise[:, 0]) * 100,
            bernoulli=np.zeros(n),
            doa=np.zeros(n),
            alarm_deception=flag == KIND_DECEPTION,
            alarm_dos=flag == KIND_DOS,
            flag=flag,
            mode=np.where(flag > 0, 1, 0).astype(np.int8),
            phi=np.linalg.norm(x - x.mean(axis=0), axis=1),
        )
    return rec.save(
        path,
        meta={"scenario": "synthetic", "seed": 0, "defence": "switching", "collision_avoidance": True},
        config={"note": "synthetic"},
        schedule={"attacks": []},
        thresholds={"cusum": 5.0, "bernoulli": 4.0, "doa": 3.0},
        attack_windows=[(1, KIND_DECEPTION, 2.0, None), (2, KIND_DOS, 4.0, None)],
    )
