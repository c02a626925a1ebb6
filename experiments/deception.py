"""Deception attack on four robots from 3 s, countered by the switching defence (the paper's Fig. 3).

Robotarium experiment script (V2 API): 8 robots, fixed initial conditions, the
unicycle barrier certificate with boundary on every step, the sensor and attack
layers and the team of ``resilient`` (defence "switching"). Expected: the four robots are flagged
'deception', the team switches to P1 (bearings) and reaches consensus.

The loop is written out (docs/tutorial.md explains each line): it is the loop
the other four experiments run through ``_common.run_experiment``, with the
same numbers.

Dry run:   resilient run experiments/deception.py --out runs/deception
Submit:    resilient bundle experiments/deception.py -o upload/   (then upload upload/deception.py)
Figures:   resilient report deception_log.npz   (the data file this script writes)

Environment (unset on the testbed, so the defaults apply): RESILIENT_DURATION_S
(experiment length in s, default 60, at most 900) and RESILIENT_SEED (default 1).
The initial conditions, run-time parameters and the log's writer are in _common.py beside this file.
"""

import _common
import numpy as np
import rps.robotarium as robotarium

from resilient.method.attacks.schedule import AttackSchedule, Deception
from resilient.method.plant_maps import robotarium_maps
from resilient.method.team import Team
from resilient.method.wrappers import AttackLayer, SensorLayer

# Compromised robots, 0-based (the paper's 1-based ids: 1, 2, 4, 8).
COMPROMISED = (0, 1, 3, 7)
ATTACK_START_S = 3.0
SCHEDULE = AttackSchedule((Deception(targets=COMPROMISED, start_s=ATTACK_START_S),))
N, X0 = _common.N_ROBOTS, _common.INITIAL_CONDITIONS

robots = robotarium.Robotarium(number_of_robots=N, show_figure=True, initial_conditions=X0, sim_in_real_time=True)
maps = robotarium_maps(robots)  # SI <-> unicycle at 5 cm; the certificate with boundary and wheel limits
config = _common.team_config("switching", robots)
sensor_rng, attack_rng, team_rng = np.random.default_rng(_common.seed()).spawn(3)
# What the team's software sees: noisy poses, attacked on the compromised robots. The layer owns
# the certificate: every command it forwards is certified on the true poses, after the actuator attack.
r = AttackLayer(SensorLayer(robots, config.model, sensor_rng), SCHEDULE, attack_rng, safety=maps.safety,
                commands="nominal")
team = Team(config, N, maps.uni_to_si_states(X0).T, team_rng)
true_poses = []
try:
    for _ in range(_common.steps(robots)):
        poses = r.get_poses()  # measured (and attacked) poses, 3 x N
        true = r.physical_poses  # where the robots are: for the radio channel and the certificate
        true_poses.append(true.copy())
        u = team.step(
            maps.uni_to_si_states(poses).T, r.stale, maps.uni_to_si_states(true).T,
            u_applied=maps.uni_to_si_dyn(r.executed_command, true).T,  # what the wheels did last step
        )
        r.set_velocities(np.arange(N), maps.si_to_uni_dyn(u.T, poses))  # attack, certificate, robots
        r.step()
finally:  # the log of the steps done, also when the run stops early
    _common.save_log(robots, team, true_poses, scenario="deception", schedule=SCHEDULE, initial_conditions=X0)
robots.debug()
