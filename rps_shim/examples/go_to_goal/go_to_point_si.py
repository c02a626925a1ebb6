"""Go to point, single integrator: robots drive to random points through the SI position controller.

The controller commands a velocity toward each goal point; the
single-integrator barrier certificate (with boundary) makes it collision
free, and the SI-to-unicycle mapping turns it into wheel commands for the
point ``COLLISION_OFFSET`` ahead of each robot. The loop ends when every
robot is within 5 cm of its goal.

Run::

    python -m rps.examples.go_to_goal.go_to_point_si

``RESILIENT_DURATION_S`` caps the time to get there (default 60 s).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.misc import create_at_position, generate_random_poses
from rps.utilities.transformations import create_si_to_uni_mapping

__all__ = ["N", "DURATION_S", "main"]

#: Number of robots.
N = 5
#: Longest time allowed to reach the goals (s).
DURATION_S = 60.0


def main() -> None:
    """Drive the robots to random points and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    goals = generate_random_poses(N, spacing=0.5, width=2.6, height=1.5)[:2, :]
    controller = create_si_position_controller()
    barrier = create_si_barrier_certificate_with_boundary()
    si_to_uni, uni_to_si = create_si_to_uni_mapping(projection_distance=r.COLLISION_OFFSET)
    at_position = create_at_position(position_error=0.05)

    x = r.get_poses()
    r.step()
    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        xi = uni_to_si(x)
        if at_position(xi, goals)[0]:
            r.step()
            print("Every robot is at its goal point.")
            break
        dxi = barrier(controller(xi, goals), xi)
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    r.debug()


if __name__ == "__main__":
    main()
