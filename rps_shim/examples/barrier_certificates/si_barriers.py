"""Single-integrator barrier certificate: robots on a circle swap places through its centre.

``N`` robots start evenly spaced on a circle and each drives to the point
opposite, so every straight path crosses the centre. The nominal commands
(the SI position controller) ignore the other robots; the certificate
changes them as little as possible so that the collider points stay
``SAFETY_RADIUS_M`` apart, and the robots weave past each other. When all
have arrived they swap back, until the time is up.

Run::

    python -m rps.examples.barrier_certificates.si_barriers

``RESILIENT_DURATION_S`` shortens the run (default 40 s after start-up).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.misc import create_at_position
from rps.utilities.transformations import create_si_to_uni_mapping

__all__ = ["N", "CIRCLE_RADIUS_M", "SAFETY_RADIUS_M", "DURATION_S", "circle_poses", "main"]

#: Number of robots.
N = 8
#: Radius of the circle the robots start on (m).
CIRCLE_RADIUS_M = 0.8
#: Distance the certificate keeps between collider points (m); the testbed flags 0.135 m.
SAFETY_RADIUS_M = 0.15
#: Default length of the experiment after start-up (s).
DURATION_S = 40.0


def circle_poses(n: int = N, radius: float = CIRCLE_RADIUS_M) -> np.ndarray:
    """Poses (m, m, rad), shape (3, n): evenly spaced on a circle round the origin, facing its centre."""
    angles = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    return np.vstack((radius * np.cos(angles), radius * np.sin(angles), np.arctan2(-np.sin(angles), -np.cos(angles))))


def main() -> None:
    """Run the swap experiment and print the validation report."""
    start = circle_poses()
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, initial_conditions=start, sim_in_real_time=True)
    controller = create_si_position_controller()
    barrier = create_si_barrier_certificate_with_boundary(safety_radius=SAFETY_RADIUS_M)
    si_to_uni, uni_to_si = create_si_to_uni_mapping(projection_distance=r.COLLISION_OFFSET)
    at_position = create_at_position(position_error=0.05)
    goals = -start[:2, :]
    swaps = 0

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        xi = uni_to_si(x)
        if at_position(xi, goals)[0]:
            goals = -goals
            swaps += 1
        dxi = barrier(controller(xi, goals), xi)
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    print(f"Swaps completed: {swaps}")
    r.debug()


if __name__ == "__main__":
    main()
