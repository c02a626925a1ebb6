"""Dead reckoning: estimate each robot's pose from its wheel encoders alone, and with the IMU's heading.

Robots drive to random points while two estimates integrate their sensors
from the pose at the start of the experiment:

* **encoders**: the change of each wheel's count gives its rotation
  ``dphi = dcounts * 2 pi / (ENCODER_COUNTS_PER_REVOLUTION * MOTOR_GEAR_RATIO)``,
  hence the distance driven ``ds = WHEEL_RADIUS (dphi_R + dphi_L) / 2`` and
  the turn ``dtheta = WHEEL_RADIUS (dphi_R - dphi_L) / BASE_LENGTH``
  (:func:`odometry_step`);
* **encoders + IMU**: the same distance, along the heading of
  ``get_orientations()`` (degrees), which does not drift.

At the end it prints each estimate's position error against the true poses.

Run::

    python -m rps.examples.state_estimation.dead_reckoning.dead_reckoning

``RESILIENT_DURATION_S`` caps the run (default 60 s).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.misc import create_at_position, generate_random_poses
from rps.utilities.transformations import create_si_to_uni_mapping

__all__ = ["N", "GOAL_SETS", "DURATION_S", "wheel_rotations", "odometry_step", "main"]

#: Number of robots.
N = 3
#: Number of sets of random goal points to visit.
GOAL_SETS = 2
#: Longest time allowed (s).
DURATION_S = 60.0


def wheel_rotations(delta_counts: np.ndarray, counts_per_wheel_turn: float) -> np.ndarray:
    """Wheel rotations (rad) of encoder count changes (any shape)."""
    return np.asarray(delta_counts, dtype=float) * (2.0 * np.pi / counts_per_wheel_turn)


def odometry_step(pose: np.ndarray, dphi: np.ndarray, wheel_radius: float, base_length: float) -> np.ndarray:
    """Unicycle pose after wheel rotations ``dphi``, integrated at the mid-step heading.

    Parameters
    ----------
    pose : numpy.ndarray, shape (3, N)
        ``[x; y; theta]`` (m, m, rad) before the step.
    dphi : numpy.ndarray, shape (2, N)
        Rotations of the ``[left; right]`` wheels during the step (rad).
    wheel_radius, base_length : float
        Wheel radius and wheel base (m).

    Returns
    -------
    numpy.ndarray, shape (3, N)
        The new pose, heading wrapped to (-pi, pi].
    """
    ds = wheel_radius * (dphi[1] + dphi[0]) / 2.0
    dtheta = wheel_radius * (dphi[1] - dphi[0]) / base_length
    mid = pose[2] + dtheta / 2.0
    new = pose + np.vstack((ds * np.cos(mid), ds * np.sin(mid), dtheta))
    new[2] = np.arctan2(np.sin(new[2]), np.cos(new[2]))
    return new


def main() -> None:
    """Drive to random points, dead-reckon, print the estimates' errors and the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    controller = create_si_position_controller()
    barrier = create_si_barrier_certificate_with_boundary()
    si_to_uni, uni_to_si = create_si_to_uni_mapping(projection_distance=r.COLLISION_OFFSET)
    at_position = create_at_position(position_error=0.08)
    counts_per_turn = r.ENCODER_COUNTS_PER_REVOLUTION * r.MOTOR_GEAR_RATIO
    goals = generate_random_poses(N, spacing=0.5, width=2.6, height=1.5)[:2, :]
    sets_done = 0

    x = r.get_poses()
    encoders = r.get_encoders()
    by_encoders = x.copy()
    with_imu = x.copy()
    r.step()
    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        now = r.get_encoders()
        dphi = wheel_rotations(now - encoders, counts_per_turn)
        encoders = now
        by_encoders = odometry_step(by_encoders, dphi, r.WHEEL_RADIUS, r.BASE_LENGTH)
        with_imu = odometry_step(with_imu, dphi, r.WHEEL_RADIUS, r.BASE_LENGTH)
        with_imu[2] = np.deg2rad(r.get_orientations())

        xi = uni_to_si(x)
        if at_position(xi, goals)[0]:
            sets_done += 1
            if sets_done == GOAL_SETS:
                r.step()
                break
            goals = generate_random_poses(N, spacing=0.5, width=2.6, height=1.5)[:2, :]
        dxi = barrier(controller(xi, goals), xi)
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    for name, estimate in (("encoders", by_encoders), ("encoders + IMU", with_imu)):
        error = np.linalg.norm(estimate[:2] - x[:2], axis=0)
        print(f"Dead reckoning by {name}: position error {np.array2string(error, precision=3)} m")
    r.debug()


if __name__ == "__main__":
    main()
