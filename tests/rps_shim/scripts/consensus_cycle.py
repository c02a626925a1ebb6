"""Consensus on a cycle graph, testbed style: u_i = sum over cycle neighbours of (x_j - x_i)."""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.graph import cycleGL, topological_neighbors
from rps.utilities.transformations import create_si_to_uni_mapping

N = 6
initial_conditions = np.array(
    [[-1.2, -0.6, 0.0, 0.6, 1.2, 0.0], [0.5, -0.5, 0.6, -0.5, 0.5, -0.1], [0, 1, 2, 3, -2, -1]]
)  # integer headings on purpose: the official code crashes on integer initial conditions
r = robotarium.Robotarium(
    number_of_robots=N, show_figure=True, initial_conditions=initial_conditions, sim_in_real_time=True
)

L = cycleGL(N)
si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping()
uni_barrier_cert = create_uni_barrier_certificate_with_boundary()

for _ in range(600):
    x = r.get_poses()
    x_si = uni_to_si_states(x)
    dxi = np.zeros((2, N))
    for i in range(N):
        for j in topological_neighbors(L, i):
            dxi[:, i] += x_si[:, j] - x_si[:, i]
    norms = np.linalg.norm(dxi, axis=0)
    dxi = np.where(norms > 0.1, dxi * 0.1 / np.maximum(norms, 1e-12), dxi)
    dxu = uni_barrier_cert(si_to_uni_dyn(dxi, x), x)
    r.set_velocities(np.arange(N), dxu)
    r.step()

x_si = uni_to_si_states(r.get_poses())
print(f"spread: {np.max(np.linalg.norm(x_si - x_si.mean(axis=1, keepdims=True), axis=0)):.3f} m")
r.step()
r.debug()
