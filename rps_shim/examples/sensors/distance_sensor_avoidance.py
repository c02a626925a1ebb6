"""Distance-sensor avoidance: a robot reaches its goal past obstacles it only knows through its range sensors.

The robot does not know where the ``OBSTACLES`` are. Every step it reads the
world coordinates of what its seven rays hit
(``r.get_distance_endpoints()``, shape (2, 7, N), NaN where a ray saw
nothing). Near a hit (closer than ``AVOID_M``) it turns the part of its
nominal velocity (toward the goal) that points into the hit into a slide
along it (a quarter turn clockwise), and adds a small push away from it, so
it follows an obstacle round instead of stopping in front of it.

Run::

    python -m rps.examples.sensors.distance_sensor_avoidance

``RESILIENT_DURATION_S`` caps the time to get there (default 60 s).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.misc import create_at_position
from rps.utilities.transformations import create_si_to_uni_dynamics

__all__ = ["OBSTACLES", "GOAL", "AVOID_M", "DURATION_S", "avoidance_velocity", "main"]

#: Three short walls between the start and the goal (m), shape (3, 2, 2).
OBSTACLES = np.array([
    [[-0.7, -0.2], [-0.7, 0.5]],
    [[0.0, -0.15], [0.0, 0.6]],
    [[0.7, -0.2], [0.7, 0.5]],
])
#: Goal position (m), shape (2, 1).
GOAL = np.array([[1.2], [0.0]])
#: Hits closer than this push the robot away (m).
AVOID_M = 0.3
#: Longest time allowed to reach the goal (s).
DURATION_S = 60.0
_PUSH = 0.05  # m/s away from a hit at contact


def avoidance_velocity(nominal: np.ndarray, position: np.ndarray, hits: np.ndarray,
                       avoid: float = AVOID_M) -> np.ndarray:
    """The nominal velocity (m/s), shape (2,), changed to go round the range-sensor hits closer than ``avoid``.

    Parameters
    ----------
    nominal : numpy.ndarray, shape (2,)
        Velocity toward the goal (m/s).
    position : numpy.ndarray, shape (2,)
        The robot's position (m).
    hits : numpy.ndarray, shape (2, K)
        World coordinates of the rays' hits (m); NaN columns (no hit) are ignored.
    avoid : float
        Range of the push (m).
    """
    hits = hits[:, ~np.isnan(hits).any(axis=0)]
    away = position[:, None] - hits
    dist = np.linalg.norm(away, axis=0)
    near = dist < avoid
    v = np.array(nominal, dtype=float)
    for k in np.flatnonzero(near):
        unit = away[:, k] / max(dist[k], 1e-9)
        weight = (avoid - dist[k]) / avoid
        inward = max(0.0, -float(v @ unit))
        v += inward * (unit + np.array([unit[1], -unit[0]]))  # the speed into the obstacle goes along it
        v += weight * _PUSH * unit
    return v


def main() -> None:
    """Drive to the goal past the walls and print the validation report."""
    start = np.array([[-1.3], [0.0], [0.0]])
    r = robotarium.Robotarium(number_of_robots=1, show_figure=True, initial_conditions=start, sim_in_real_time=True,
                              use_distance_sensors=True, obstacles=OBSTACLES, show_distance_rays=True)
    controller = create_si_position_controller(velocity_magnitude_limit=0.12)
    si_to_uni = create_si_to_uni_dynamics(angular_velocity_limit=np.pi / 2)
    at_position = create_at_position(position_error=0.05)

    x = r.get_poses()
    r.step()
    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        if at_position(x[:2, :], GOAL)[0]:
            r.step()
            print("The robot reached its goal.")
            break
        dxi = controller(x[:2, :], GOAL)
        dxi[:, 0] = avoidance_velocity(dxi[:, 0], x[:2, 0], r.get_distance_endpoints()[:, :, 0])
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(1), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    r.debug()


if __name__ == "__main__":
    main()
