"""Go-to-point, testbed style: each robot drives to a goal position behind the barrier certificate.

Run as ``python go_to_point.py``; ends with ``r.debug()`` like every testbed script.
"""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.misc import create_at_position, generate_random_positions
from rps.utilities.transformations import create_si_to_uni_mapping

np.random.seed(4)
N = 5
initial_conditions = np.array([[-1.0, -0.5, 0.0, 0.5, 1.0], [0.3, -0.3, 0.3, -0.3, 0.3], [0.0, 0.0, 0.0, 0.0, 0.0]])
goal_points = generate_random_positions(N, spacing=0.5, width=2.5, height=1.5)

r = robotarium.Robotarium(
    number_of_robots=N, show_figure=True, initial_conditions=initial_conditions, sim_in_real_time=True
)

si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping()
si_position_controller = create_si_position_controller(velocity_magnitude_limit=0.1)
uni_barrier_cert = create_uni_barrier_certificate_with_boundary()
at_position = create_at_position(position_error=0.05)

# Goals drawn on the figure the testbed records.
CM = r.robot_colormap()
for i in range(N):
    r._axes_handle.scatter(
        goal_points[0, i], goal_points[1, i], s=80, marker="s", facecolors="none", edgecolors=CM(i), zorder=-2
    )

x = r.get_poses()
r.step()
for _ in range(1500):
    x = r.get_poses()
    x_si = uni_to_si_states(x)
    done, _ = at_position(x_si, goal_points)
    if done:
        break
    dxi = si_position_controller(x_si, goal_points)
    dxu = si_to_uni_dyn(dxi, x)
    dxu = uni_barrier_cert(dxu, x)
    r.set_velocities(np.arange(N), dxu)
    r.step()

print("all at goal:", done)
r.debug()
