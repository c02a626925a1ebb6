"""Deception attack with no countermeasure: consensus fails (the paper's Fig. 2 c-d).

Robotarium experiment script (V2 API): 8 robots, fixed initial conditions, the
unicycle barrier certificate with boundary on every step, the sensor and attack
layers and the team of ``resilient`` (defence "none"). Expected: no consensus: the deceived robots pull the team apart.

Dry run:   resilient run experiments/undefended.py --out runs/undefended
Submit:    resilient bundle experiments/undefended.py -o upload/   (then upload upload/undefended.py)
Figures:   resilient report undefended_log.npz   (the data file this script writes)

Environment (unset on the testbed, so the defaults apply): RESILIENT_DURATION_S
(experiment length in s, default 60, at most 900) and RESILIENT_SEED (default 1).
The initial conditions and the loop are in _common.py beside this file (shared by the five scripts).
"""

import _common
import rps.robotarium as robotarium

from resilient.method.attacks.schedule import AttackSchedule, Deception

# Compromised robots, 0-based (the paper's 1-based ids: 2, 4, 5, 8).
COMPROMISED = (1, 3, 4, 7)
ATTACK_START_S = 3.0
SCHEDULE = AttackSchedule((Deception(targets=COMPROMISED, start_s=ATTACK_START_S),))
DEFENCE = "none"

r = robotarium.Robotarium(
    number_of_robots=_common.N_ROBOTS,
    show_figure=True,
    initial_conditions=_common.INITIAL_CONDITIONS,
    sim_in_real_time=True,
)
_common.run_experiment(
    r, scenario="undefended", schedule=SCHEDULE, defence=DEFENCE, initial_conditions=_common.INITIAL_CONDITIONS
)
r.debug()
