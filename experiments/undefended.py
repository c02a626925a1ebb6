"""Deception attack with no countermeasure: consensus fails (the paper's Fig. 2 c-d).

Robotarium experiment script (V2 API): 8 robots, fixed initial conditions, the
unicycle barrier certificate with boundary on every step, the sensor and attack
layers and the team of ``resilient`` (defence "none"). Expected: no consensus: the deceived robots pull the team apart.

Dry run:   resilient run experiments/undefended.py --out runs/undefended
Submit:    resilient bundle experiments/undefended.py -o upload/   (then upload upload/undefended.py)
Figures:   resilient report undefended_log.npz   (the data file this script writes)

Environment (unset on the testbed, so the defaults apply): RESILIENT_DURATION_S
(experiment length in s, default 60, at most 900) and RESILIENT_SEED (default 1).
The loop itself is in _common.py beside this file.
"""

import numpy as np

import rps.robotarium as robotarium

import _common
from resilient.attacks import AttackSchedule, Deception

N_ROBOTS = 8
# Initial poses [x; y; theta] (m, m, rad): positions from
# resilient.scenarios.experiment_initial_positions(seed=2021) (every robot within 0.8 m of
# another, 0.3 m apart, 0.3 m inside the arena), headings towards their centroid.
INITIAL_CONDITIONS = np.array(
    [
        [0.781, 0.371, -0.688, -0.963, -0.119, -0.206, -0.634, -1.078],
        [0.418, 0.235, -0.669, -0.528, -0.032, -0.540, -0.014, 0.303],
        [-2.699, -2.684, 0.990, 0.581, -2.794, 1.820, -0.275, -0.491],
    ]
)
# Compromised robots, 0-based (the paper's 1-based ids: 2, 4, 5, 8).
COMPROMISED = (1, 3, 4, 7)
ATTACK_START_S = 3.0
SCHEDULE = AttackSchedule((Deception(targets=COMPROMISED, start_s=ATTACK_START_S),))
DEFENCE = "none"

r = robotarium.Robotarium(
    number_of_robots=N_ROBOTS, show_figure=True, initial_conditions=INITIAL_CONDITIONS, sim_in_real_time=True
)
_common.run_experiment(r, scenario="undefended", schedule=SCHEDULE, defence=DEFENCE, initial_conditions=INITIAL_CONDITIONS)
r.debug()
