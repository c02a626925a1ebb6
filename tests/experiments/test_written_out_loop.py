"""experiments/deception.py writes its loop out; its log is the one run_script_loop gives, bit for bit."""

from __future__ import annotations

import shutil
from pathlib import Path

from _experiment_helpers import EXPERIMENTS_DIR, dry_run

from resilient.report import log_reader

VIA_COMMON = '''
import _common
import rps.robotarium as robotarium
from resilient.method.attacks.schedule import AttackSchedule, Deception

SCHEDULE = AttackSchedule((Deception(targets=(0, 1, 3, 7), start_s=3.0),))
r = robotarium.Robotarium(number_of_robots=_common.N_ROBOTS, show_figure=True,
                          initial_conditions=_common.INITIAL_CONDITIONS, sim_in_real_time=True)
_common.run_experiment(r, scenario="deception", schedule=SCHEDULE, defence="switching",
                       initial_conditions=_common.INITIAL_CONDITIONS)
r.debug()
'''


def test_the_written_out_loop_gives_the_logs_of_the_shared_loop(tmp_path: Path) -> None:
    folder = tmp_path / "scripts"
    folder.mkdir()
    shutil.copy(EXPERIMENTS_DIR / "_common.py", folder / "_common.py")
    (folder / "via_common.py").write_text(VIA_COMMON)
    written = dry_run("deception", tmp_path / "written", duration_s=4.0)
    shared = dry_run("deception", tmp_path / "shared", duration_s=4.0, script=folder / "via_common.py")
    assert written["verdict"] == shared["verdict"] == "ok"
    a = log_reader.load_log(tmp_path / "written" / "deception_log.npz")
    b = log_reader.load_log(tmp_path / "shared" / "deception_log.npz")
    assert log_reader.differing_entries(a, b) == []
    assert a.meta["complete"] and a.n_steps == round(4.0 / a.dt)
    assert a["flag"][-1, [0, 1, 3, 7]].tolist() == [1, 1, 1, 1]  # the attack was on, and seen
