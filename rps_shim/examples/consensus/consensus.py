"""Consensus on a cycle graph, with collision avoidance.

Each robot moves toward its two neighbours on a cycle graph (the Laplacian
consensus protocol ``dx_i = sum_j (x_j - x_i)``) until the team gathers.
Without collision avoidance the robots would meet at one point and collide,
so the single-integrator barrier certificate (with the arena's boundary)
keeps them apart. The protocol runs on the point ``COLLISION_OFFSET`` ahead of
each robot's axle, where the testbed centres its collision disc, so keeping
those points 0.15 m apart keeps the robots out of each other's 0.135 m
collision distance: the team ends in a tight cluster, with no errors.

Run::

    python -m rps.examples.consensus.consensus

``RESILIENT_DURATION_S`` shortens the run (default 25 s after start-up).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.graph import cycleGL, topological_neighbors
from rps.utilities.transformations import create_si_to_uni_mapping

__all__ = ["N", "DURATION_S", "main"]

#: Number of robots.
N = 8
#: Default length of the experiment after start-up (s).
DURATION_S = 25.0


def main() -> None:
    """Run the consensus experiment and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    laplacian = cycleGL(N)
    neighbours = [topological_neighbors(laplacian, i) for i in range(N)]
    barrier = create_si_barrier_certificate_with_boundary()
    si_to_uni, uni_to_si = create_si_to_uni_mapping(projection_distance=r.COLLISION_OFFSET)

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        xi = uni_to_si(x)
        dxi = np.zeros((2, N))
        for i in range(N):
            dxi[:, i] = np.sum(xi[:, neighbours[i]] - xi[:, [i]], axis=1)
        dxi = barrier(dxi, xi)
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    x = r.get_poses()
    r.step()
    spread = np.max(np.linalg.norm(x[:2, :] - np.mean(x[:2, :], axis=1, keepdims=True), axis=0))
    print(f"Largest distance to the team's centroid: {spread:.3f} m")
    r.debug()


if __name__ == "__main__":
    main()
