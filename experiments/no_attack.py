"""No attack: the team reaches consensus (the paper's Fig. 2 a-b).

Robotarium experiment script (V2 API): 8 robots, fixed initial conditions, the
unicycle barrier certificate with boundary on every step, the sensor and attack
layers and the team of ``resilient`` (defence "switching"). Expected: consensus, no flags.

Dry run:   resilient run experiments/no_attack.py --out runs/no_attack
Submit:    resilient bundle experiments/no_attack.py -o upload/   (then upload upload/no_attack.py)
Figures:   resilient report no_attack_log.npz   (the data file this script writes)

Environment (unset on the testbed, so the defaults apply): RESILIENT_DURATION_S
(experiment length in s, default 60, at most 900) and RESILIENT_SEED (default 1).
The loop itself is in _common.py beside this file.
"""

import numpy as np

import rps.robotarium as robotarium

import _common
from resilient.attacks import AttackSchedule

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
SCHEDULE = AttackSchedule(())
DEFENCE = "switching"

r = robotarium.Robotarium(
    number_of_robots=N_ROBOTS, show_figure=True, initial_conditions=INITIAL_CONDITIONS, sim_in_real_time=True
)
_common.run_experiment(r, scenario="no_attack", schedule=SCHEDULE, defence=DEFENCE, initial_conditions=INITIAL_CONDITIONS)
r.debug()
