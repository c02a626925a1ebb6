"""A script using the five new attacks, bundled for the testbed, runs where only the testbed's packages exist.

The script (written to a temporary folder beside a copy of ``experiments/_common.py`` and a companion module
holding a user-defined attack) is bundled with ``resilient bundle``'s function and dry-run with resilient,
filterpy and cvxpy hidden; its log equals the unbundled script's, bit for bit, and holds each attack's window
with its type.
"""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import numpy as np
from _experiment_helpers import EXPERIMENTS_DIR
from test_bundled_experiment import _assert_same_log, _blocker, _run

from resilient.bundle import bundle_script
from resilient.check.preflight import check_script
from resilient.method.constants import KIND_DECEPTION, KIND_DOS
from resilient.report import log_reader

COMPANION = '''
"""A user-defined attack for the bundled script: the positions a robot reports drift in a circle."""

import dataclasses

import numpy as np

from resilient.method.attacks.custom import LinkAttack


@dataclasses.dataclass(frozen=True)
class Circle(LinkAttack):
    radius_m: float = 0.2
    period_s: float = 4.0
    dt: float = 0.033

    def measurements(self, k, y, stale, active, state, streams):
        phase = 2.0 * np.pi * k * self.dt / self.period_s
        out = np.array(y, copy=True)
        out[..., 0] += self.radius_m * np.cos(phase)
        out[..., 1] += self.radius_m * np.sin(phase)
        return out, stale, state
'''

SCRIPT = '''
"""Five attacks of issue 20 on one team: delay, replay, stealthy, coordinated and a user-defined one."""

import _common
import circle_attack
import rps.robotarium as robotarium

from resilient.method.attacks.custom import UserDefined
from resilient.method.attacks.link import Delay, Replay
from resilient.method.attacks.schedule import AttackSchedule, Coordinated
from resilient.method.attacks.stealthy import Stealthy

SCHEDULE = AttackSchedule((
    Delay((0,), 1.0, steps=(3, 8), measurements=True),
    Replay((1,), 1.5, record_s=1.0),
    Stealthy((2,), 1.0),
    Coordinated((3, 4), 1.0),
    UserDefined(circle_attack.Circle(), (5,), 1.0),
))

r = robotarium.Robotarium(
    number_of_robots=_common.N_ROBOTS,
    show_figure=True,
    initial_conditions=_common.INITIAL_CONDITIONS,
    sim_in_real_time=True,
)
_common.run_experiment(
    r, scenario="new_attacks", schedule=SCHEDULE, defence="switching", initial_conditions=_common.INITIAL_CONDITIONS
)
r.debug()
'''


def write_script(folder: Path) -> Path:
    """Write the script, its companion attack and a copy of ``experiments/_common.py`` into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(EXPERIMENTS_DIR / "_common.py", folder / "_common.py")
    (folder / "circle_attack.py").write_text(textwrap.dedent(COMPANION).lstrip())
    script = folder / "new_attacks.py"
    script.write_text(textwrap.dedent(SCRIPT).lstrip())
    return script


def test_the_new_attacks_run_in_a_bundle_as_in_the_script(tmp_path: Path) -> None:
    script = write_script(tmp_path / "src")
    result = bundle_script(script, tmp_path / "upload")
    embedded = {m.name for m in result.modules}
    assert {"_common", "circle_attack", "resilient.method.attacks.custom", "resilient.method.attacks.stealthy",
            "resilient.method.attacks.link"} <= embedded
    _run(result.path, tmp_path / "bundled", str(_blocker(tmp_path / "blocker")))
    _run(script, tmp_path / "plain", None)
    a = log_reader.load_log(tmp_path / "bundled" / "new_attacks_log.npz")
    b = log_reader.load_log(tmp_path / "plain" / "new_attacks_log.npz")
    _assert_same_log(a, b, atol=0.0)
    windows = np.asarray(a["attack_windows"])
    kinds = {int(row[0]): int(row[1]) for row in windows}
    assert kinds == {0: KIND_DOS, 1: KIND_DECEPTION, 2: KIND_DECEPTION, 3: KIND_DECEPTION, 4: KIND_DECEPTION,
                     5: KIND_DECEPTION}
    # The delayed robot's samples are stale from its onset (about 1 s), the others' are not.
    stale = np.asarray(a["stale"])
    k0 = int(np.ceil(1.0 / 0.033 - 1e-9))
    assert stale[k0:, 0].all() and not stale[:, 1:].any()
    assert "Circle" in str(a.arrays["schedule"])
    report = check_script(result.path, dynamic=False)  # the testbed's pre-flight finds nothing blocking
    assert report.ready, report.format_text()
