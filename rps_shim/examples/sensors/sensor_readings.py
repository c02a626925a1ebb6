"""Sensor readings: one robot visits waypoints and records every simulated sensor at each.

The getters read what the last ``step()`` simulated:

========================  ============  ==========================================
getter                    shape         unit, meaning
========================  ============  ==========================================
``get_distances()``       (7, N)        m; ``-1`` where no obstacle is within range
``get_accelerations()``   (3, N)        m/s^2 in the robot's frame (x forward, z up)
``get_gyros()``           (3, N)        rad/s about the robot's axes
``get_magnetic_fields()`` (3, N)        uT in the robot's frame
``get_orientations()``    (N,)          degrees in [0, 360), 0 along the arena's +x
``get_encoders()``        (2, N)        cumulative wheel counts [left; right]
========================  ============  ==========================================

The distance sensors see the ``OBSTACLES`` (line segments, shape (M, 2, 2))
and the other robots; they need ``use_distance_sensors=True``.

Run::

    python -m rps.examples.sensors.sensor_readings

``RESILIENT_DURATION_S`` caps the run (default 60 s).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.misc import create_at_position
from rps.utilities.transformations import create_si_to_uni_dynamics

__all__ = ["OBSTACLES", "WAYPOINTS", "DURATION_S", "read_sensors", "main"]

#: Two walls as line segments ``[[x1, y1], [x2, y2]]`` (m), shape (2, 2, 2).
OBSTACLES = np.array([[[-0.3, -0.6], [-0.3, 0.6]], [[0.8, -0.8], [0.8, 0.2]]])
#: Points the robot visits (m), shape (2, 4).
WAYPOINTS = np.array([[-1.0, -1.0, 0.3, 0.3], [-0.6, 0.7, 0.7, -0.6]])
#: Longest time allowed for the tour (s).
DURATION_S = 60.0


def read_sensors(r: robotarium.Robotarium) -> dict[str, np.ndarray]:
    """All the sensor readings of the last step, keyed by sensor (shapes as in the module's table)."""
    return {
        "distances": r.get_distances(),
        "accelerations": r.get_accelerations(),
        "gyros": r.get_gyros(),
        "magnetic_fields": r.get_magnetic_fields(),
        "orientations": r.get_orientations(),
        "encoders": r.get_encoders(),
    }


def main() -> None:
    """Tour the waypoints, print the readings at each, and print the validation report."""
    start = np.array([[-1.2], [-0.8], [np.pi / 2]])
    r = robotarium.Robotarium(number_of_robots=1, show_figure=True, initial_conditions=start, sim_in_real_time=True,
                              use_distance_sensors=True, obstacles=OBSTACLES, show_distance_rays=True)
    controller = create_si_position_controller()
    si_to_uni = create_si_to_uni_dynamics(angular_velocity_limit=np.pi / 2)
    at_position = create_at_position(position_error=0.05)
    np.set_printoptions(precision=3, suppress=True)
    index = 0

    x = r.get_poses()
    r.step()
    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        goal = WAYPOINTS[:, [index]]
        if at_position(x[:2, :], goal)[0]:
            readings = read_sensors(r)
            print(f"At waypoint {index} ({goal[0, 0]:+.1f}, {goal[1, 0]:+.1f}):")
            for name, value in readings.items():
                print(f"  {name:16s} {np.ravel(value)}")
            index += 1
            if index == WAYPOINTS.shape[1]:
                r.step()
                break
            goal = WAYPOINTS[:, [index]]
        dxu = si_to_uni(controller(x[:2, :], goal), x)
        r.set_velocities(np.arange(1), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    r.debug()


if __name__ == "__main__":
    main()
