"""Go to point, unicycle: robots drive to random points through the unicycle position controller.

The unicycle position controller steers each robot's heading toward its goal
point and drives forward; the unicycle barrier certificate (with boundary)
keeps the robots apart and inside the arena. The loop ends when every robot
is within 5 cm of its goal.

Run::

    python -m rps.examples.go_to_goal.go_to_point_uni

``RESILIENT_DURATION_S`` caps the time to get there (default 60 s).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_uni_position_controller
from rps.utilities.misc import create_at_position, generate_random_poses

__all__ = ["N", "DURATION_S", "SAFETY_RADIUS_M", "main"]

#: Number of robots.
N = 5
#: Longest time allowed to reach the goals (s).
DURATION_S = 60.0
#: Distance the certificate keeps between the robots' projected points (m): above the
#: testbed's collision distance (0.135 m) with room for the projection's offset.
SAFETY_RADIUS_M = 0.17


def main() -> None:
    """Drive the robots to random points and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    goals = generate_random_poses(N, spacing=0.5, width=2.6, height=1.5)[:2, :]
    controller = create_uni_position_controller()
    barrier = create_uni_barrier_certificate_with_boundary(safety_radius=SAFETY_RADIUS_M)
    at_position = create_at_position(position_error=0.05)

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        if at_position(x[:2, :], goals)[0]:
            r.step()
            print("Every robot is at its goal point.")
            break
        dxu = barrier(controller(x, goals), x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    r.debug()


if __name__ == "__main__":
    main()
