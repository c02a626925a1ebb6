"""No attack: the team reaches consensus (the paper's Fig. 2 a-b).

Robotarium experiment script (V2 API): 8 robots, fixed initial conditions, the
unicycle barrier certificate with boundary on every step, the sensor and attack
layers and the team of ``resilient`` (defence "switching"). Expected: consensus, no flags.

Dry run:   resilient run experiments/no_attack.py --out runs/no_attack
Submit:    resilient bundle experiments/no_attack.py -o upload/   (then upload upload/no_attack.py)
Figures:   resilient report no_attack_log.npz   (the data file this script writes)

Environment (unset on the testbed, so the defaults apply): RESILIENT_DURATION_S
(experiment length in s, default 60, at most 900) and RESILIENT_SEED (default 1).
The initial conditions and the loop are in _common.py beside this file (shared by the five scripts).
"""

import _common
import rps.robotarium as robotarium

from resilient.method.attacks.schedule import AttackSchedule

SCHEDULE = AttackSchedule(())
DEFENCE = "switching"

r = robotarium.Robotarium(
    number_of_robots=_common.N_ROBOTS,
    show_figure=True,
    initial_conditions=_common.INITIAL_CONDITIONS,
    sim_in_real_time=True,
)
_common.run_experiment(
    r, scenario="no_attack", schedule=SCHEDULE, defence=DEFENCE, initial_conditions=_common.INITIAL_CONDITIONS
)
r.debug()
