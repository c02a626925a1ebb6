"""Go to pose (clf): robots drive to random poses (position and heading).

The control-Lyapunov-function pose controller approaches each goal along a
curve that ends with the goal's heading; the unicycle barrier certificate (with
boundary) keeps the robots apart and inside the arena. The loop ends when
every robot is within 5 cm and 0.2 rad of its goal pose.

Run::

    python -m rps.examples.go_to_goal.go_to_pose_clf

``RESILIENT_DURATION_S`` caps the time to get there (default 60 s).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_pose_controller_clf
from rps.utilities.misc import create_at_pose, generate_random_poses

__all__ = ["N", "DURATION_S", "SAFETY_RADIUS_M", "main"]

#: Number of robots.
N = 5
#: Longest time allowed to reach the goals (s).
DURATION_S = 60.0
#: Distance the certificate keeps between the robots' projected points (m), see go_to_point_uni.
SAFETY_RADIUS_M = 0.17


def main() -> None:
    """Drive the robots to random poses and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    goals = generate_random_poses(N, spacing=0.5, width=2.6, height=1.5)
    controller = create_pose_controller_clf()
    barrier = create_uni_barrier_certificate_with_boundary(safety_radius=SAFETY_RADIUS_M)
    at_pose = create_at_pose(position_error=0.05, rotation_error=0.2)

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        if at_pose(x, goals)[0]:
            r.step()
            print("Every robot is at its goal pose.")
            break
        dxu = barrier(controller(x, goals), x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    r.debug()


if __name__ == "__main__":
    main()
