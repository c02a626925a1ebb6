"""Unicycle barrier certificate: robots on a circle swap places through its centre, steered as unicycles.

As :mod:`rps.examples.barrier_certificates.si_barriers`, but the nominal
commands come from the hybrid pose controller (unicycle velocities, goal
heading kept) and the certificate works on unicycle commands directly: it
keeps the points ``projection_distance`` ahead of the robots
``SAFETY_RADIUS_M`` apart and inside the arena.

Run::

    python -m rps.examples.barrier_certificates.uni_barriers

``RESILIENT_DURATION_S`` shortens the run (default 40 s after start-up).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.examples.barrier_certificates.si_barriers import circle_poses
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_pose_controller_hybrid
from rps.utilities.misc import create_at_position

__all__ = ["N", "SAFETY_RADIUS_M", "DURATION_S", "main"]

#: Number of robots.
N = 8
#: Distance the certificate keeps between projected points (m), see go_to_point_uni.
SAFETY_RADIUS_M = 0.17
#: Default length of the experiment after start-up (s).
DURATION_S = 40.0


def main() -> None:
    """Run the swap experiment and print the validation report."""
    start = circle_poses(N)
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, initial_conditions=start, sim_in_real_time=True)
    controller = create_pose_controller_hybrid()
    barrier = create_uni_barrier_certificate_with_boundary(safety_radius=SAFETY_RADIUS_M)
    at_position = create_at_position(position_error=0.05)
    goals = np.vstack((-start[:2, :], start[2:, :]))  # opposite point, same heading: face the way they came
    swaps = 0

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        if at_position(x[:2, :], goals[:2, :])[0]:
            goals[:2, :] *= -1.0
            swaps += 1
        dxu = barrier(controller(x, goals), x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    print(f"Swaps completed: {swaps}")
    r.debug()


if __name__ == "__main__":
    main()
