"""Leader-follower with a data log: the distances of every step, saved with ``np.savez``.

On the testbed, files a script writes to its working directory come back
with the experiment's results; here they land in the working directory
(``resilient run`` makes that its output folder). This example runs
:mod:`rps.examples.leader_follower.leader_follower` and records, every step,

* ``spacing``, shape (N - 1, steps): each follower's distance to its predecessor (m);
* ``to_goal``, shape (steps,): the leader's distance to its current waypoint (m);
* ``poses``, shape (3, N, steps): the poses;

then saves them to ``OUTPUT`` (replacing an older one) and reads them back.
:func:`rps.utilities.misc.unique_filename` gives a time-stamped ``.npy``
name instead, for ``np.save`` of one array.

Run::

    python -m rps.examples.data_saving.leader_follower_save_data

``RESILIENT_DURATION_S`` shortens the run (default 20 s after start-up).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.examples.leader_follower.leader_follower import CLOSE_ENOUGH_M, WAYPOINTS, N, follower_velocities
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.transformations import create_si_to_uni_mapping

__all__ = ["OUTPUT", "DURATION_S", "main"]

#: File the log is saved to, in the working directory.
OUTPUT = "leader_follower_data.npz"
#: Default length of the experiment after start-up (s).
DURATION_S = 20.0


def main() -> None:
    """Run the experiment, save the log, and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    leader_controller = create_si_position_controller(velocity_magnitude_limit=0.15)
    barrier = create_si_barrier_certificate_with_boundary()
    si_to_uni, uni_to_si = create_si_to_uni_mapping(projection_distance=r.COLLISION_OFFSET)
    steps = iterations(DURATION_S)
    spacing = np.zeros((N - 1, steps))
    to_goal = np.zeros(steps)
    poses = np.zeros((3, N, steps))
    goal = 0

    for k in range(steps):
        x = r.get_poses()
        xi = uni_to_si(x)
        if np.linalg.norm(xi[:, 0] - WAYPOINTS[:, goal]) < CLOSE_ENOUGH_M:
            goal = (goal + 1) % WAYPOINTS.shape[1]
        poses[:, :, k] = x
        spacing[:, k] = np.linalg.norm(xi[:, :-1] - xi[:, 1:], axis=0)
        to_goal[k] = np.linalg.norm(xi[:, 0] - WAYPOINTS[:, goal])
        dxi = follower_velocities(xi)
        dxi[:, [0]] = leader_controller(xi[:, [0]], WAYPOINTS[:, [goal]])
        dxi = barrier(dxi, xi)
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    path = OUTPUT
    np.savez(path, spacing=spacing, to_goal=to_goal, poses=poses, dt=r.TIME_STEP)
    with np.load(path) as saved:
        print(f"Saved {path}: " + ", ".join(f"{key} {saved[key].shape}" for key in saved.files))
    r.debug()


if __name__ == "__main__":
    main()
