"""Go to pose with plotting: goal markers, robot labels and trails drawn on the simulator's figure.

The figure of the Robotarium is ``r._fig`` with its axes ``r._axes_handle``
(in metres, the arena's coordinates), the same on the testbed's video. This
example draws on it

* a marker and a number at each goal pose, in the robot's colour
  (``r.robot_colormap``);
* a label that follows each robot;
* each robot's trail, updated every step with ``Line2D.set_data``.

Text sizes come from :func:`rps.utilities.misc.determine_font_size`, so
they stay the same height in metres on any screen. The motion itself is
:mod:`rps.examples.go_to_goal.go_to_pose_hybrid`.

Run::

    python -m rps.examples.plotting.go_to_pose_with_plotting

``RESILIENT_DURATION_S`` caps the time to get there (default 60 s).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_pose_controller_hybrid
from rps.utilities.misc import create_at_pose, determine_font_size, generate_random_poses

__all__ = ["N", "DURATION_S", "LABEL_OFFSET_M", "main"]

#: Number of robots.
N = 4
#: Longest time allowed to reach the goals (s).
DURATION_S = 60.0
#: How far above a robot its label sits (m).
LABEL_OFFSET_M = 0.12


def main() -> None:
    """Drive the robots to random poses, drawing as they go, and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    goals = generate_random_poses(N, spacing=0.5, width=2.6, height=1.5)
    controller = create_pose_controller_hybrid()
    barrier = create_uni_barrier_certificate_with_boundary(safety_radius=0.17)
    at_pose = create_at_pose(position_error=0.05, rotation_error=0.2)

    ax = r._axes_handle
    font = determine_font_size(r, 0.06)
    cmap = r.robot_colormap()
    colours = [cmap(i % 20) for i in range(N)]
    for i in range(N):
        ax.plot(goals[0, i], goals[1, i], marker="s", markersize=12, fillstyle="none", color=colours[i], zorder=1)
        ax.quiver(goals[0, i], goals[1, i], np.cos(goals[2, i]), np.sin(goals[2, i]), color=colours[i],
                  angles="xy", scale_units="xy", scale=8.0, zorder=1)
        ax.text(goals[0, i], goals[1, i] - LABEL_OFFSET_M, str(i), fontsize=font, color=colours[i],
                ha="center", va="center", zorder=1)
    x = r.get_poses()
    labels = [ax.text(x[0, i], x[1, i] + LABEL_OFFSET_M, f"robot {i}", fontsize=font, ha="center", va="center",
                      zorder=3) for i in range(N)]
    trails = [ax.plot([], [], "-", linewidth=1.0, color=colours[i], zorder=0)[0] for i in range(N)]
    trail_x: list[list[float]] = [[x[0, i]] for i in range(N)]
    trail_y: list[list[float]] = [[x[1, i]] for i in range(N)]
    r.step()

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        for i in range(N):
            trail_x[i].append(x[0, i])
            trail_y[i].append(x[1, i])
            labels[i].set_position((x[0, i], x[1, i] + LABEL_OFFSET_M))
            trails[i].set_data(trail_x[i], trail_y[i])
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
