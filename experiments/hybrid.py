"""Deception from 3 s, then DoS a few seconds later, on the same four robots (the paper's Fig. 5).

Robotarium experiment script (V2 API): 8 robots, fixed initial conditions, the
unicycle barrier certificate with boundary on every step, the sensor and attack
layers and the team of ``resilient`` (defence "switching"). Expected: each period is detected with its type,
the team runs P1 then P2 and returns to P0 in between, and reaches consensus.

Dry run:   resilient run experiments/hybrid.py --out runs/hybrid
Submit:    resilient bundle experiments/hybrid.py -o upload/   (then upload upload/hybrid.py)
Figures:   resilient report hybrid_log.npz   (the data file this script writes)

Environment (unset on the testbed, so the defaults apply): RESILIENT_DURATION_S
(experiment length in s, default 60, at most 900) and RESILIENT_SEED (default 1).
The initial conditions and the loop are in _common.py beside this file (shared by the five scripts).
"""

import _common
import rps.robotarium as robotarium

from resilient.method.attacks.schedule import AttackSchedule, Deception, DoS

# Compromised robots, 0-based (the paper's 1-based ids: 1, 3, 6, 7).
COMPROMISED = (0, 2, 5, 6)
ATTACK_START_S = 3.0
# Deception lasts 5 s; DoS starts 3 s after it ends (longer than the supervisor's dwell,
# so the team is back in P0 in between, as in the paper's Fig. 5).
DECEPTION_END_S = 8.0
DOS_START_S = 11.0
SCHEDULE = AttackSchedule(
    (
        Deception(targets=COMPROMISED, start_s=ATTACK_START_S, end_s=DECEPTION_END_S),
        DoS(targets=COMPROMISED, start_s=DOS_START_S),
    )
)
DEFENCE = "switching"

r = robotarium.Robotarium(
    number_of_robots=_common.N_ROBOTS,
    show_figure=True,
    initial_conditions=_common.INITIAL_CONDITIONS,
    sim_in_real_time=True,
)
_common.run_experiment(
    r, scenario="hybrid", schedule=SCHEDULE, defence=DEFENCE, initial_conditions=_common.INITIAL_CONDITIONS
)
r.debug()
