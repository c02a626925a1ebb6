"""Displacement-based formation control: six robots form a hexagon.

Robot ``i`` wants to sit at offset ``p_i`` of a hexagon, relative to its
neighbours on a complete graph, wherever the hexagon lands. The protocol
``dx_i = k * sum_j ((x_j - x_i) - (p_j - p_i))`` drives every relative
displacement to its target; the hexagon's centre stays at the team's
starting centroid. The single-integrator barrier certificate keeps the
robots apart on the way (on the collider points, see
:mod:`rps.examples.consensus.consensus`).

Run::

    python -m rps.examples.formation_control.formation_control

``RESILIENT_DURATION_S`` shortens the run (default 25 s after start-up).
"""

from __future__ import annotations

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.graph import completeGL, topological_neighbors
from rps.utilities.transformations import create_si_to_uni_mapping

__all__ = ["N", "RADIUS_M", "GAIN", "DURATION_S", "hexagon", "formation_error", "main"]

#: Number of robots.
N = 6
#: Circumradius of the hexagon (m).
RADIUS_M = 0.4
#: Formation gain (1/s).
GAIN = 1.0
#: Default length of the experiment after start-up (s).
DURATION_S = 25.0


def hexagon(n: int = N, radius: float = RADIUS_M) -> np.ndarray:
    """Vertices of a regular ``n``-gon of circumradius ``radius`` (m), shape (2, n), centred at the origin."""
    angles = 2.0 * np.pi * np.arange(n) / n
    return radius * np.vstack((np.cos(angles), np.sin(angles)))


def formation_error(points: np.ndarray, shape: np.ndarray) -> float:
    """Largest error (m) of a relative displacement ``x_j - x_i`` against its target ``p_j - p_i``, over all pairs."""
    rel = points[:, :, None] - points[:, None, :]
    target = shape[:, :, None] - shape[:, None, :]
    return float(np.max(np.linalg.norm(rel - target, axis=0)))


def main() -> None:
    """Run the formation experiment and print the validation report."""
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)
    shape = hexagon()
    laplacian = completeGL(N)
    neighbours = [topological_neighbors(laplacian, i) for i in range(N)]
    barrier = create_si_barrier_certificate_with_boundary()
    si_to_uni, uni_to_si = create_si_to_uni_mapping(projection_distance=r.COLLISION_OFFSET)

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        xi = uni_to_si(x)
        dxi = np.zeros((2, N))
        for i in range(N):
            j = neighbours[i]
            dxi[:, i] = GAIN * np.sum((xi[:, j] - xi[:, [i]]) - (shape[:, j] - shape[:, [i]]), axis=1)
        dxi = barrier(dxi, xi)
        dxu = si_to_uni(dxi, x)
        r.set_velocities(np.arange(N), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    x = r.get_poses()
    r.step()
    print(f"Largest formation error: {formation_error(uni_to_si(x), shape):.3f} m")
    r.debug()


if __name__ == "__main__":
    main()
