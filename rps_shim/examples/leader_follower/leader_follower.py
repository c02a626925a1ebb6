"""Leader-follower: robot 0 tours the corners of a rectangle, robots 1..N-1 follow in a chain.

The leader drives to its waypoints with the single-integrator position
controller and moves on when within ``CLOSE_ENOUGH_M`` of one. Follower ``i``
keeps ``SPACING_M`` behind robot ``i - 1``: it moves along the line to its
predecessor at a speed proportional to the spacing error. The
single-integrator barrier certificate (with boundary) keeps every pair apart.

Run::

    python -m rps.examples.leader_follower.leader_follower

``RESILIENT_DURATION_S`` shortens the run (default 40 s after start-up).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.transformations import create_si_to_uni_mapping

__all__ = ["N", "WAYPOINTS", "SPACING_M", "CLOSE_ENOUGH_M", "DURATION_S", "follower_velocities", "main"]

#: Number of robots (one leader).
N = 4
#: The leader's waypoints (m), shape (2, 4), visited in turn.
WAYPOINTS = np.array([[-0.8, 0.8, 0.8, -0.8], [0.5, 0.5, -0.5, -0.5]])
#: Distance each follower keeps to its predecessor (m).
SPACING_M = 0.25
#: The leader moves to the next waypoint when this close (m).
CLOSE_ENOUGH_M = 0.05
#: Default length of the experiment after start-up (s).
DURATION_S = 40.0
_GAIN = 1.5  # 1/s


def follower_velocities(points: np.ndarray, spacing: float = SPACING_M, gain: float = _GAIN) -> np.ndarray:
    """Velocities (m/s), shape (2, N), of followers 1..N-1 keeping ``spacing`` to their predecessor (column 0 is 0).

    Parameters
    ----------
    points : numpy.ndarray, shape (2, N)
        Positions (m); column ``i - 1`` is the predecessor of robot ``i``.
    spacing : float
        Desired distance to the predecessor (m).
    gain : float
        Proportional gain (1/s).
    """
    dxi = np.zeros_like(points, dtype=float)
    ahead = points[:, :-1] - points[:, 1:]
    dist = np.linalg.norm(ahead, axis=0)
    dxi[:, 1:] = gain * (dist - spacing) * ahead / np.maximum(dist, 1e-9)
    return dxi


def main() -> None:
    """Run the leader-follower experiment and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    leader_controller = create_si_position_controller(velocity_magnitude_limit=0.15)
    barrier = create_si_barrier_certificate_with_boundary()
    si_to_uni, uni_to_si = create_si_to_uni_mapping(projection_distance=r.COLLISION_OFFSET)
    goal = 0
    visited = 0

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        xi = uni_to_si(x)
        if np.linalg.norm(xi[:, 0] - WAYPOINTS[:, goal]) < CLOSE_ENOUGH_M:
            goal = (goal + 1) % WAYPOINTS.shape[1]
            visited += 1
        dxi = follower_velocities(xi)
        dxi[:, [0]] = leader_controller(xi[:, [0]], WAYPOINTS[:, [goal]])
        dxi = barrier(dxi, xi)
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    print(f"The leader reached {visited} waypoints.")
    r.debug()


if __name__ == "__main__":
    main()
