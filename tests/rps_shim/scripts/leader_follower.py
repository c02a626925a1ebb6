"""Leader-follower, testbed style: robot 0 visits waypoints, the others follow in a chain (line graph)."""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.graph import lineGL, topological_neighbors
from rps.utilities.transformations import create_si_to_uni_dynamics, create_si_to_uni_mapping

N = 4
initial_conditions = np.array([[0.6, 0.2, -0.2, -0.6], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
r = robotarium.Robotarium(
    number_of_robots=N, show_figure=True, initial_conditions=initial_conditions, sim_in_real_time=True
)

L = lineGL(N)
desired_distance = 0.3
waypoints = np.array([[1.0, 1.0, -1.0, -1.0], [0.6, -0.6, -0.6, 0.6]])
state = 0
leader_controller = create_si_position_controller(velocity_magnitude_limit=0.1)
_, uni_to_si_states = create_si_to_uni_mapping()
si_to_uni_dyn = create_si_to_uni_dynamics(angular_velocity_limit=np.pi / 2)
uni_barrier_cert = create_uni_barrier_certificate_with_boundary()

for _ in range(900):
    x = r.get_poses()
    x_si = uni_to_si_states(x)
    dxi = np.zeros((2, N))
    for i in range(1, N):
        for j in topological_neighbors(L, i):
            e = x_si[:, j] - x_si[:, i]
            dist = np.linalg.norm(e)
            dxi[:, i] += (dist**2 - desired_distance**2) * e
    goal = waypoints[:, [state]]
    dxi[:, [0]] = leader_controller(x_si[:, [0]], goal)
    if np.linalg.norm(x_si[:, 0] - goal[:, 0]) < 0.05:
        state = (state + 1) % waypoints.shape[1]
    norms = np.linalg.norm(dxi, axis=0)
    dxi = np.where(norms > 0.1, dxi * 0.1 / np.maximum(norms, 1e-12), dxi)
    dxu = uni_barrier_cert(si_to_uni_dyn(dxi, x), x)
    r.set_velocities(np.arange(N), dxu)
    r.step()

print("waypoints reached:", state)
r.debug()
