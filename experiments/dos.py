"""Denial-of-service attack on four robots from 3 s, countered by the switching defence (the paper's Fig. 4).

Robotarium experiment script (V2 API): 8 robots, fixed initial conditions, the
unicycle barrier certificate with boundary on every step, the sensor and attack
layers and the team of ``resilient`` (defence "switching"). Expected: the four robots are flagged 'DoS',
become P2 followers of the others and the team reaches consensus.

Dry run:   resilient run experiments/dos.py --out runs/dos
Submit:    resilient bundle experiments/dos.py -o upload/   (then upload upload/dos.py)
Figures:   resilient report dos_log.npz   (the data file this script writes)

Environment (unset on the testbed, so the defaults apply): RESILIENT_DURATION_S
(experiment length in s, default 60, at most 900) and RESILIENT_SEED (default 1).
The initial conditions and the loop are in _common.py beside this file (shared by the five scripts).
"""

import _common
import rps.robotarium as robotarium

from resilient.method.attacks.schedule import AttackSchedule, DoS

# Compromised robots, 0-based (the paper's 1-based ids: 1, 2, 4, 5).
COMPROMISED = (0, 1, 3, 4)
ATTACK_START_S = 3.0
SCHEDULE = AttackSchedule((DoS(targets=COMPROMISED, start_s=ATTACK_START_S),))
DEFENCE = "switching"

r = robotarium.Robotarium(
    number_of_robots=_common.N_ROBOTS,
    show_figure=True,
    initial_conditions=_common.INITIAL_CONDITIONS,
    sim_in_real_time=True,
)
_common.run_experiment(
    r, scenario="dos", schedule=SCHEDULE, defence=DEFENCE, initial_conditions=_common.INITIAL_CONDITIONS
)
r.debug()
